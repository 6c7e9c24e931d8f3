//! Everything that allocates, opens or configures, done once before the first cycle.

use std::path::Path;

use ipc::{Ipc, IpcError, Listener, Notifier, Publisher, Subscriber};
use model::{JointKind, JointVector, RobotModel, Task, TaskError};
use shm_types::{
    Belief, Channel, ControllerChoice, Health, JointCommand, JointState, ProcessKind, StepRecord,
};

use crate::config::{ConfigError, QpBackend, RtConfig};
use crate::controllers::cartesian::CartesianParams;
use crate::controllers::grid::TargetGrid;
use crate::controllers::limits::LimitParams;
use crate::controllers::safe::Retract;
use crate::qp::{BoxQp, ClarabelQp};
use crate::tick::{Cycle, CycleParams, Solver};
use ipc::rt_setup::RtRefused;

/// ω of the retract move (rad/s): a 0.5 s time constant.
const RETRACT_OMEGA: f64 = 2.0;

/// Why rt-loop could not start.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The task file is invalid.
    #[error(transparent)]
    Task(#[from] TaskError),
    /// The task and the configuration do not fit together.
    #[error("{0}")]
    Mismatch(String),
    /// A port could not be opened.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The host refused a real-time step.
    #[error(transparent)]
    RealTime(#[from] RtRefused),
    /// The signal handlers could not be installed.
    #[error("cannot install signal handlers: {0}")]
    Signal(std::io::Error),
}

/// Builds the cycle for `task` under `config`: robot model, target grid, gains, solver.
pub fn build_cycle(task: &Task, config: &RtConfig) -> Result<Cycle, SetupError> {
    let robot = task.robot_model()?;
    let grid = TargetGrid::new(&task.controllers)
        .map_err(|e| SetupError::Mismatch(format!("{}: {e}", task.source.display())))?;
    let params = cycle_params(task, config, &robot)?;
    let solver = match config.qp_solver {
        QpBackend::ActiveSet => Solver::ActiveSet(BoxQp::default()),
        QpBackend::Clarabel => Solver::Clarabel(Box::new(ClarabelQp::new(robot.dof()))),
    };
    Ok(Cycle::new(
        robot,
        params,
        grid,
        solver,
        ipc::clock::monotonic_ns,
    ))
}

/// The cycle's parameters from the task (gains, limits, stiffness) and the configuration.
pub fn cycle_params(
    task: &Task,
    config: &RtConfig,
    robot: &RobotModel,
) -> Result<CycleParams, SetupError> {
    let dt_s = task.physics.dt_s;
    let (kp, kd) = CartesianParams::critically_damped(task.controllers.time_constant_s);
    let (posture_kp, posture_kd) =
        CartesianParams::critically_damped(config.posture_time_constant_s);
    let q_initial = robot.joint_vector(&task.robot.q_initial_rad);
    let q_safe = task
        .robot
        .q_safe_rad
        .as_ref()
        .map_or(q_initial, |q| robot.joint_vector(q));
    let mut stiffness = JointVector::zeros();
    let mut load_limit_nm = JointVector::zeros();
    for (i, joint) in robot.joints().iter().enumerate() {
        stiffness[i] = match joint.kind {
            JointKind::Revolute => task.robot.stiffness_revolute_nm_rad,
            JointKind::Prismatic => task.robot.stiffness_prismatic_n_m,
        };
        load_limit_nm[i] = 0.5 * joint.limits.effort;
    }
    if let Some(limits) = &config.load_limit_nm {
        if limits.len() != robot.dof() {
            return Err(SetupError::Mismatch(format!(
                "rt_loop.load_limit_nm has {} values, the robot has {} joints",
                limits.len(),
                robot.dof()
            )));
        }
        load_limit_nm = robot.joint_vector(limits);
    }
    Ok(CycleParams {
        dt_s,
        cartesian: CartesianParams {
            kp,
            kd,
            orientation_weight: config.orientation_weight,
            regularisation: config.regularisation,
            posture_rad: q_initial,
            posture_kp,
            posture_kd,
        },
        limits: LimitParams {
            dt_s,
            position_omega: 1.0 / config.position_limit_time_constant_s,
            margin_rad: config.position_limit_margin_deg.to_radians(),
        },
        belief_max_age_ns: (config.belief_max_age_ms * 1e6) as u64,
        choice_max_age_ns: (config.choice_max_age_ms * 1e6) as u64,
        stiffness,
        load_limit_nm,
        load_filter_gain: low_pass_gain(dt_s, config.load_filter_time_constant_s),
        safe_mode: config.safe_controller,
        retract: Retract {
            q_safe_rad: q_safe,
            omega: RETRACT_OMEGA,
            max_velocity_rad_s: config.retract_max_velocity_rad_s,
        },
        retract_after_cycles: config.retract_after_s.map(|s| (s / dt_s).ceil() as u64),
    })
}

/// Every port of rt-loop.
pub struct RtPorts {
    /// Keeps the node alive.
    pub ipc: Ipc,
    /// Joint states from the hardware role.
    pub state: Subscriber<JointState>,
    /// Woken after each state.
    pub state_ready: Listener,
    /// Beliefs from the estimator.
    pub belief: Subscriber<Belief>,
    /// Choices from policy-host.
    pub choice: Subscriber<ControllerChoice>,
    /// Commands to the hardware role.
    pub command: Publisher<JointCommand>,
    /// Notified after each command.
    pub command_ready: Notifier,
    /// State and command pairs for the estimator.
    pub step_record: Publisher<StepRecord>,
    /// rt-loop's health.
    pub health: Publisher<Health>,
}

impl RtPorts {
    /// Opens (or creates) every service under `prefix`.
    pub fn open(prefix: &str) -> Result<Self, IpcError> {
        let ipc = Ipc::new("proprio-rt-loop", prefix)?;
        Ok(Self {
            state: ipc.subscriber(Channel::JointState)?,
            state_ready: ipc.listener(Channel::JointStateReady)?,
            belief: ipc.subscriber(Channel::Belief)?,
            choice: ipc.subscriber(Channel::ControllerChoice)?,
            command: ipc.publisher(Channel::JointCommand)?,
            command_ready: ipc.notifier(Channel::JointCommandReady)?,
            step_record: ipc.publisher(Channel::StepRecord)?,
            health: ipc.publisher(Channel::Health(ProcessKind::RtLoop))?,
            ipc,
        })
    }
}

/// Loads the configuration file, or the defaults when none is given.
pub fn load_config(path: Option<&Path>) -> Result<RtConfig, SetupError> {
    match path {
        Some(path) => Ok(RtConfig::load(path)?),
        None => Ok(RtConfig::default()),
    }
}

/// The gain α of the discrete first-order low-pass x ← x + α (u − x) with time constant
/// `time_constant_s` at step `dt_s`: 1 (no filtering) for a time constant of 0.
fn low_pass_gain(dt_s: f64, time_constant_s: f64) -> f64 {
    dt_s / (time_constant_s + dt_s)
}
