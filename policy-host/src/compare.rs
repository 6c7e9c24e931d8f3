//! Two evaluations of the same seeds, compared episode by episode: what `proprio-compare`
//! prints, so that every paired figure in the evaluation tables and the decisions can be
//! computed again from the decision traces `proprio-eval --trace` writes.
//!
//! An evaluation's outcomes are read from its trace: the `method`, `seed`, `outcome` and
//! `time_s` columns, the last row of each episode giving its time. Traces of runs split over
//! seeds may be concatenated (`cat a.csv b.csv`); a repeated header line is skipped.
//!
//! The figures:
//! - each side's success rate with its 95% Wilson score interval;
//! - the paired table on the seeds both ran: seeds only the candidate solves (gained), only
//!   the baseline (lost), both, neither;
//! - the exact McNemar test on the discordant seeds: under "no difference" a discordant seed
//!   is gained or lost with probability ½, so the count gained is Binomial(gained + lost, ½).
//!   One-sided p: the chance of gaining at least as many; two-sided: twice the smaller tail;
//! - the unpaired two-proportion z (pooled variance), the test the tables use where the
//!   draws differ;
//! - the mean time to goal of the seeds both solve, on each side.

use std::collections::BTreeMap;
use std::fmt::Write;

/// Why a trace cannot be compared.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CompareError {
    /// The text has no header line.
    #[error("empty trace: no header line")]
    Empty,
    /// The header lacks a column the comparison needs.
    #[error("the header has no `{0}` column: not a decision trace of proprio-eval --trace")]
    MissingColumn(&'static str),
    /// A row has fewer fields than the columns needed.
    #[error("line {line}: {found} fields, the header has {expected}")]
    ShortRow {
        /// 1-based line number.
        line: usize,
        /// Fields on the line.
        found: usize,
        /// Fields the header names.
        expected: usize,
    },
    /// A field does not parse.
    #[error("line {line}: {column} `{value}` is not valid")]
    BadField {
        /// 1-based line number.
        line: usize,
        /// The column.
        column: &'static str,
        /// What the line has there.
        value: String,
    },
    /// One seed starts twice, or changes its outcome, under one method: two runs of the same
    /// seed concatenated.
    #[error("line {line}: seed {seed} of method `{method}` appears in two episodes")]
    Duplicate {
        /// 1-based line number.
        line: usize,
        /// The method.
        method: String,
        /// The episode's seed.
        seed: u64,
    },
    /// The trace has a header and no episode.
    #[error("the trace holds no episode")]
    NoEpisodes,
    /// The trace holds several methods and none was chosen.
    #[error("the trace holds the methods {0:?}: choose one")]
    SeveralMethods(Vec<String>),
    /// The chosen method is not in the trace.
    #[error("no rows of method `{wanted}` (the trace holds {found:?})")]
    NoSuchMethod {
        /// The method asked for.
        wanted: String,
        /// The methods the trace holds.
        found: Vec<String>,
    },
    /// The two evaluations share no seed.
    #[error("the two evaluations share no seed")]
    NoCommonSeeds,
}

/// How one episode ended.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeEnd {
    /// `success`, `timeout`, `load_limit` or `object_lost`.
    pub outcome: String,
    /// Simulated time at its last decision (s).
    pub time_s: f64,
}

impl EpisodeEnd {
    /// Whether the goal was reached.
    pub fn succeeded(&self) -> bool {
        self.outcome == "success"
    }
}

/// One method's episodes in a trace, by seed.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// The method's label (`proposed`, `DQN+MLE`, ...).
    pub method: String,
    /// Each episode's end, by seed.
    pub episodes: BTreeMap<u64, EpisodeEnd>,
}

impl Evaluation {
    /// Reads the episodes of `method` from a decision trace, or of its only method if `None`.
    pub fn from_trace(text: &str, method: Option<&str>) -> Result<Self, CompareError> {
        let by_method = read_trace(text)?;
        let found: Vec<String> = by_method.keys().cloned().collect();
        let chosen = match method {
            _ if found.is_empty() => return Err(CompareError::NoEpisodes),
            Some(wanted) => wanted.to_string(),
            None if found.len() == 1 => found[0].clone(),
            None => return Err(CompareError::SeveralMethods(found)),
        };
        let episodes =
            by_method
                .get(&chosen)
                .cloned()
                .ok_or_else(|| CompareError::NoSuchMethod {
                    wanted: chosen.clone(),
                    found,
                })?;
        Ok(Self {
            method: chosen,
            episodes,
        })
    }

    /// Episodes that reached the goal.
    pub fn successes(&self) -> usize {
        self.episodes.values().filter(|e| e.succeeded()).count()
    }
}

type ByMethod = BTreeMap<String, BTreeMap<u64, EpisodeEnd>>;

fn read_trace(text: &str) -> Result<ByMethod, CompareError> {
    let mut lines = text.lines().enumerate();
    let header = lines.next().ok_or(CompareError::Empty)?.1;
    let columns = TraceColumns::find(header)?;
    let mut by_method = ByMethod::new();
    for (index, line) in lines {
        if line == header || line.trim().is_empty() {
            continue;
        }
        let row = columns.parse(index + 1, line)?;
        let episodes = by_method.entry(row.method.clone()).or_default();
        row.record(episodes)?;
    }
    Ok(by_method)
}

/// One row of a trace: what the comparison reads of it.
struct TraceRow {
    line: usize,
    method: String,
    seed: u64,
    decision: u64,
    end: EpisodeEnd,
}

impl TraceRow {
    /// Adds the row to its method's `episodes`, keeping the latest time of its seed; a seed
    /// that starts again or changes its outcome is refused.
    fn record(self, episodes: &mut BTreeMap<u64, EpisodeEnd>) -> Result<(), CompareError> {
        match episodes.get_mut(&self.seed) {
            None => {
                episodes.insert(self.seed, self.end);
            }
            Some(known) if self.decision == 0 || known.outcome != self.end.outcome => {
                return Err(CompareError::Duplicate {
                    line: self.line,
                    method: self.method,
                    seed: self.seed,
                });
            }
            Some(known) => known.time_s = known.time_s.max(self.end.time_s),
        }
        Ok(())
    }
}

/// Where the needed columns are in a trace's header.
struct TraceColumns {
    method: usize,
    seed: usize,
    outcome: usize,
    decision: usize,
    time_s: usize,
    count: usize,
}

const OUTCOMES: [&str; 4] = ["success", "timeout", "load_limit", "object_lost"];

impl TraceColumns {
    fn find(header: &str) -> Result<Self, CompareError> {
        let names = split_csv(header);
        let at = |name: &'static str| {
            names
                .iter()
                .position(|n| n == name)
                .ok_or(CompareError::MissingColumn(name))
        };
        Ok(Self {
            method: at("method")?,
            seed: at("seed")?,
            outcome: at("outcome")?,
            decision: at("decision")?,
            time_s: at("time_s")?,
            count: names.len(),
        })
    }

    fn parse(&self, line: usize, text: &str) -> Result<TraceRow, CompareError> {
        let fields = split_csv(text);
        let needed = [
            self.method,
            self.seed,
            self.outcome,
            self.decision,
            self.time_s,
        ];
        if fields.len() <= needed.into_iter().max().unwrap_or(0) {
            return Err(CompareError::ShortRow {
                line,
                found: fields.len(),
                expected: self.count,
            });
        }
        let bad = |column: &'static str, value: &str| CompareError::BadField {
            line,
            column,
            value: value.to_string(),
        };
        let seed = fields[self.seed]
            .parse()
            .map_err(|_| bad("seed", &fields[self.seed]))?;
        let decision = fields[self.decision]
            .parse()
            .map_err(|_| bad("decision", &fields[self.decision]))?;
        let outcome = &fields[self.outcome];
        if !OUTCOMES.contains(&outcome.as_str()) {
            return Err(bad("outcome", outcome));
        }
        let time_s: f64 = fields[self.time_s]
            .parse()
            .ok()
            .filter(|t: &f64| t.is_finite() && *t >= 0.0)
            .ok_or_else(|| bad("time_s", &fields[self.time_s]))?;
        Ok(TraceRow {
            line,
            method: fields[self.method].clone(),
            seed,
            decision,
            end: EpisodeEnd {
                outcome: outcome.clone(),
                time_s,
            },
        })
    }
}

/// Splits one CSV line into fields; a field in double quotes may hold commas, and `""` in it
/// stands for one quote.
fn split_csv(line: &str) -> Vec<String> {
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => fields.push(std::mem::take(&mut field)),
            _ => field.push(c),
        }
    }
    fields.push(field);
    fields
}

/// The two evaluations on the seeds both ran.
#[derive(Clone, Debug, PartialEq)]
pub struct Paired {
    /// Seeds only the candidate solves.
    pub gained: Vec<u64>,
    /// Seeds only the baseline solves.
    pub lost: Vec<u64>,
    /// Seeds both solve.
    pub both: Vec<u64>,
    /// Seeds neither solves.
    pub neither: usize,
    /// Seeds only one side ran.
    pub unpaired: usize,
}

impl Paired {
    /// Pairs `baseline` and `candidate` by seed.
    pub fn new(baseline: &Evaluation, candidate: &Evaluation) -> Result<Self, CompareError> {
        let mut paired = Self {
            gained: Vec::new(),
            lost: Vec::new(),
            both: Vec::new(),
            neither: 0,
            unpaired: 0,
        };
        for (seed, b) in &baseline.episodes {
            let Some(c) = candidate.episodes.get(seed) else {
                paired.unpaired += 1;
                continue;
            };
            match (b.succeeded(), c.succeeded()) {
                (true, true) => paired.both.push(*seed),
                (false, true) => paired.gained.push(*seed),
                (true, false) => paired.lost.push(*seed),
                (false, false) => paired.neither += 1,
            }
        }
        if paired.common() == 0 {
            return Err(CompareError::NoCommonSeeds);
        }
        let only_candidate = candidate
            .episodes
            .keys()
            .filter(|s| !baseline.episodes.contains_key(s))
            .count();
        paired.unpaired += only_candidate;
        Ok(paired)
    }

    /// Seeds both ran.
    pub fn common(&self) -> usize {
        self.both.len() + self.gained.len() + self.lost.len() + self.neither
    }
}

/// P(X ≥ k) for X ~ Binomial(n, ½).
pub fn binomial_half_upper_tail(k: usize, n: usize) -> f64 {
    if k == 0 {
        return 1.0;
    }
    if k > n {
        return 0.0;
    }
    // ln C(n, i) − n ln 2, summed from i = k up.
    let ln_half_n = -(n as f64) * std::f64::consts::LN_2;
    let mut ln_choose = ln_choose(n, k);
    let mut sum = 0.0;
    for i in k..=n {
        sum += (ln_choose + ln_half_n).exp();
        ln_choose += ((n - i) as f64).ln() - ((i + 1) as f64).ln();
    }
    sum.min(1.0)
}

fn ln_choose(n: usize, k: usize) -> f64 {
    let k = k.min(n - k);
    (0..k)
        .map(|i| ((n - i) as f64).ln() - ((i + 1) as f64).ln())
        .sum()
}

/// The exact McNemar test of `gained` against `lost` discordant seeds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct McNemar {
    /// P(at least `gained` gained) under no difference: the candidate is better.
    pub one_sided_p: f64,
    /// Twice the smaller tail, at most 1.
    pub two_sided_p: f64,
}

impl McNemar {
    /// The test on the discordant counts.
    pub fn exact(gained: usize, lost: usize) -> Self {
        let n = gained + lost;
        let upper = binomial_half_upper_tail(gained, n);
        let lower = binomial_half_upper_tail(lost, n);
        Self {
            one_sided_p: upper,
            two_sided_p: (2.0 * upper.min(lower)).min(1.0),
        }
    }
}

/// z of 1.96: the two-sided 95% normal quantile.
const Z_95: f64 = 1.959_963_984_540_054;

/// The 95% Wilson score interval of `successes` out of `n` (`n` > 0), as fractions.
pub fn wilson_interval(successes: usize, n: usize) -> (f64, f64) {
    let n_f = n as f64;
    let p = successes as f64 / n_f;
    let z2 = Z_95 * Z_95;
    let denominator = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denominator;
    let half = Z_95 * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt() / denominator;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// The pooled two-proportion z of `s2 / n2` over `s1 / n1`; `None` when both rates are 0 or
/// both 1 (no variance).
pub fn two_proportion_z(s1: usize, n1: usize, s2: usize, n2: usize) -> Option<f64> {
    let (n1, n2) = (n1 as f64, n2 as f64);
    let pooled = (s1 + s2) as f64 / (n1 + n2);
    let variance = pooled * (1.0 - pooled) * (1.0 / n1 + 1.0 / n2);
    (variance > 0.0).then(|| (s2 as f64 / n2 - s1 as f64 / n1) / variance.sqrt())
}

/// The comparison as Markdown: both rates, the paired table, the tests, the seeds.
pub fn report(baseline: &Evaluation, candidate: &Evaluation, names: [&str; 2]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| evaluation | method | success | 95% Wilson interval |"
    );
    let _ = writeln!(out, "|---|---|---|---|");
    for (name, e) in names.iter().zip([baseline, candidate]) {
        let (s, n) = (e.successes(), e.episodes.len());
        let (low, high) = wilson_interval(s, n);
        let _ = writeln!(
            out,
            "| {name} | {} | {:.1}% ({s}/{n}) | {:.1}–{:.1}% |",
            e.method,
            100.0 * s as f64 / n as f64,
            100.0 * low,
            100.0 * high
        );
    }
    match Paired::new(baseline, candidate) {
        Ok(paired) => write_paired(&mut out, baseline, candidate, &paired),
        Err(e) => {
            let _ = writeln!(out, "\nNot paired: {e}.");
        }
    }
    let z = two_proportion_z(
        baseline.successes(),
        baseline.episodes.len(),
        candidate.successes(),
        candidate.episodes.len(),
    );
    let z = z.map_or("undefined (no variance)".to_string(), |z| format!("{z:.2}"));
    let _ = writeln!(out, "\nUnpaired, all episodes: two-proportion z = {z}.");
    out
}

fn write_paired(out: &mut String, baseline: &Evaluation, candidate: &Evaluation, p: &Paired) {
    let test = McNemar::exact(p.gained.len(), p.lost.len());
    let _ = writeln!(
        out,
        "\nOn the {} seeds both ran: {} gained, {} lost, {} both, {} neither; exact McNemar \
         one-sided p = {} (the candidate better), two-sided p = {}.",
        p.common(),
        p.gained.len(),
        p.lost.len(),
        p.both.len(),
        p.neither,
        significant(test.one_sided_p),
        significant(test.two_sided_p)
    );
    if p.unpaired > 0 {
        let _ = writeln!(out, "{} seeds ran on one side only.", p.unpaired);
    }
    let _ = writeln!(out, "\n- gained: {}", seed_list(&p.gained));
    let _ = writeln!(out, "- lost: {}", seed_list(&p.lost));
    if !p.both.is_empty() {
        let mean = |e: &Evaluation| {
            p.both.iter().map(|s| e.episodes[s].time_s).sum::<f64>() / p.both.len() as f64
        };
        let _ = writeln!(
            out,
            "- time to goal on the seeds both solve: {:.1} s, against {:.1} s",
            mean(candidate),
            mean(baseline)
        );
    }
}

/// Three significant figures, in scientific notation below 0.001.
fn significant(p: f64) -> String {
    if p >= 0.001 {
        format!("{p:.3}")
    } else {
        format!("{p:.2e}")
    }
}

fn seed_list(seeds: &[u64]) -> String {
    if seeds.is_empty() {
        return "none".to_string();
    }
    let text: Vec<String> = seeds.iter().map(u64::to_string).collect();
    text.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "method,seed,outcome,decision,time_s,controller,target,q0";

    /// A trace with one two-decision episode per `(seed, outcome)` under `method`.
    fn trace(method: &str, episodes: &[(u64, &str)]) -> String {
        let mut text = format!("{HEADER}\n");
        for (seed, outcome) in episodes {
            text += &format!("{method},{seed},{outcome},0,0.005,3,\"probe +y edge\",1.5\n");
            text += &format!("{method},{seed},{outcome},1,20.000,,\"\",\n");
        }
        text
    }

    #[test]
    fn the_exact_tails_match_the_binomial_by_hand() {
        // 8 gained, 1 lost: P(X >= 8 | n = 9) = (C(9,8) + C(9,9)) / 2^9 = 10 / 512.
        let t = McNemar::exact(8, 1);
        assert!((t.one_sided_p - 10.0 / 512.0).abs() < 1e-12, "{t:?}");
        assert!((t.two_sided_p - 20.0 / 512.0).abs() < 1e-12, "{t:?}");
        // 7 gained, 20 lost: two-sided 2 P(X <= 7 | n = 27) = 0.019157...
        let t = McNemar::exact(7, 20);
        assert!(
            (t.two_sided_p - 0.019_157_290_458_679_2).abs() < 1e-12,
            "{t:?}"
        );
        assert!(
            (t.one_sided_p - 0.997_037_693_858_146_7).abs() < 1e-12,
            "{t:?}"
        );
        assert_eq!(McNemar::exact(0, 0).two_sided_p, 1.0);
        assert_eq!(binomial_half_upper_tail(3, 2), 0.0);
        let far = binomial_half_upper_tail(900, 1000);
        assert!(far > 0.0 && far < 1e-100, "{far}");
    }

    #[test]
    fn the_wilson_interval_and_z_match_their_formulas() {
        let (low, high) = wilson_interval(89, 100);
        assert!((low - 0.813_687_034_969_197).abs() < 1e-12, "{low}");
        assert!((high - 0.937_458_036_429_354).abs() < 1e-12, "{high}");
        let (low, high) = wilson_interval(0, 10);
        assert_eq!(low, 0.0);
        assert!((high - 0.277_532_799_862_889).abs() < 1e-12, "{high}");
        let z = two_proportion_z(55, 100, 76, 100).unwrap();
        assert!((z - 3.123_734_393_569_104).abs() < 1e-9, "{z}");
        assert_eq!(two_proportion_z(0, 10, 0, 20), None);
    }

    #[test]
    fn a_trace_gives_each_seed_its_outcome_and_last_time() {
        let text = trace("proposed", &[(10, "success"), (11, "timeout")]);
        let e = Evaluation::from_trace(&text, None).unwrap();
        assert_eq!(e.method, "proposed");
        assert_eq!(e.episodes.len(), 2);
        assert_eq!(e.successes(), 1);
        assert_eq!(e.episodes[&10].time_s, 20.0);
        assert_eq!(split_csv("a,\"b, \"\"c\"\"\",d"), ["a", "b, \"c\"", "d"]);
    }

    #[test]
    fn concatenated_runs_skip_the_repeated_header_but_not_a_repeated_seed() {
        let a = trace("proposed", &[(10, "success")]);
        let b = trace("proposed", &[(11, "object_lost")]);
        let e = Evaluation::from_trace(&(a.clone() + &b), None).unwrap();
        assert_eq!(e.episodes.keys().copied().collect::<Vec<_>>(), [10, 11]);
        for outcome in ["success", "timeout"] {
            let again = trace("proposed", &[(10, outcome)]);
            let err = Evaluation::from_trace(&(a.clone() + &again), None).unwrap_err();
            assert!(
                matches!(
                    err,
                    CompareError::Duplicate {
                        line: 5,
                        seed: 10,
                        ..
                    }
                ),
                "{err}"
            );
        }
        let changed = format!("{a}proposed,10,timeout,2,21.0,,\"\",\n");
        let err = Evaluation::from_trace(&changed, None).unwrap_err();
        assert!(
            matches!(err, CompareError::Duplicate { line: 4, .. }),
            "{err}"
        );
    }

    #[test]
    fn bad_traces_are_refused_with_the_line_and_column() {
        assert_eq!(Evaluation::from_trace("", None), Err(CompareError::Empty));
        let header_only = format!("{HEADER}\n");
        for method in [None, Some("proposed")] {
            let err = Evaluation::from_trace(&header_only, method);
            assert_eq!(err, Err(CompareError::NoEpisodes));
        }
        let no_outcome = "method,seed,time_s\nproposed,1,0.5\n";
        assert_eq!(
            Evaluation::from_trace(no_outcome, None),
            Err(CompareError::MissingColumn("outcome"))
        );
        let text = format!("{HEADER}\nproposed,ten,success,0,0.5\n");
        let err = Evaluation::from_trace(&text, None).unwrap_err().to_string();
        assert_eq!(err, "line 2: seed `ten` is not valid");
        let text = format!("{HEADER}\nproposed,1,won,0,0.5\n");
        assert!(Evaluation::from_trace(&text, None).is_err());
        let text = format!("{HEADER}\nproposed,1,success,0,NaN\n");
        assert!(Evaluation::from_trace(&text, None).is_err());
        let text = format!("{HEADER}\nproposed,1\n");
        assert!(matches!(
            Evaluation::from_trace(&text, None),
            Err(CompareError::ShortRow { line: 2, .. })
        ));
    }

    #[test]
    fn a_trace_of_several_methods_needs_a_choice() {
        let text = trace("proposed", &[(1, "success")]) + &trace("DQN+MLE", &[(1, "timeout")]);
        assert!(matches!(
            Evaluation::from_trace(&text, None),
            Err(CompareError::SeveralMethods(_))
        ));
        let mle = Evaluation::from_trace(&text, Some("DQN+MLE")).unwrap();
        assert_eq!(mle.successes(), 0);
        assert!(matches!(
            Evaluation::from_trace(&text, Some("random controllers")),
            Err(CompareError::NoSuchMethod { .. })
        ));
    }

    #[test]
    fn pairing_sorts_the_common_seeds_and_counts_the_rest() {
        let base = trace(
            "proposed",
            &[
                (1, "success"),
                (2, "success"),
                (3, "timeout"),
                (4, "timeout"),
                (9, "timeout"),
            ],
        );
        let cand = trace(
            "proposed",
            &[
                (1, "success"),
                (2, "timeout"),
                (3, "success"),
                (4, "load_limit"),
                (7, "success"),
            ],
        );
        let base = Evaluation::from_trace(&base, None).unwrap();
        let cand = Evaluation::from_trace(&cand, None).unwrap();
        let p = Paired::new(&base, &cand).unwrap();
        assert_eq!((p.gained, p.lost, p.both), (vec![3], vec![2], vec![1]));
        assert_eq!((p.neither, p.unpaired), (1, 2));
        let text = report(&base, &cand, ["a.csv", "b.csv"]);
        assert!(
            text.contains("| b.csv | proposed | 60.0% (3/5) |"),
            "{text}"
        );
        assert!(
            text.contains("1 gained, 1 lost, 1 both, 1 neither"),
            "{text}"
        );
        assert!(text.contains("two-sided p = 1.000"), "{text}");
        let elsewhere = Evaluation::from_trace(&trace("proposed", &[(50, "success")]), None);
        let err = Paired::new(&base, &elsewhere.unwrap()).unwrap_err();
        assert_eq!(err, CompareError::NoCommonSeeds);
    }
}
