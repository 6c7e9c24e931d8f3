//! rt-loop's latency histograms, recorded without allocation (see [`ipc::histogram`]).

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

fn histogram() -> Histogram<u64> {
    ipc::histogram::new_ns()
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

pub use ipc::histogram::{percentiles_us, record, summary, write_hgrm};

/// Writes every histogram of `histograms` as `<dir>/<prefix><name>.hgrm`; returns the paths.
pub fn write_all(
    dir: &Path,
    prefix: &str,
    histograms: &Histograms,
) -> std::io::Result<Vec<PathBuf>> {
    histograms
        .named()
        .into_iter()
        .map(|(name, h)| ipc::histogram::write_hgrm_in(dir, &format!("{prefix}{name}.hgrm"), h))
        .collect()
}
