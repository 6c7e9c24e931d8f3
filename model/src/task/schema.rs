//! The task file's schema, as TOML sees it. Units are in the field names.
//!
//! `docs/task-file.md` documents every field; `assets/tasks/` holds the shipped tasks.

use serde::Deserialize;

/// Format version this build reads.
pub const TASK_FORMAT_VERSION: u32 = 1;

/// A whole task file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Task {
    /// The file this task was read from; relative paths inside it resolve against its folder.
    #[serde(skip)]
    pub source: std::path::PathBuf,
    /// Must equal [`TASK_FORMAT_VERSION`].
    pub format_version: u32,
    /// Short task name, for logs and reports.
    pub name: String,
    /// One line on what the task is.
    #[serde(default)]
    pub description: String,
    /// The robot, its controller gains and its tool.
    pub robot: RobotSpec,
    /// Encoder noise of the measured joint positions.
    #[serde(default)]
    pub encoder: EncoderSpec,
    /// Time step, solver and gravity.
    #[serde(default)]
    pub physics: PhysicsSpec,
    /// Ornstein–Uhlenbeck force noise on the object.
    pub object_noise: ObjectNoiseSpec,
    /// Static scene parts: table, walls, the hole part when it is fixed.
    #[serde(default, rename = "fixture")]
    pub fixtures: Vec<BodySpec>,
    /// The manipulated object, whose pose is uncertain.
    pub object: ObjectSpec,
    /// The initial belief b₀ over the object pose.
    pub prior: PriorSpec,
    /// The grid of goal-directed motion controllers.
    #[serde(default)]
    pub controllers: ControllersSpec,
    /// How the policy acts and when an episode ends.
    #[serde(default)]
    pub episode: EpisodeSpec,
    /// When an episode succeeds; absent for scenes that are not benchmark tasks.
    pub goal: Option<GoalSpec>,
}

/// The high-level controller's rhythm and the episode's limits (paper, V-A).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EpisodeSpec {
    /// Period of the policy's choices (s); the paper's 2 Hz is 0.5. A whole number of steps.
    #[serde(default = "default_action_period")]
    pub action_period_s: f64,
    /// The episode fails when the goal is not reached within this many choices.
    #[serde(default = "default_max_actions")]
    pub max_actions: u32,
    /// The episode fails when the object ends up farther than this from where it started (m),
    /// out of the robot's reach for the task; no such limit when absent.
    pub object_leash_m: Option<f64>,
}

impl Default for EpisodeSpec {
    fn default() -> Self {
        Self {
            action_period_s: default_action_period(),
            max_actions: default_max_actions(),
            object_leash_m: None,
        }
    }
}

/// The goal condition of a benchmark task.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum GoalSpec {
    /// dist(x, x_goal) < ε (paper, eq. 8): the true TCP within `tolerance_m` of a point given
    /// in the object frame (the bottom of a hole, say).
    TcpAt {
        /// The goal point in the object frame (m).
        xyz_m: [f64; 3],
        /// ε (m).
        tolerance_m: f64,
    },
    /// The belief's entropy bound below a threshold (paper, eq. 9), over the object
    /// dimensions listed: the bound of the mixture's marginal on them.
    EntropyBelow {
        /// H_thresh (nat); the paper's is −8.
        threshold_nat: f64,
        /// The object dimensions whose marginal counts.
        dimensions: Vec<ObjectDimension>,
    },
}

/// One dimension of the object's pose in the belief.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum ObjectDimension {
    /// World x of the position.
    PositionX,
    /// World y of the position.
    PositionY,
    /// World z of the position.
    PositionZ,
    /// Tangent-space rotation about world x.
    OrientationX,
    /// Tangent-space rotation about world y.
    OrientationY,
    /// Tangent-space rotation about world z (yaw, for small tilts).
    OrientationZ,
}

/// The motion controllers: n Cartesian TCP targets per object mode (paper, IV-B), so
/// N_C = n · N_G controllers. Controller index a selects mode a / n and target a % n.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ControllersSpec {
    /// Time constant of the critically damped Cartesian error dynamics (s); the paper uses 0.2.
    #[serde(default = "default_time_constant")]
    pub time_constant_s: f64,
    /// The targets, each a TCP pose in the frame of an object mode.
    #[serde(default, rename = "target")]
    pub targets: Vec<TargetSpec>,
    /// Guarded approaches: lift, cross at a safe height, then descend. Absent: every controller
    /// drives straight to its target, as in the paper.
    #[serde(default)]
    pub transit: Option<TransitSpec>,
}

impl ControllersSpec {
    /// The targets' names, in the order of their controller indices within a mode.
    pub fn target_names(&self) -> Vec<&str> {
        self.targets.iter().map(|t| t.name.as_str()).collect()
    }
}

/// A guarded approach, in the frame of the target's object mode (z up from the object).
///
/// Let d be the TCP's horizontal distance to the target and z its height. The controller drives
/// straight to the target while d ≤ `capture_radius_m` + `funnel_slope` · max(0, `height_m` − z):
/// a funnel, wider lower down, so that small shifts of the belief do not interrupt a descent.
/// Outside the funnel, below `height_m` − `lift_band_m`, it lifts straight up; higher, it
/// crosses to above the target at `height_m` (or at the target's own height, if higher).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TransitSpec {
    /// The crossing height above the object frame (m).
    pub height_m: f64,
    /// The funnel's radius at the crossing height (m).
    pub capture_radius_m: f64,
    /// How much the funnel widens per metre below the crossing height.
    #[serde(default)]
    pub funnel_slope: f64,
    /// How far below the crossing height a lift may end and the crossing begin (m).
    #[serde(default = "default_lift_band")]
    pub lift_band_m: f64,
    /// Once a move has begun to cross, it keeps its controller, whatever the policy chooses,
    /// until it has come down (within `lift_band_m` of the target's height, or onto a search's
    /// face) or for at most this long (s). 0, the default: every choice goes through at once.
    #[serde(default)]
    pub hold_s: f64,
}

/// One Cartesian target of the grid.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// Name, for logs.
    pub name: String,
    /// Desired TCP pose in the object frame.
    pub pose: PoseSpec,
    /// A touch: the point beside the object, in the object frame, that the guarded approach
    /// reaches first. Once the TCP is low beside it (within the transit's `capture_radius_m` of
    /// the segment from it to the target, and no more than `lift_band_m` above it), the goal is
    /// the target, so the last move is sideways, onto a face. Needs `[controllers.transit]`.
    #[serde(default)]
    pub approach_xyz_m: Option<[f64; 3]>,
    /// A search: when the descent onto this target is blocked, the tool circles and turns about
    /// the target until it gives way (rule in [`SearchSpec`]).
    #[serde(default)]
    pub search: Option<SearchSpec>,
}

/// A search for an opening below the target, for an insertion whose target is known only to a
/// few millimetres and degrees (in the frame of the target's object mode, z up).
///
/// It acts by the tool's height z (the reference less the low-passed tracking error: a single
/// reading carries the encoders' noise), at the scale s = clamp((z − `engage_m` + `fade_m`) /
/// `fade_m`, 0, 1): fully at or above `engage_m` (set it just below the face a blocked tool
/// would rest on), not at all once the tool has sunk `fade_m` below it into the opening. Its
/// clock starts when the waypoint is the target and the tool has come within `fade_m` above
/// `engage_m`. t seconds later the goal is the target moved sideways by s · r(t) in the
/// direction of angle 2π t / `circle_period_s`, with r(t) rising from 0 to `radius_m` and back
/// every `spiral_period_s` (a spiral out and in), turned about the vertical through the TCP by
/// s · `yaw_rad` · sin(2π t / `yaw_period_s`), and raised to no more than s · `press_m` below
/// the tool, so that a blocked tool presses lightly enough to slide instead of being bent aside
/// by its own press.
///
/// The clock is the rule's one piece of state; the cycle resets it when the controller changes,
/// when the waypoint is no longer the target and at a new episode. With a transit, the funnel
/// is wider by `radius_m` while the clock runs.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SearchSpec {
    /// The largest sideways move of the TCP (m).
    pub radius_m: f64,
    /// The period of one circle (s).
    pub circle_period_s: f64,
    /// The period of one spiral, from the target out to `radius_m` and back (s).
    pub spiral_period_s: f64,
    /// The amplitude of the turn about the vertical (rad).
    #[serde(default)]
    pub yaw_rad: f64,
    /// The period of the turn (s).
    #[serde(default = "default_yaw_period")]
    pub yaw_period_s: f64,
    /// The height of the measured TCP at and above which the search acts fully (m).
    pub engage_m: f64,
    /// How far below `engage_m` the search fades out (m).
    pub fade_m: f64,
    /// How far below the measured TCP the goal may be while searching (m).
    pub press_m: f64,
    /// How long a search, once its clock has started, keeps its controller whatever the latest
    /// choice says (s); 0, the default, lets every choice through.
    #[serde(default)]
    pub hold_s: f64,
}

fn default_yaw_period() -> f64 {
    1.0
}

/// A placement: position and roll-pitch-yaw (extrinsic x, y, z), like a URDF origin.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// Position (m).
    #[serde(default)]
    pub xyz_m: [f64; 3],
    /// Roll, pitch, yaw (rad).
    #[serde(default)]
    pub rpy_rad: [f64; 3],
}

/// A primitive shape, written `{ type = "box", half_extents_m = [..] }` and so on.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapeSpec {
    /// Box.
    Box {
        /// Half extents along x, y, z (m).
        half_extents_m: [f64; 3],
    },
    /// Cylinder along local z.
    Cylinder {
        /// Radius (m).
        radius_m: f64,
        /// Half length (m).
        half_length_m: f64,
    },
    /// Capsule along local z.
    Capsule {
        /// Radius (m).
        radius_m: f64,
        /// Half distance between the cap centres (m).
        half_length_m: f64,
    },
    /// Sphere.
    Sphere {
        /// Radius (m).
        radius_m: f64,
    },
}

/// The robot.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// URDF path, relative to the task file.
    pub urdf: String,
    /// Name of the URDF link that is the tool link (the flange).
    pub tool_link: String,
    /// Pose of the robot's root link in the world.
    #[serde(default)]
    pub base: PoseSpec,
    /// Joint positions at the start of every episode (rad or m).
    pub q_initial_rad: Vec<f64>,
    /// Joint acceleration limits (rad/s² or m/s²); URDF has none.
    pub acceleration_limits_rad_s2: Vec<f64>,
    /// Reflected rotor inertia per joint (kg·m²); zero if absent.
    #[serde(default)]
    pub armature_kgm2: Option<Vec<f64>>,
    /// Joint impedance stiffness K of revolute joints (N·m/rad). The paper uses 200.
    #[serde(default = "default_stiffness_revolute")]
    pub stiffness_revolute_nm_rad: f64,
    /// Joint impedance stiffness K of prismatic joints (N/m). The paper uses 800.
    #[serde(default = "default_stiffness_prismatic")]
    pub stiffness_prismatic_n_m: f64,
    /// Damping ratio of the joint impedance; 1 is critical damping.
    #[serde(default = "default_damping_ratio")]
    pub damping_ratio: f64,
    /// Coulomb friction coefficient of the robot's links.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Pairs of non-adjacent links whose contacts are ignored (neighbours always are).
    #[serde(default)]
    pub collision_ignore: Vec<[String; 2]>,
    /// Tool centre point and rigid payload on the tool link.
    #[serde(default)]
    pub tool: Option<ToolSpec>,
    /// The pose the retract controller moves to; the initial configuration if absent.
    #[serde(default)]
    pub q_safe_rad: Option<Vec<f64>>,
}

/// A tool on the tool link: its TCP and the primitives of its payload.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ToolSpec {
    /// The tool centre point in the tool link frame.
    #[serde(default)]
    pub tcp: PoseSpec,
    /// Solid parts of the payload, each of uniform density.
    #[serde(default, rename = "part")]
    pub parts: Vec<ToolPartSpec>,
}

/// One solid part of a tool payload.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ToolPartSpec {
    /// Its shape.
    pub shape: ShapeSpec,
    /// Its pose in the tool link frame.
    #[serde(default)]
    pub pose: PoseSpec,
    /// Its mass (kg).
    pub mass_kg: f64,
}

/// Encoder noise.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EncoderSpec {
    /// Standard deviation of the Gaussian noise on each measured joint position (deg). The paper's
    /// σ_nom is 1°.
    pub sigma_deg: f64,
}

impl Default for EncoderSpec {
    fn default() -> Self {
        Self { sigma_deg: 1.0 }
    }
}

/// The physics step.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PhysicsSpec {
    /// Time step (s). The paper uses 5 ms, the robot's FRI cycle.
    #[serde(default = "default_dt")]
    pub dt_s: f64,
    /// Constraint solver iterations (rapier substeps) per step.
    #[serde(default = "default_solver_iterations")]
    pub solver_iterations: u32,
    /// Projected Gauss–Seidel passes over the contacts within each substep.
    #[serde(default = "default_pgs_iterations")]
    pub pgs_iterations: u32,
    /// Gravity in the world frame (m/s²).
    #[serde(default = "default_gravity")]
    pub gravity_m_s2: [f64; 3],
}

impl Default for PhysicsSpec {
    fn default() -> Self {
        Self {
            dt_s: default_dt(),
            solver_iterations: default_solver_iterations(),
            pgs_iterations: default_pgs_iterations(),
            gravity_m_s2: default_gravity(),
        }
    }
}

/// Ornstein–Uhlenbeck force noise on the object: each of the six wrench components follows
/// dF = −F/τ dt + σ √(2/τ) dW, whose stationary standard deviation is σ.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObjectNoiseSpec {
    /// Stationary standard deviation of each force component (N).
    pub force_sigma_n: f64,
    /// Stationary standard deviation of each torque component (N·m).
    pub torque_sigma_nm: f64,
    /// Correlation time τ (s).
    pub tau_s: f64,
}

/// A static body of the scene.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// Name, for logs.
    pub name: String,
    /// Shape.
    pub shape: ShapeSpec,
    /// Pose in the world.
    #[serde(default)]
    pub pose: PoseSpec,
    /// Coulomb friction coefficient.
    #[serde(default = "default_friction")]
    pub friction: f64,
}

/// The manipulated object.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Name, for logs.
    pub name: String,
    /// Collision primitives in the object frame; the object frame is the body frame.
    #[serde(rename = "part")]
    pub parts: Vec<ObjectPartSpec>,
    /// Total mass (kg), spread over the parts by volume.
    pub mass_kg: f64,
    /// Coulomb friction coefficient.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Restitution coefficient.
    #[serde(default)]
    pub restitution: f64,
}

/// One primitive of the object.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObjectPartSpec {
    /// Its shape.
    pub shape: ShapeSpec,
    /// Its pose in the object frame.
    #[serde(default)]
    pub pose: PoseSpec,
}

/// The prior b₀ over the object pose: a mixture of Gaussians in position and in the tangent
/// space of the orientation (a rotation vector applied on the left of the mean orientation).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PriorSpec {
    /// The modes; their weights are normalised.
    #[serde(rename = "mode")]
    pub modes: Vec<PriorModeSpec>,
}

/// One Gaussian mode of the prior.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PriorModeSpec {
    /// Relative weight.
    pub weight: f64,
    /// Mean pose.
    pub mean: PoseSpec,
    /// Standard deviation of the position along world x, y, z (m).
    pub xyz_sigma_m: [f64; 3],
    /// Standard deviation of the world-frame rotation vector about the mean (rad).
    pub rotvec_sigma_rad: [f64; 3],
}

fn default_time_constant() -> f64 {
    0.2
}
fn default_lift_band() -> f64 {
    0.01
}
fn default_action_period() -> f64 {
    0.5
}
fn default_max_actions() -> u32 {
    100
}
fn default_stiffness_revolute() -> f64 {
    200.0
}
fn default_stiffness_prismatic() -> f64 {
    800.0
}
fn default_damping_ratio() -> f64 {
    1.0
}
fn default_friction() -> f64 {
    0.5
}
fn default_dt() -> f64 {
    0.005
}
fn default_solver_iterations() -> u32 {
    4
}
fn default_pgs_iterations() -> u32 {
    1
}
fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}
