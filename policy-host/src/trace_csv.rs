//! Episodes' decision traces as CSV, one row per decision: what `proprio-eval --trace` writes
//! so that a failure can be followed step by step (which controller ran, how far the modes were
//! from the true object, how far the object had been pushed).
//!
//! Columns: `method, seed, outcome, decision, time_s, controller, mode, target, object_x_m,
//! object_y_m, object_yaw_rad, pushed_m, tcp_x_m, tcp_y_m, tcp_z_m, nearest_mode_error_m,
//! entropy_nat, ess, best_chi2_mean, reseeded`, then `heft, x_m, y_m, yaw_rad` for each mode
//! (`mode0_heft, ...`), then
//! the chooser's Q-value of each controller (`q0, q1, ...`; empty for random switching, and
//! beyond its own controllers for DQN+MLE, which has one mode). The row of the last observation
//! has an empty controller and no Q-values: no choice followed it. `pushed_m` is the object's
//! distance in the table plane from where it started. `best_chi2_mean` is the mean, over the
//! steps since the decision before, of the best particle's χ² over the joints (how well the
//! likeliest hypothesis explained the encoders; `NaN` without a filter), and
//! `reseeded` the particles drawn anew from the prior in those steps.
//!
//! `proprio-eval --particle-trace` writes the filter's particles beside, one row per particle
//! and decision: `method, seed, decision, particle, object_x_m, object_y_m, object_yaw_rad,
//! weight, tcp_z_m, shared_arm`. The weights of a decision's particles sum to 1; `tcp_z_m` is
//! the height of the tool on the particle's own arm, which tells a particle whose peg rests on
//! a face from one whose peg hangs free (`shared_arm` 1: the free-space arm all unblocked
//! particles share). It shows what the modes summarise: where the hypotheses are, and which
//! of them explain the encoders.

use std::fmt::Write;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use model::task::Task;

use crate::episode::{DecisionTrace, Episode, Outcome};

/// A trace file, written an episode at a time (`proprio-eval` appends each as it ends) so that an
/// evaluation stopped early keeps the episodes it has done.
pub struct TraceFile {
    path: PathBuf,
    columns: Columns,
}

/// How many mode and Q-value columns each row has.
#[derive(Clone, Copy, Debug)]
pub struct Columns {
    /// Mode columns (4 each).
    pub modes: usize,
    /// Q-value columns, one per controller.
    pub controllers: usize,
}

impl TraceFile {
    /// Creates (or truncates) `path` and writes the header for `columns`.
    pub fn create(path: &Path, columns: Columns) -> Result<Self, String> {
        std::fs::write(path, header(columns)).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Self {
            path: path.to_path_buf(),
            columns,
        })
    }

    /// Appends the rows of `episodes` under `method`.
    pub fn append(&self, task: &Task, method: &str, episodes: &[Episode]) -> Result<(), String> {
        append_to(&self.path, &rows(task, method, self.columns, episodes))
    }
}

/// A particle trace file, written an episode at a time like [`TraceFile`].
pub struct ParticleTraceFile {
    path: PathBuf,
}

/// The particle trace's header line.
pub const PARTICLE_HEADER: &str = "method,seed,decision,particle,object_x_m,object_y_m,\
                                   object_yaw_rad,weight,tcp_z_m,shared_arm\n";

impl ParticleTraceFile {
    /// Creates (or truncates) `path` and writes the header.
    pub fn create(path: &Path) -> Result<Self, String> {
        std::fs::write(path, PARTICLE_HEADER).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Self {
            path: path.to_path_buf(),
        })
    }

    /// Appends the particles of `episodes` under `method`.
    pub fn append(&self, method: &str, episodes: &[Episode]) -> Result<(), String> {
        append_to(&self.path, &particle_rows(method, episodes))
    }
}

fn append_to(path: &Path, text: &str) -> Result<(), String> {
    std::fs::OpenOptions::new()
        .append(true)
        .open(path)
        .and_then(|mut f| f.write_all(text.as_bytes()))
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// The particle rows of `episodes` under `method`: every particle of every decision.
pub fn particle_rows(method: &str, episodes: &[Episode]) -> String {
    let mut out = String::new();
    for episode in episodes {
        for (decision, trace) in episode.trace.iter().enumerate() {
            for (k, p) in trace.particles.iter().enumerate() {
                let o = &p.object;
                let _ = writeln!(
                    out,
                    "{method},{},{decision},{k},{:.5},{:.5},{:.4},{:.6e},{:.5},{}",
                    episode.seed,
                    o.xyz_m[0],
                    o.xyz_m[1],
                    o.yaw_rad,
                    p.weight,
                    p.tcp_z_m,
                    u8::from(p.shared_arm),
                );
            }
        }
    }
    out
}

/// The header line for traces with `columns`.
pub fn header(columns: Columns) -> String {
    let mut out = String::from(
        "method,seed,outcome,decision,time_s,controller,mode,target,object_x_m,object_y_m,\
         object_yaw_rad,pushed_m,tcp_x_m,tcp_y_m,tcp_z_m,nearest_mode_error_m,entropy_nat,ess,\
         best_chi2_mean,reseeded",
    );
    for m in 0..columns.modes {
        let _ = write!(out, ",mode{m}_heft,mode{m}_x_m,mode{m}_y_m,mode{m}_yaw_rad");
    }
    for k in 0..columns.controllers {
        let _ = write!(out, ",q{k}");
    }
    out.push('\n');
    out
}

/// The rows of `episodes` under `method`; `columns` fixes the number of mode and Q-value
/// columns (missing modes and values are left empty).
pub fn rows(task: &Task, method: &str, columns: Columns, episodes: &[Episode]) -> String {
    let names = task.controllers.target_names();
    let mut out = String::new();
    for episode in episodes {
        let Some(start) = episode.trace.first() else {
            continue;
        };
        for (decision, trace) in episode.trace.iter().enumerate() {
            let action = episode.actions.get(decision).map(|a| *a as usize);
            let row = Row {
                method,
                episode,
                decision,
                action,
                names: &names,
                start,
                trace,
            };
            row.write(&mut out, columns);
        }
    }
    out
}

struct Row<'a> {
    method: &'a str,
    episode: &'a Episode,
    decision: usize,
    action: Option<usize>,
    names: &'a [&'a str],
    start: &'a DecisionTrace,
    trace: &'a DecisionTrace,
}

impl Row<'_> {
    fn write(&self, out: &mut String, columns: Columns) {
        let t = self.trace;
        let n = self.names.len().max(1);
        let (controller, mode, target) = match self.action {
            Some(a) => (
                a.to_string(),
                (a / n).to_string(),
                self.names
                    .get(a % n)
                    .map_or(String::new(), |name| name.replace('"', "\"\"")),
            ),
            None => (String::new(), String::new(), String::new()),
        };
        let o = &t.object_true;
        let pushed_m = o.planar_distance_m(&self.start.object_true);
        let error = t
            .nearest_mode_error_m()
            .map_or(String::new(), |e| format!("{e:.5}"));
        let _ = write!(
            out,
            "{},{},{},{},{:.3},{controller},{mode},\"{target}\",{:.5},{:.5},{:.4},{pushed_m:.5},\
             {:.5},{:.5},{:.5},{error},{:.3},{:.1},{:.3},{}",
            self.method,
            self.episode.seed,
            outcome_name(self.episode.outcome),
            self.decision,
            t.time_s,
            o.xyz_m[0],
            o.xyz_m[1],
            o.yaw_rad,
            t.tcp_m[0],
            t.tcp_m[1],
            t.tcp_m[2],
            t.entropy_upper_bound_nat,
            t.effective_sample_size,
            t.filter_fit.best_chi2_mean,
            t.filter_fit.reseeded,
        );
        for m in 0..columns.modes {
            match t.modes.get(m) {
                Some(c) => {
                    let _ = write!(
                        out,
                        ",{:.4},{:.5},{:.5},{:.4}",
                        c.heft, c.object.xyz_m[0], c.object.xyz_m[1], c.object.yaw_rad
                    );
                }
                None => out.push_str(",,,,"),
            }
        }
        for k in 0..columns.controllers {
            match t.q_values.get(k) {
                Some(q) => {
                    let _ = write!(out, ",{q:.4}");
                }
                None => out.push(','),
            }
        }
        out.push('\n');
    }
}

/// The outcome as the CSV spells it.
pub fn outcome_name(outcome: Outcome) -> &'static str {
    match outcome {
        Outcome::Success => "success",
        Outcome::Timeout => "timeout",
        Outcome::LoadLimit => "load_limit",
        Outcome::ObjectLost => "object_lost",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::FilterFit;
    use crate::episode::trace::{ModeTrace, PlanarPose};

    fn planar(x: f64, y: f64) -> PlanarPose {
        PlanarPose {
            xyz_m: [x, y, 0.0],
            yaw_rad: 0.0,
        }
    }

    fn trace(object_x: f64, q_values: Vec<f32>) -> DecisionTrace {
        DecisionTrace {
            time_s: 0.5,
            object_true: planar(object_x, 0.0),
            tcp_m: [0.5, 0.0, 0.2],
            modes: vec![ModeTrace {
                heft: 1.0,
                object: planar(0.6, 0.0),
                position_sigma_m: [0.01, 0.01],
            }],
            entropy_upper_bound_nat: -3.0,
            effective_sample_size: 250.0,
            filter_fit: FilterFit {
                best_chi2_mean: 7.25,
                reseeded: 75,
            },
            q_values,
            particles: Vec::new(),
        }
    }

    /// An episode of one decision (`action`) and the last observation.
    fn one_decision(
        seed: u64,
        outcome: Outcome,
        action: u32,
        trace: [DecisionTrace; 2],
    ) -> Episode {
        Episode {
            seed,
            outcome,
            observations: vec![vec![], vec![]],
            actions: vec![action],
            steps: 100,
            starved_steps: 0,
            fallback_cycles: 0,
            trace: Vec::from(trace),
            truth_distance_sigma: Vec::new(),
        }
    }

    /// The shipped straight PEG-IN-HOLE task, whose target names the rows spell.
    fn peg_task() -> Task {
        Task::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../assets/tasks/peg-in-hole.toml"),
        )
        .unwrap()
    }

    #[test]
    fn one_row_per_observation_with_the_push_and_the_chosen_target() {
        let task = peg_task();
        let episode = one_decision(
            3,
            Outcome::ObjectLost,
            11,
            [
                trace(0.6, vec![-40.0, -41.5, -42.25]),
                trace(0.7, Vec::new()),
            ],
        );
        let columns = Columns {
            modes: 2,
            controllers: 3,
        };
        let text = header(columns) + &rows(&task, "proposed", columns, &[episode]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        let width = lines[0].split(',').count();
        assert!(lines.iter().all(|l| l.split(',').count() == width));
        assert!(
            lines[0].ends_with(",mode1_yaw_rad,q0,q1,q2"),
            "{}",
            lines[0]
        );
        // Controller 11 is mode 1's second target, "insert".
        assert!(lines[1].starts_with("proposed,3,object_lost,0,0.500,11,1,\"insert\",0.60000"));
        assert!(
            lines[1].ends_with(",,,,,-40.0000,-41.5000,-42.2500"),
            "{}",
            lines[1]
        );
        let last: Vec<&str> = lines[2].split(',').collect();
        assert_eq!(last[5], "", "no choice follows the last observation");
        assert_eq!(last[11], "0.10000", "pushed 10 cm from the start");
        assert_eq!(last[15], "0.10000", "the one mode is 10 cm from the truth");
        assert_eq!(&last[18..20], &["7.250", "75"], "the filter's fit");
        assert_eq!(&last[last.len() - 7..], &["", "", "", "", "", "", ""]);
    }

    #[test]
    fn the_comparison_reads_back_each_episodes_outcome_and_last_time() {
        let task = peg_task();
        let mut last = trace(0.6, Vec::new());
        last.time_s = 31.5;
        let episodes = [
            one_decision(4, Outcome::Success, 2, [trace(0.6, vec![1.0]), last]),
            one_decision(
                5,
                Outcome::LoadLimit,
                3,
                [trace(0.6, vec![1.0]), trace(0.6, vec![])],
            ),
        ];
        let columns = Columns {
            modes: 2,
            controllers: 20,
        };
        let text = header(columns) + &rows(&task, "DQN+MLE", columns, &episodes);
        let read = crate::compare::Evaluation::from_trace(&text, None).unwrap();
        assert_eq!(read.method, "DQN+MLE");
        assert_eq!(read.successes(), 1);
        assert_eq!(read.episodes[&4].time_s, 31.5);
        assert_eq!(read.episodes[&5].outcome, "load_limit");
    }

    #[test]
    fn one_particle_row_per_particle_and_decision() {
        let particle = |x: f64, weight: f64, shared_arm: bool| crate::episode::ParticleTrace {
            object: planar(x, 0.01),
            weight,
            tcp_z_m: 0.05,
            shared_arm,
        };
        let mut first = trace(0.6, Vec::new());
        first.particles = vec![particle(0.61, 0.75, true), particle(0.59, 0.25, false)];
        let episode = one_decision(7, Outcome::Timeout, 1, [first, trace(0.6, Vec::new())]);
        let text = PARTICLE_HEADER.to_string() + &particle_rows("proposed", &[episode]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines.len(),
            3,
            "two particles at the first decision, none recorded after"
        );
        assert!(lines.iter().all(|l| l.split(',').count() == 10));
        assert_eq!(
            lines[2],
            "proposed,7,0,1,0.59000,0.01000,0.0000,2.500000e-1,0.05000,0"
        );
    }
}
