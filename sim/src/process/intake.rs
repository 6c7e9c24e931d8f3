//! Which command the simulated robot follows: checking each incoming `JointCommand`, and
//! falling back to holding the last set-point when commands stop.

use model::{JointVector, RobotModel};
use shm_types::{JointCommand, MessageError};

use crate::impedance::Setpoint;

/// Why a command was refused. Refused commands are counted and never applied.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rejection {
    /// The message itself is malformed (version, counts, non-finite values).
    Malformed(MessageError),
    /// It carries another number of joints than the robot has.
    JointCount {
        /// Joints in the command.
        found: u32,
        /// Joints of the robot.
        expected: usize,
    },
    /// It answers a state that has not been published yet.
    FromTheFuture {
        /// State it claims to answer.
        answers_seq: u64,
        /// Newest state published.
        latest_seq: u64,
    },
    /// It is older than the command already being followed.
    Outdated,
    /// A set-point is outside the robot's position, velocity or acceleration limits.
    OutOfLimits {
        /// Joint index.
        joint: usize,
        /// "position", "velocity" or "acceleration".
        what: &'static str,
    },
}

/// What the robot does this step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Following {
    /// A command answering the newest state, or one recent enough to keep following.
    Command {
        /// Steps between the state it answers and the newest state (0 when on time).
        age_steps: u64,
    },
    /// No recent command: the last set-point, at rest.
    Holding,
}

/// Keeps the command being followed and decides when it is too old.
pub struct CommandIntake {
    current: Option<JointCommand>,
    hold_q: JointVector,
    timeout_steps: u64,
}

impl CommandIntake {
    /// Starts holding at `q_initial`; a command older than `timeout_steps` is not followed.
    pub fn new(q_initial: &JointVector, timeout_steps: u64) -> Self {
        Self {
            current: None,
            hold_q: *q_initial,
            timeout_steps,
        }
    }

    /// Forgets every command and holds at `q`, as at the start of an episode.
    pub fn reset(&mut self, q: &JointVector) {
        self.current = None;
        self.hold_q = *q;
    }

    /// Offers a received command; it replaces the current one if it is valid and newer.
    pub fn offer(
        &mut self,
        command: &JointCommand,
        robot: &RobotModel,
        latest_seq: u64,
    ) -> Result<(), Rejection> {
        check(command, robot, latest_seq)?;
        if self
            .current
            .is_some_and(|current| current.answers_seq > command.answers_seq)
        {
            return Err(Rejection::Outdated);
        }
        self.hold_q = robot.joint_vector(&command.q_d_rad[..robot.dof()]);
        self.current = Some(*command);
        Ok(())
    }

    /// Whether the current command answers state `seq`.
    pub fn answers(&self, seq: u64) -> bool {
        self.current.is_some_and(|c| c.answers_seq == seq)
    }

    /// The set-point to apply after state `latest_seq` was published.
    pub fn setpoint(&self, robot: &RobotModel, latest_seq: u64) -> (Setpoint, Following) {
        match self.current {
            Some(command) if latest_seq - command.answers_seq <= self.timeout_steps => {
                let dof = robot.dof();
                let setpoint = Setpoint {
                    q_rad: robot.joint_vector(&command.q_d_rad[..dof]),
                    qd_rad_s: robot.joint_vector(&command.qd_d_rad_s[..dof]),
                    qdd_rad_s2: robot.joint_vector(&command.qdd_d_rad_s2[..dof]),
                };
                let age_steps = latest_seq - command.answers_seq;
                (setpoint, Following::Command { age_steps })
            }
            _ => (Setpoint::hold(&self.hold_q), Following::Holding),
        }
    }
}

fn check(command: &JointCommand, robot: &RobotModel, latest_seq: u64) -> Result<(), Rejection> {
    command.validate().map_err(Rejection::Malformed)?;
    if command.n_joints as usize != robot.dof() {
        return Err(Rejection::JointCount {
            found: command.n_joints,
            expected: robot.dof(),
        });
    }
    if command.answers_seq > latest_seq {
        return Err(Rejection::FromTheFuture {
            answers_seq: command.answers_seq,
            latest_seq,
        });
    }
    const TOLERANCE: f64 = 1e-9;
    for (i, joint) in robot.joints().iter().enumerate() {
        let l = &joint.limits;
        let checks = [
            (
                command.q_d_rad[i] >= l.lower - TOLERANCE
                    && command.q_d_rad[i] <= l.upper + TOLERANCE,
                "position",
            ),
            (
                command.qd_d_rad_s[i].abs() <= l.velocity * (1.0 + TOLERANCE),
                "velocity",
            ),
            (
                command.qdd_d_rad_s2[i].abs() <= l.acceleration * (1.0 + TOLERANCE),
                "acceleration",
            ),
        ];
        if let Some((_, what)) = checks.iter().find(|(ok, _)| !ok) {
            return Err(Rejection::OutOfLimits { joint: i, what });
        }
    }
    Ok(())
}
