//! The robot and task model shared by every proprio process.
//!
//! * [`urdf`]: a strict reader for the URDF subset a manipulator needs.
//! * [`RobotModel`]: the serial chain from the URDF's root to the tool, with forward kinematics,
//!   the geometric Jacobian and J̇q̇ ([`kinematics`]), and the mass matrix and gravity torques
//!   ([`dynamics`]). All of it uses nalgebra's statically sized types and allocates nothing after
//!   load.
//! * [`task`]: the task file (TOML) that describes a scene, its noise, its prior and its robot.
//!
//! Frames and units follow the names: `pose_world_tcp` is the tool centre point in the world,
//! `q_rad` joint positions in radians, `tau_nm` torques in N·m.

pub mod dynamics;
pub mod geometry;
pub mod ik;
pub mod kinematics;
pub mod robot;
pub mod task;
pub mod urdf;

pub use geometry::{Inertial, Shape, pose_from_xyz_rpy};
pub use ik::{IkError, pose_error};
pub use kinematics::ChainPoses;
pub use robot::{
    Jacobian, Joint, JointKind, JointLimits, JointMatrix, JointVector, Link, MAX_DOF, ModelError,
    RobotModel, ToolAttachment,
};
pub use task::{Task, TaskError};
pub use urdf::{UrdfError, UrdfRobot};
