//! rt-loop's configuration: the `[rt_loop]` table of a TOML file, with command-line overrides.
//! Every error names the file, the field and what was expected.

use std::path::{Path, PathBuf};

use serde::Deserialize;

/// How the cycle wakes for each `JointState`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum WakeMode {
    /// Sleep on the hardware role's `joint_state/ready` event.
    Event,
    /// Sleep to just before the state is due, then poll the subscriber within a bounded window;
    /// fall back to the event when the window passes. Needs a periodic hardware role.
    Poll,
}

/// Which solver runs the QP.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum QpBackend {
    /// Our allocation-free active-set solver (default).
    ActiveSet,
    /// clarabel, updated in place; allocates once per solve.
    Clarabel,
}

/// The safe controller used when the belief, the choice or the QP fails.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum SafeMode {
    /// Decelerate to rest within the limits.
    Hold,
    /// Move to the task's safe pose.
    Retract,
}

/// The `[rt_loop]` table.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RtConfig {
    /// CPU core to pin the process to; none to leave it unpinned.
    pub cpu_core: Option<usize>,
    /// SCHED_FIFO priority (1–99); none to stay SCHED_OTHER (then `allow_non_rt` is required).
    pub fifo_priority: Option<i32>,
    /// `mlockall` the process and pre-fault its stack.
    pub lock_memory: bool,
    /// Wake strategy.
    pub wake: WakeMode,
    /// Poll mode: start polling this long before the state is due (µs).
    pub poll_margin_us: u64,
    /// Poll mode: stop polling this long after the state was due, and wait on the event (µs).
    pub poll_window_us: u64,
    /// A command later than this after its state's stamp is a deadline miss (µs).
    pub deadline_us: u64,
    /// A belief older than this (by the stamps of their states) is stale (ms).
    pub belief_max_age_ms: f64,
    /// A controller choice older than this is stale (ms).
    pub choice_max_age_ms: f64,
    /// QP solver.
    pub qp_solver: QpBackend,
    /// Safe controller on a fault.
    pub safe_controller: SafeMode,
    /// While faulted, switch from hold to retract after this long (s); never if absent.
    pub retract_after_s: Option<f64>,
    /// Retract moves at most this fast per joint (rad/s).
    pub retract_max_velocity_rad_s: f64,
    /// Load limit per joint on K (q_d − q) (N·m); half of each joint's effort limit if absent.
    pub load_limit_nm: Option<Vec<f64>>,
    /// Time constant of the first-order low-pass on the tracking error q_d − q that the load
    /// check compares (s); 0 checks every raw sample. Encoder noise passes into the raw error
    /// one to one (1° on a 200 N·m/rad joint is 3.5 N·m), a sustained load does not average out.
    pub load_filter_time_constant_s: f64,
    /// Keep the reference this far inside the position limits (deg).
    pub position_limit_margin_deg: f64,
    /// Time constant of the critically damped position-limit rows (s).
    pub position_limit_time_constant_s: f64,
    /// Weight of the orientation error relative to the position error (m²/rad²).
    pub orientation_weight: f64,
    /// Weight λ of the joint-space regularisation that keeps the redundancy well posed.
    pub regularisation: f64,
    /// Time constant of the null-space posture pull towards the initial configuration (s).
    pub posture_time_constant_s: f64,
    /// Folder for the `.hgrm` histograms and fault dumps.
    pub output_dir: PathBuf,
    /// Health is published every this many cycles.
    pub health_every_cycles: u64,
}

impl Default for RtConfig {
    fn default() -> Self {
        Self {
            cpu_core: None,
            fifo_priority: Some(80),
            lock_memory: true,
            wake: WakeMode::Poll,
            poll_margin_us: 300,
            poll_window_us: 1500,
            deadline_us: 1000,
            belief_max_age_ms: 50.0,
            choice_max_age_ms: 1500.0,
            qp_solver: QpBackend::ActiveSet,
            safe_controller: SafeMode::Hold,
            retract_after_s: None,
            retract_max_velocity_rad_s: 0.5,
            load_limit_nm: None,
            load_filter_time_constant_s: 0.05,
            position_limit_margin_deg: 2.0,
            position_limit_time_constant_s: 0.1,
            orientation_weight: 0.1,
            regularisation: 1e-3,
            posture_time_constant_s: 1.0,
            output_dir: PathBuf::from("."),
            health_every_cycles: 40,
        }
    }
}

/// Why the configuration was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read, is not TOML, or its table is not the schema.
    #[error(transparent)]
    Table(#[from] ipc::options::TableError),
    /// A value out of range.
    #[error("{}: field `rt_loop.{field}`: expected {expected}", file.display())]
    Invalid {
        /// The file (or `<command line>`).
        file: PathBuf,
        /// The field.
        field: &'static str,
        /// What was expected.
        expected: String,
    },
}

impl RtConfig {
    /// Reads the `[rt_loop]` table of `path` (other tables belong to other processes).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let config: Self = ipc::options::table(path, "rt_loop")?;
        config.validate(path)?;
        Ok(config)
    }

    /// Checks ranges; `file` names the source in errors.
    pub fn validate(&self, file: &Path) -> Result<(), ConfigError> {
        let invalid = |field, expected: &str| ConfigError::Invalid {
            file: file.to_path_buf(),
            field,
            expected: expected.to_string(),
        };
        if self.fifo_priority.is_some_and(|p| !(1..=99).contains(&p)) {
            return Err(invalid("fifo_priority", "a SCHED_FIFO priority in 1..=99"));
        }
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let checks: [(&'static str, bool, &str); 9] = [
            (
                "belief_max_age_ms",
                positive(self.belief_max_age_ms),
                "a time > 0",
            ),
            (
                "choice_max_age_ms",
                positive(self.choice_max_age_ms),
                "a time > 0",
            ),
            (
                "retract_max_velocity_rad_s",
                positive(self.retract_max_velocity_rad_s),
                "a speed > 0",
            ),
            (
                "position_limit_margin_deg",
                self.position_limit_margin_deg.is_finite() && self.position_limit_margin_deg >= 0.0,
                "an angle >= 0",
            ),
            (
                "position_limit_time_constant_s",
                positive(self.position_limit_time_constant_s),
                "a time > 0",
            ),
            (
                "orientation_weight",
                positive(self.orientation_weight),
                "a weight > 0",
            ),
            (
                "regularisation",
                positive(self.regularisation),
                "a weight > 0",
            ),
            (
                "posture_time_constant_s",
                positive(self.posture_time_constant_s),
                "a time > 0",
            ),
            (
                "health_every_cycles",
                self.health_every_cycles > 0,
                "a count > 0",
            ),
        ];
        if let Some((field, _, expected)) = checks.iter().find(|(_, ok, _)| !ok) {
            return Err(invalid(field, expected));
        }
        let time = self.load_filter_time_constant_s;
        if !(time.is_finite() && time >= 0.0) {
            return Err(invalid("load_filter_time_constant_s", "a time >= 0"));
        }
        if self.retract_after_s.is_some_and(|t| !positive(t)) {
            return Err(invalid("retract_after_s", "a time > 0"));
        }
        if let Some(limits) = &self.load_limit_nm
            && limits.iter().any(|v| !positive(*v))
        {
            return Err(invalid("load_limit_nm", "torques > 0"));
        }
        Ok(())
    }
}
