//! The goal-directed Cartesian motion controller (paper, eqs. (6)–(7)).
//!
//! For a TCP target T_target in the world, the error is e = [p_tcp − p_target;
//! log(R_tcp R_targetᵀ)], evaluated at the reference q_d. Its rate is ė = J(q_d) q̇_d with the
//! geometric Jacobian J, and the desired error dynamics are ë = −K_p e − K_d ė, critically damped
//! with time constant τ: K_p = 1/τ², K_d = 2/τ. The QP picks q̈ to minimise
//! ‖J q̈ + J̇q̇ − ë_des‖²_W + λ ‖q̈ − q̈_posture‖², where the small λ term pulls the null space
//! of the 7-DoF arm slowly toward a rest posture, so that the Hessian is positive definite and
//! the redundancy well posed.
//!
//! Using the geometric Jacobian for the orientation rate treats the log map's derivative as the
//! identity: exact along the error axis (so the error decays as designed), approximate across
//! it for large errors, where convergence is still monotone.

use model::{ChainPoses, JointMatrix, JointVector, RobotModel};
use nalgebra::{Isometry3, Matrix6, Vector6};

use crate::qp::QpProblem;

/// Gains and weights of the Cartesian controllers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CartesianParams {
    /// K_p = 1/τ² (1/s²).
    pub kp: f64,
    /// K_d = 2/τ (1/s).
    pub kd: f64,
    /// W = diag(1, 1, 1, w, w, w): orientation weight w relative to position.
    pub orientation_weight: f64,
    /// λ of the joint-space regularisation.
    pub regularisation: f64,
    /// Rest posture the null space drifts to.
    pub posture_rad: JointVector,
    /// Stiffness and damping of the posture pull (1/s², 1/s).
    pub posture_kp: f64,
    /// Damping of the posture pull (1/s).
    pub posture_kd: f64,
}

impl CartesianParams {
    /// Critically damped gains for error time constant `tau_s`.
    pub fn critically_damped(tau_s: f64) -> (f64, f64) {
        (1.0 / (tau_s * tau_s), 2.0 / tau_s)
    }
}

/// The task-space error e and its rate ė, kept for the flight recorder.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TaskError {
    /// e = [position (m); orientation (rad)].
    pub error: Vector6<f64>,
    /// ė = J q̇_d.
    pub rate: Vector6<f64>,
}

/// The error of the TCP at `pose_world_tcp` with respect to `target`.
pub fn pose_error(pose_world_tcp: &Isometry3<f64>, target: &Isometry3<f64>) -> Vector6<f64> {
    -model::pose_error(pose_world_tcp, target)
}

/// Fills the cost of `problem` for reaching `target` from the reference (q_d, q̇_d), whose
/// forward kinematics are `poses`.
pub fn build_cost(
    robot: &RobotModel,
    params: &CartesianParams,
    poses: &ChainPoses,
    q_d: &JointVector,
    qd_d: &JointVector,
    target: &Isometry3<f64>,
    problem: &mut QpProblem,
) -> TaskError {
    let jacobian = robot.tool_jacobian(poses);
    let jdot_qdot = robot.tool_jdot_qdot(poses, qd_d);
    let error = pose_error(&poses.pose_world_tcp, target);
    let rate = jacobian * qd_d;
    // eq. (6): the desired error acceleration.
    let desired = -error * params.kp - rate * params.kd;
    let w = params.orientation_weight;
    let weight = Matrix6::from_diagonal(&Vector6::new(1.0, 1.0, 1.0, w, w, w));
    let posture = (params.posture_rad - q_d) * params.posture_kp - qd_d * params.posture_kd;
    let jt_w = jacobian.transpose() * weight;
    let lambda = params.regularisation;
    // eq. (7): ½ q̈ᵀ H q̈ + gᵀ q̈ with H = JᵀWJ + λI and g = JᵀW(J̇q̇ − ë_des) − λ q̈_posture.
    let mut hessian = jt_w * jacobian + JointMatrix::identity() * lambda;
    let mut gradient = jt_w * (jdot_qdot - desired) - posture * lambda;
    pin_padding(robot.dof(), &mut hessian, &mut gradient);
    problem.hessian = hessian;
    problem.gradient = gradient;
    TaskError { error, rate }
}

/// Rows and columns past the robot's joints: identity and zero, so they stay at 0.
fn pin_padding(dof: usize, hessian: &mut JointMatrix, gradient: &mut JointVector) {
    for i in dof..gradient.len() {
        gradient[i] = 0.0;
        for j in 0..gradient.len() {
            hessian[(i, j)] = if i == j { 1.0 } else { 0.0 };
            hessian[(j, i)] = if i == j { 1.0 } else { 0.0 };
        }
    }
}
