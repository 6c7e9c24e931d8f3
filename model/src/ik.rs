//! Inverse kinematics by damped least squares, for setup: initial configurations, test
//! trajectories and safe poses. Not for the cycle (the rt-loop's QP controllers do that).

use nalgebra::{Isometry3, Matrix6, Vector6};

use crate::robot::{JointMatrix, JointVector, RobotModel};

/// 6-D pose error [position (m); orientation (rad)] of `current` with respect to `target`, in
/// the world frame: the orientation part is the log map of R_target · R_currentᵀ.
pub fn pose_error(current: &Isometry3<f64>, target: &Isometry3<f64>) -> Vector6<f64> {
    let position = target.translation.vector - current.translation.vector;
    let rotation = (target.rotation * current.rotation.inverse()).scaled_axis();
    let mut error = Vector6::zeros();
    error.fixed_rows_mut::<3>(0).copy_from(&position);
    error.fixed_rows_mut::<3>(3).copy_from(&rotation);
    error
}

/// Why inverse kinematics failed.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error(
    "no joint configuration within the limits reaches the target: residual {position_m:.4} m, {orientation_rad:.4} rad after {iterations} iterations"
)]
pub struct IkError {
    /// Remaining position error (m).
    pub position_m: f64,
    /// Remaining orientation error (rad).
    pub orientation_rad: f64,
    /// Iterations run.
    pub iterations: usize,
}

impl RobotModel {
    /// A configuration whose tool centre point is at `target`, starting from `seed` and staying
    /// within the position limits. The redundancy is resolved towards `seed` (a null-space
    /// posture term). Converges to 1e-6 m and 1e-6 rad or fails.
    pub fn inverse_kinematics(
        &self,
        target: &Isometry3<f64>,
        seed: &JointVector,
    ) -> Result<JointVector, IkError> {
        const MAX_ITERATIONS: usize = 500;
        const DAMPING: f64 = 1e-2;
        const POSTURE_GAIN: f64 = 0.1;
        let mut q = *seed;
        let mut error = Vector6::zeros();
        for _ in 0..MAX_ITERATIONS {
            let poses = self.forward(&q);
            error = pose_error(&poses.pose_world_tcp, target);
            if error.fixed_rows::<3>(0).norm() < 1e-6 && error.fixed_rows::<3>(3).norm() < 1e-6 {
                return Ok(q);
            }
            let jacobian = self.tool_jacobian(&poses);
            let jjt = jacobian * jacobian.transpose() + Matrix6::identity() * (DAMPING * DAMPING);
            let Some(cholesky) = jjt.cholesky() else {
                break;
            };
            let pseudo_inverse = jacobian.transpose() * cholesky.inverse();
            let null_space = JointMatrix::identity() - pseudo_inverse * jacobian;
            // The posture term fades out near the target, where the damping would bias it.
            let posture_gain = POSTURE_GAIN * (error.norm() / 1e-3).min(1.0);
            q += pseudo_inverse * error + null_space * ((seed - q) * posture_gain);
            self.clamp_to_limits(&mut q);
        }
        Err(IkError {
            position_m: error.fixed_rows::<3>(0).norm(),
            orientation_rad: error.fixed_rows::<3>(3).norm(),
            iterations: MAX_ITERATIONS,
        })
    }

    /// Clamps the first `dof` entries of `q` into the position limits.
    pub fn clamp_to_limits(&self, q: &mut JointVector) {
        for (value, joint) in q.iter_mut().zip(self.joints()) {
            *value = value.clamp(joint.limits.lower, joint.limits.upper);
        }
    }
}
