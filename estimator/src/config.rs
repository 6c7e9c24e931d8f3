//! The estimator's configuration: the `[estimator]` table of the system's TOML file.

use std::path::{Path, PathBuf};

use serde::Deserialize;

/// The `[estimator]` table.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorConfig {
    /// Number of particles N_P. The paper uses 300.
    pub particles: usize,
    /// Encoder noise σ of the likelihood as a multiple of the task's encoder σ (1 or 2 in the
    /// paper's active-localisation study).
    pub sigma_multiplier: f64,
    /// Resample when the effective sample size falls below this fraction of N_P.
    pub resample_threshold: f64,
    /// GMM components N_G. The paper uses 2.
    pub components: usize,
    /// EM starts from a fresh k-medoids seeding every this many steps (and after every
    /// re-initialisation); in between from the previous step's mixture. Both are tried at a
    /// seeding step and the likelier kept.
    pub reseed_gmm_every_steps: u64,
    /// Solver substeps of the motion model's worlds with the arm (the task's value if absent).
    /// The full world and the arm-only world use the same, so that an arm of its own and the
    /// shared arm move alike in free space; the object-only world keeps the task's.
    pub solver_iterations: Option<u32>,
    /// A particle whose object is farther than this from every link, at both ends of the step
    /// (plus what the motion in between can add), cannot be touched this step (m).
    pub touch_margin_m: f64,
    /// A particle's arm rejoins the shared free-space arm once within this of it (rad).
    pub rejoin_tolerance_rad: f64,
    /// An object slower than these for `rest_steps` steps, under a noise wrench inside the
    /// fraction `rest_friction_fraction` of its static friction, is at rest and not simulated.
    pub rest_speed_m_s: f64,
    /// Angular speed of an object at rest (rad/s).
    pub rest_angular_speed_rad_s: f64,
    /// Steps below the rest speeds before an object counts as at rest.
    pub rest_steps: u32,
    /// Fraction of μ m g the noise wrench must stay under for an object at rest to stay put.
    pub rest_friction_fraction: f64,
    /// Roughening bandwidth: each copy made by resampling has its object's horizontal position
    /// and yaw jittered, once its arm is free and its object at rest, by this times the
    /// standard deviations of the mixture component it belongs to (0: no roughening).
    pub roughening: f64,
    /// Whether each copy is pulled towards its component's mean by 1 − √(1 − h²) of its offset
    /// before the jitter (Liu and West's shrinkage), so roughening keeps the component's spread.
    pub roughening_shrinks: bool,
    /// How long a copy's arm must have been in contact before the copy is roughened too (s),
    /// with a jitter that does not push its object deeper into the arm; a refused jitter waits
    /// for the next step's draw. `inf`: the copy waits until its arm is free, which a long
    /// contact (a peg resting on a rim) can put off for the whole of it. Decision 0019.
    pub roughening_contact_wait_s: f64,
    /// The ESS (fraction of N_P) below which the step is flagged as starvation.
    pub starvation_ess_fraction: f64,
    /// The best particle's χ² (normalised squared residual over the joints) above which the
    /// likelihood is degenerate: no particle explains the measurement.
    pub degenerate_chi2: f64,
    /// On a degenerate likelihood, or a lasting inconsistency, this fraction of the particles is
    /// drawn anew from the prior.
    pub reseed_fraction: f64,
    /// A lasting inconsistency: the best particle's χ², averaged over the last
    /// `inconsistency_fast_steps`, has risen this far above its average over the last
    /// `inconsistency_slow_steps` (`consistency.rs`); `inf` turns the check off.
    pub inconsistency_rise_chi2: f64,
    /// The fast average's window (steps; 400 is 2 s at 200 Hz).
    pub inconsistency_fast_steps: u32,
    /// The slow average's window (steps).
    pub inconsistency_slow_steps: u32,
    /// Seed of the filter's random streams.
    pub seed: u64,
    /// Records behind the newest that are still propagated one by one when the estimator falls
    /// behind; older ones are dropped and the particles' arms re-anchored at the measurement.
    pub max_catch_up: usize,
    /// Threads that step the particles' worlds, each with worlds of its own (1: the
    /// estimator's own thread only). Reproducible for a given count; other counts give other,
    /// equally valid, samples (`motion.rs`).
    pub threads: usize,
    /// CPU core to pin to, if any.
    pub cpu_core: Option<usize>,
    /// Folder for histograms.
    pub output_dir: PathBuf,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        Self {
            particles: 300,
            sigma_multiplier: 1.0,
            resample_threshold: 0.5,
            components: 2,
            reseed_gmm_every_steps: 20,
            solver_iterations: Some(1),
            touch_margin_m: 0.003,
            rejoin_tolerance_rad: 5e-4,
            rest_speed_m_s: 1e-3,
            rest_angular_speed_rad_s: 1e-2,
            rest_steps: 10,
            rest_friction_fraction: 0.5,
            roughening: 0.35,
            roughening_shrinks: false,
            roughening_contact_wait_s: 4.0,
            starvation_ess_fraction: 0.05,
            degenerate_chi2: 41.0,
            reseed_fraction: 0.25,
            inconsistency_rise_chi2: 0.75,
            inconsistency_fast_steps: 400,
            inconsistency_slow_steps: 12_000,
            seed: 1,
            max_catch_up: 3,
            threads: 1,
            cpu_core: None,
            output_dir: PathBuf::from("."),
        }
    }
}

/// The field of a configuration that is out of range, and what it should be.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("field `estimator.{field}`: expected {expected}")]
pub struct InvalidField {
    /// The field, as the `[estimator]` table spells it.
    pub field: &'static str,
    /// What was expected.
    pub expected: &'static str,
}

/// Why the configuration was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read, is not TOML, or its table is not the schema.
    #[error(transparent)]
    Table(#[from] ipc::options::TableError),
    /// A value out of range.
    #[error("{}: field `estimator.{field}`: expected {expected}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// The field.
        field: &'static str,
        /// What was expected.
        expected: &'static str,
    },
}

impl EstimatorConfig {
    /// Reads the `[estimator]` table of `path`.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let config: Self = ipc::options::table(path, "estimator")?;
        config.validate(path)?;
        Ok(config)
    }

    /// Checks ranges; `file` names the source in errors.
    pub fn validate(&self, file: &Path) -> Result<(), ConfigError> {
        self.check().map_err(|e| ConfigError::Invalid {
            file: file.to_path_buf(),
            field: e.field,
            expected: e.expected,
        })
    }

    /// Checks ranges, whatever the source of the values: a file (`validate`) or the flags of a
    /// command line, which name the field in their own terms.
    pub fn check(&self) -> Result<(), InvalidField> {
        let fraction = |v: f64| v.is_finite() && (0.0..=1.0).contains(&v);
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let windows = self.inconsistency_fast_steps > 0
            && self.inconsistency_fast_steps < self.inconsistency_slow_steps;
        let checks: [(&'static str, bool, &'static str); 18] = [
            (
                "threads",
                (1..=64).contains(&self.threads),
                "1..=64 threads",
            ),
            (
                "reseed_gmm_every_steps",
                self.reseed_gmm_every_steps > 0,
                "a count > 0",
            ),
            (
                "particles",
                (1..=10_000).contains(&self.particles),
                "1..=10000 particles",
            ),
            (
                "sigma_multiplier",
                positive(self.sigma_multiplier),
                "a multiple > 0",
            ),
            (
                "resample_threshold",
                fraction(self.resample_threshold),
                "a fraction in [0, 1]",
            ),
            (
                "components",
                (1..=shm_types::MAX_GMM_COMPONENTS).contains(&self.components),
                "1..=4 components",
            ),
            (
                "touch_margin_m",
                positive(self.touch_margin_m),
                "a distance > 0",
            ),
            (
                "rejoin_tolerance_rad",
                positive(self.rejoin_tolerance_rad),
                "an angle > 0",
            ),
            (
                "rest_friction_fraction",
                fraction(self.rest_friction_fraction),
                "a fraction in [0, 1]",
            ),
            (
                "roughening",
                self.roughening.is_finite() && self.roughening >= 0.0,
                "a bandwidth >= 0",
            ),
            (
                "roughening",
                !self.roughening_shrinks || self.roughening <= 1.0,
                "a bandwidth <= 1 when roughening shrinks",
            ),
            (
                "roughening_contact_wait_s",
                self.roughening_contact_wait_s >= 0.0,
                "a duration >= 0 s, or inf",
            ),
            (
                "starvation_ess_fraction",
                fraction(self.starvation_ess_fraction),
                "a fraction in [0, 1]",
            ),
            (
                "degenerate_chi2",
                positive(self.degenerate_chi2),
                "a χ² > 0",
            ),
            (
                "reseed_fraction",
                fraction(self.reseed_fraction),
                "a fraction in [0, 1]",
            ),
            (
                "inconsistency_rise_chi2",
                self.inconsistency_rise_chi2 > 0.0,
                "a χ² > 0 (inf: no check)",
            ),
            (
                "inconsistency_fast_steps",
                windows,
                "a count > 0 below `inconsistency_slow_steps`",
            ),
            (
                "inconsistency_slow_steps",
                windows,
                "a count above `inconsistency_fast_steps`",
            ),
        ];
        if let Some(&(field, _, expected)) = checks.iter().find(|(_, ok, _)| !ok) {
            return Err(InvalidField { field, expected });
        }
        if self.threads > 1 && self.cpu_core.is_some() {
            // Threads inherit the pinned thread's affinity: every worker would share its core.
            return Err(InvalidField {
                field: "threads",
                expected: "1 with `cpu_core` set (workers would all share the pinned core), \
                           or `cpu_core` left out",
            });
        }
        if self
            .solver_iterations
            .is_some_and(|n| !(1..=64).contains(&n))
        {
            return Err(InvalidField {
                field: "solver_iterations",
                expected: "1..=64 iterations",
            });
        }
        Ok(())
    }

    /// The lasting-inconsistency monitor's settings.
    pub fn consistency(&self) -> crate::consistency::ConsistencySettings {
        crate::consistency::ConsistencySettings {
            rise_chi2: self.inconsistency_rise_chi2,
            fast_steps: self.inconsistency_fast_steps,
            slow_steps: self.inconsistency_slow_steps,
            clip_chi2: self.degenerate_chi2,
        }
    }
}
