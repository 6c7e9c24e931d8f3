//! What the bridge lets through to the robot: a set-point from rt-loop is refused when it is
//! malformed or non-finite, and clamped into the joint limits (less a margin) and into the
//! velocity limit measured against the previous reply. Torques are clamped to a share of the
//! effort limits.

use model::RobotModel;
use shm_types::{JointCommand, MessageError};

use crate::messages::FRI_JOINTS;

/// A set-point the bridge refuses (the reply holds instead).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CommandRejection {
    /// The message does not validate (version, counts, non-finite values).
    Malformed(MessageError),
    /// Another number of joints than FRI's seven.
    JointCount {
        /// Joints in the command.
        found: u32,
    },
}

/// A set-point after the limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limited {
    /// The positions to send (rad).
    pub q_rad: [f64; FRI_JOINTS],
    /// Some position was outside the joint limits.
    pub position_clamped: bool,
    /// Some step from the previous reply was faster than the velocity limit.
    pub step_clamped: bool,
}

/// Limits per joint, from the robot model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandLimits {
    lower_rad: [f64; FRI_JOINTS],
    upper_rad: [f64; FRI_JOINTS],
    velocity_rad_s: [f64; FRI_JOINTS],
    torque_nm: [f64; FRI_JOINTS],
}

impl CommandLimits {
    /// Limits of a seven-joint robot: position limits less `margin_rad`, its velocity limits,
    /// and `torque_share` of its effort limits.
    pub fn from_robot(
        robot: &RobotModel,
        margin_rad: f64,
        torque_share: f64,
    ) -> Result<Self, String> {
        if robot.dof() != FRI_JOINTS {
            return Err(format!(
                "robot `{}` has {} joints; FRI commands exactly {FRI_JOINTS}",
                robot.name,
                robot.dof()
            ));
        }
        let mut limits = Self {
            lower_rad: [0.0; FRI_JOINTS],
            upper_rad: [0.0; FRI_JOINTS],
            velocity_rad_s: [0.0; FRI_JOINTS],
            torque_nm: [0.0; FRI_JOINTS],
        };
        for (i, joint) in robot.joints().iter().enumerate() {
            let l = &joint.limits;
            if !(l.lower.is_finite() && l.upper.is_finite() && l.upper - l.lower > 2.0 * margin_rad)
            {
                return Err(format!(
                    "joint `{}` needs finite position limits wider than twice the margin",
                    joint.name
                ));
            }
            limits.lower_rad[i] = l.lower + margin_rad;
            limits.upper_rad[i] = l.upper - margin_rad;
            limits.velocity_rad_s[i] = l.velocity;
            limits.torque_nm[i] = l.effort * torque_share;
        }
        Ok(limits)
    }

    /// Checks `command` and limits it against the previous reply `previous_q_rad`, `dt_s` ago.
    pub fn apply(
        &self,
        command: &JointCommand,
        previous_q_rad: &[f64; FRI_JOINTS],
        dt_s: f64,
    ) -> Result<Limited, CommandRejection> {
        command.validate().map_err(CommandRejection::Malformed)?;
        if command.n_joints as usize != FRI_JOINTS {
            return Err(CommandRejection::JointCount {
                found: command.n_joints,
            });
        }
        let mut limited = Limited {
            q_rad: [0.0; FRI_JOINTS],
            position_clamped: false,
            step_clamped: false,
        };
        for (i, q) in limited.q_rad.iter_mut().enumerate() {
            let wanted = command.q_d_rad[i];
            let in_range = wanted.clamp(self.lower_rad[i], self.upper_rad[i]);
            let max_step = self.velocity_rad_s[i] * dt_s;
            let previous = previous_q_rad[i];
            let stepped = in_range.clamp(previous - max_step, previous + max_step);
            limited.position_clamped |= in_range != wanted;
            limited.step_clamped |= stepped != in_range;
            *q = stepped;
        }
        Ok(limited)
    }

    /// Clamps torques to the limits; returns whether any was clamped. Non-finite becomes 0.
    pub fn clamp_torque(&self, tau_nm: &mut [f64; FRI_JOINTS]) -> bool {
        let mut clamped = false;
        for (tau, max) in tau_nm.iter_mut().zip(&self.torque_nm) {
            let limited = if tau.is_finite() {
                tau.clamp(-max, *max)
            } else {
                0.0
            };
            clamped |= limited != *tau;
            *tau = limited;
        }
        clamped
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shm_types::{CommandMode, JointState};

    fn limits() -> CommandLimits {
        let task = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../assets/tasks/peg-in-hole.toml");
        let robot = model::Task::load(&task).unwrap().robot_model().unwrap();
        CommandLimits::from_robot(&robot, 1f64.to_radians(), 0.5).unwrap()
    }

    fn command(q: [f64; 7]) -> JointCommand {
        let state = JointState::new(1, 0, 1, &[0.0; 7], None).unwrap();
        JointCommand::new(1, &state, CommandMode::Track, &q, &[0.0; 7], &[0.0; 7]).unwrap()
    }

    #[test]
    fn a_set_point_within_limits_passes_unchanged() {
        let q = [0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0];
        let limited = limits().apply(&command(q), &q, 0.005).unwrap();
        assert_eq!(limited.q_rad, q);
        assert!(!limited.position_clamped && !limited.step_clamped);
    }

    #[test]
    fn positions_are_clamped_into_the_limits_and_steps_to_the_velocity_limit() {
        let l = limits();
        let previous = [2.945, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        // Joint 1 beyond 170°: clamped to 169° (the margin), within one step of 2.945 rad.
        let limited = l
            .apply(
                &command([3.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
                &previous,
                0.005,
            )
            .unwrap();
        assert!(limited.position_clamped);
        assert!((limited.q_rad[0] - 169f64.to_radians()).abs() < 1e-5);
        // A jump of 1 rad on joint 2 in 5 ms is cut to 98°/s · 5 ms.
        let limited = l
            .apply(
                &command([0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
                &[0.0; 7],
                0.005,
            )
            .unwrap();
        assert!(limited.step_clamped);
        assert!((limited.q_rad[1] - 98f64.to_radians() * 0.005).abs() < 1e-6);
    }

    #[test]
    fn non_finite_and_wrong_length_commands_are_refused() {
        let l = limits();
        let mut nan = command([0.0; 7]);
        nan.q_d_rad[3] = f64::NAN;
        assert!(matches!(
            l.apply(&nan, &[0.0; 7], 0.005),
            Err(CommandRejection::Malformed(_))
        ));
        let mut short = command([0.0; 7]);
        short.n_joints = 6;
        assert_eq!(
            l.apply(&short, &[0.0; 7], 0.005),
            Err(CommandRejection::JointCount { found: 6 })
        );
        let mut tau = [1e6, -1e6, f64::INFINITY, 0.0, 0.0, 0.0, 1.0];
        assert!(l.clamp_torque(&mut tau));
        assert!(tau.iter().all(|t| t.is_finite()));
        assert_eq!(tau[2], 0.0);
        assert_eq!(tau[6], 1.0);
    }
}
