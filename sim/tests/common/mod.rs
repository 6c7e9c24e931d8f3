//! Helpers shared by the world tests: the shipped task, inverse kinematics targets and smooth
//! joint trajectories.

#![allow(dead_code)]

use std::path::PathBuf;

use model::JointVector;
use model::task::Task;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim::{Setpoint, World};

pub fn task_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/tasks")
        .join(name)
}

pub fn cube_task() -> Task {
    Task::load(&task_path("cube-on-table.toml")).expect("the shipped task loads")
}

pub fn cube_world() -> World {
    World::new(&cube_task()).expect("the shipped task builds a world")
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// The tool pointing straight down at `xyz`.
pub fn tool_down_at(xyz: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::PI),
    )
}

/// A quintic (rest-to-rest) joint trajectory from `from` to `to` over `duration_s`, sampled at
/// `t_s`: position, velocity and acceleration.
pub fn quintic(from: &JointVector, to: &JointVector, duration_s: f64, t_s: f64) -> Setpoint {
    let s = (t_s / duration_s).clamp(0.0, 1.0);
    let (p, v, a) = (
        10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5),
        (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4)) / duration_s,
        (60.0 * s - 180.0 * s.powi(2) + 120.0 * s.powi(3)) / (duration_s * duration_s),
    );
    let delta = to - from;
    let inside = t_s < duration_s;
    Setpoint {
        q_rad: from + delta * p,
        qd_rad_s: if inside {
            delta * v
        } else {
            JointVector::zeros()
        },
        qdd_rad_s2: if inside {
            delta * a
        } else {
            JointVector::zeros()
        },
    }
}

/// A scripted push: from the initial pose, move the tool down beside the cube of the first prior
/// mode (at y = 0.12), then sweep it along −y through the cube.
pub struct PushScript {
    q0: JointVector,
    q_start: JointVector,
    q_end: JointVector,
}

impl PushScript {
    pub const APPROACH_S: f64 = 1.5;
    pub const SWEEP_S: f64 = 2.0;

    pub fn new(world: &World) -> Self {
        let robot = world.robot();
        let q0 = world.robot_q();
        let q_start = robot
            .inverse_kinematics(&tool_down_at([0.6, 0.30, 0.05]), &q0)
            .expect("the start of the push is reachable");
        let q_end = robot
            .inverse_kinematics(&tool_down_at([0.6, -0.05, 0.05]), &q_start)
            .expect("the end of the push is reachable");
        Self { q0, q_start, q_end }
    }

    /// The set-point at time `t_s` from the start of the script.
    pub fn at(&self, t_s: f64) -> Setpoint {
        if t_s < Self::APPROACH_S {
            quintic(&self.q0, &self.q_start, Self::APPROACH_S, t_s)
        } else {
            quintic(
                &self.q_start,
                &self.q_end,
                Self::SWEEP_S,
                t_s - Self::APPROACH_S,
            )
        }
    }

    /// Number of steps of the whole script plus a short rest.
    pub fn steps(dt_s: f64) -> usize {
        ((Self::APPROACH_S + Self::SWEEP_S + 0.5) / dt_s).round() as usize
    }
}
