//! The goal conditions of the benchmark tasks (paper, eqs. 8 and 9) and the entropy they use.

use model::task::{GoalSpec, ObjectDimension};
use nalgebra::{Isometry3, Point3};
use shm_types::{Belief, GmmComponent};

/// ln(2πe).
const LOG_2PI_E: f64 = 2.837877066409345;

/// The Huber et al. (2008) upper bound on the entropy of the belief's marginal over the object
/// dimensions `dims` (nat): Σᵢ hᵢ (−ln hᵢ + ½ ln((2πe)^d Πₖ σ²ᵢₖ)).
///
/// The belief's own bound covers every dimension, the robot's joints among them, whose
/// variances sit at the estimator's floor; the goal of localisation concerns the object's pose
/// alone, and only the dimensions it can vary in (a cube on a table: x, y and yaw).
pub fn marginal_entropy_bound(belief: &Belief, dims: &[ObjectDimension]) -> f64 {
    let d = dims.len() as f64;
    belief
        .components()
        .iter()
        .filter(|c| c.heft > 0.0)
        .map(|c| {
            let log_det: f64 = dims.iter().map(|dim| variance(c, *dim).ln()).sum();
            c.heft * (-c.heft.ln() + 0.5 * (d * LOG_2PI_E + log_det))
        })
        .sum()
}

fn variance(c: &GmmComponent, dim: ObjectDimension) -> f64 {
    let v = match dim {
        ObjectDimension::PositionX => c.var_position_m2[0],
        ObjectDimension::PositionY => c.var_position_m2[1],
        ObjectDimension::PositionZ => c.var_position_m2[2],
        ObjectDimension::OrientationX => c.var_orientation_rad2[0],
        ObjectDimension::OrientationY => c.var_orientation_rad2[1],
        ObjectDimension::OrientationZ => c.var_orientation_rad2[2],
    };
    v.max(f64::MIN_POSITIVE)
}

/// What the goal check sees at a decision.
pub struct GoalInputs<'a> {
    /// The latest belief.
    pub belief: &'a Belief,
    /// The true TCP pose (simulation only).
    pub pose_world_tcp: &'a Isometry3<f64>,
    /// The true object pose (simulation only).
    pub pose_world_object: &'a Isometry3<f64>,
}

/// How far from the goal a state is: below zero is reached. For `TcpAt` the TCP's distance to
/// the goal point minus ε (m); for `EntropyBelow` the bound minus the threshold (nat).
pub fn goal_margin(goal: &GoalSpec, inputs: &GoalInputs) -> f64 {
    match goal {
        GoalSpec::TcpAt { xyz_m, tolerance_m } => {
            let goal_world = inputs.pose_world_object * Point3::from(*xyz_m);
            let tcp = Point3::from(inputs.pose_world_tcp.translation.vector);
            (tcp - goal_world).norm() - tolerance_m
        }
        GoalSpec::EntropyBelow {
            threshold_nat,
            dimensions,
        } => marginal_entropy_bound(inputs.belief, dimensions) - threshold_nat,
    }
}
