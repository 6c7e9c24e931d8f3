//! Latency histograms, recorded without allocation, and written as standard `.hgrm` percentile
//! files (the HdrHistogram "percentile distribution" text format, values in µs).

use std::io::Write;
use std::path::{Path, PathBuf};

use hdrhistogram::Histogram;

/// The histograms rt-loop keeps, all in ns.
pub struct Histograms {
    /// State stamp (published by the hardware role) → command sent.
    pub state_to_command: Histogram<u64>,
    /// State received → command ready: the cycle's compute time.
    pub compute: Histogram<u64>,
    /// |interval between state arrivals − the nominal period|.
    pub period_jitter: Histogram<u64>,
    /// QP solve time.
    pub qp_solve: Histogram<u64>,
    /// Age of the belief used, by the stamps of their states.
    pub belief_age: Histogram<u64>,
    /// Age of the controller choice used.
    pub choice_age: Histogram<u64>,
}

/// Largest value recorded (60 s); larger ones saturate, none is dropped.
const HIGHEST_NS: u64 = 60_000_000_000;

/// Significant decimal digits kept.
const SIGNIFICANT_DIGITS: u8 = 3;

/// Sub-buckets per bucket for 3 significant digits: the power of two ≥ 2 · 10³.
const SUB_BUCKETS: u32 = 2048;

fn histogram() -> Histogram<u64> {
    let mut h = Histogram::new_with_bounds(1, HIGHEST_NS, SIGNIFICANT_DIGITS)
        .expect("valid histogram bounds");
    // Never resize (and so never allocate) while recording.
    h.auto(false);
    h
}

impl Default for Histograms {
    fn default() -> Self {
        Self::new()
    }
}

impl Histograms {
    /// Empty histograms (allocates their counts once).
    pub fn new() -> Self {
        Self {
            state_to_command: histogram(),
            compute: histogram(),
            period_jitter: histogram(),
            qp_solve: histogram(),
            belief_age: histogram(),
            choice_age: histogram(),
        }
    }

    /// Every histogram with its file stem.
    pub fn named(&self) -> [(&'static str, &Histogram<u64>); 6] {
        [
            ("state_to_command", &self.state_to_command),
            ("cycle_compute", &self.compute),
            ("period_jitter", &self.period_jitter),
            ("qp_solve", &self.qp_solve),
            ("belief_age", &self.belief_age),
            ("choice_age", &self.choice_age),
        ]
    }
}

/// Records `value_ns`, saturating at the histogram's range. Allocation-free.
pub fn record(h: &mut Histogram<u64>, value_ns: u64) {
    h.saturating_record(value_ns.max(1));
}

/// p50, p99, p99.9, p99.99 and max of `h`, in µs.
pub fn percentiles_us(h: &Histogram<u64>) -> [f64; 5] {
    let us = |ns: u64| ns as f64 / 1e3;
    [
        us(h.value_at_quantile(0.5)),
        us(h.value_at_quantile(0.99)),
        us(h.value_at_quantile(0.999)),
        us(h.value_at_quantile(0.9999)),
        us(h.max()),
    ]
}

/// A one-line summary of `h`.
pub fn summary(name: &str, h: &Histogram<u64>) -> String {
    if h.is_empty() {
        return format!("{name}: no samples");
    }
    let [p50, p99, p999, p9999, max] = percentiles_us(h);
    format!(
        "{name}: n {} p50 {p50:.1} µs p99 {p99:.1} µs p99.9 {p999:.1} µs p99.99 {p9999:.1} µs max {max:.1} µs",
        h.len()
    )
}

/// Writes `h` as a `.hgrm` percentile distribution, values in µs.
pub fn write_hgrm(path: &Path, h: &Histogram<u64>) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        out,
        "{:>12} {:>14} {:>10} {:>14}\n",
        "Value", "Percentile", "TotalCount", "1/(1-Percentile)"
    )?;
    let mut total = 0u64;
    if !h.is_empty() {
        for step in h.iter_quantiles(5) {
            total += step.count_since_last_iteration();
            let value_us = step.value_iterated_to() as f64 / 1e3;
            let quantile = step.quantile_iterated_to();
            if quantile < 1.0 {
                writeln!(
                    out,
                    "{value_us:>12.3} {quantile:>14.12} {total:>10} {:>14.2}",
                    1.0 / (1.0 - quantile)
                )?;
            } else {
                writeln!(out, "{value_us:>12.3} {quantile:>14.12} {total:>10}")?;
            }
        }
    }
    writeln!(
        out,
        "#[Mean    = {:>12.3}, StdDeviation   = {:>12.3}]",
        h.mean() / 1e3,
        h.stdev() / 1e3
    )?;
    writeln!(
        out,
        "#[Max     = {:>12.3}, Total count    = {:>12}]",
        h.max() as f64 / 1e3,
        h.len()
    )?;
    writeln!(
        out,
        "#[Buckets = {:>12}, SubBuckets     = {:>12}]",
        h.buckets(),
        SUB_BUCKETS
    )?;
    out.flush()
}

/// Writes every histogram of `histograms` as `<dir>/<prefix><name>.hgrm`; returns the paths.
pub fn write_all(
    dir: &Path,
    prefix: &str,
    histograms: &Histograms,
) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut written = Vec::new();
    for (name, h) in histograms.named() {
        let path = dir.join(format!("{prefix}{name}.hgrm"));
        write_hgrm(&path, h)?;
        written.push(path);
    }
    Ok(written)
}
