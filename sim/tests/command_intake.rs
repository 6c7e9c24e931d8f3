//! The simulator refuses bad commands and falls back to holding when commands stop.

mod common;

use common::*;
use model::RobotModel;
use shm_types::{CommandMode, JointCommand, JointState};
use sim::process::{CommandIntake, Following, Rejection};

fn robot() -> RobotModel {
    cube_task().robot_model().unwrap()
}

fn command(answers: u64, q: [f64; 7], qd: [f64; 7]) -> JointCommand {
    let state = JointState::new(answers, 0, 1, &[0.0; 7], None).unwrap();
    JointCommand::new(answers, &state, CommandMode::Track, &q, &qd, &[0.0; 7]).unwrap()
}

#[test]
fn refuses_malformed_and_out_of_limit_commands() {
    let robot = robot();
    let mut intake = CommandIntake::new(&robot.joint_vector(&[0.0; 7]), 4);
    let mut nan = command(1, [0.0; 7], [0.0; 7]);
    nan.q_d_rad[2] = f64::NAN;
    assert!(matches!(
        intake.offer(&nan, &robot, 1),
        Err(Rejection::Malformed(_))
    ));
    let mut six = command(1, [0.0; 7], [0.0; 7]);
    six.n_joints = 6;
    assert_eq!(
        intake.offer(&six, &robot, 1),
        Err(Rejection::JointCount {
            found: 6,
            expected: 7
        })
    );
    assert!(matches!(
        intake.offer(&command(5, [0.0; 7], [0.0; 7]), &robot, 4),
        Err(Rejection::FromTheFuture { .. })
    ));
    let beyond = command(1, [0.0, 2.2, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0; 7]);
    assert_eq!(
        intake.offer(&beyond, &robot, 1),
        Err(Rejection::OutOfLimits {
            joint: 1,
            what: "position"
        })
    );
    let fast = command(1, [0.0; 7], [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.5]);
    assert_eq!(
        intake.offer(&fast, &robot, 1),
        Err(Rejection::OutOfLimits {
            joint: 6,
            what: "velocity"
        })
    );
    let (_, following) = intake.setpoint(&robot, 1);
    assert_eq!(
        following,
        Following::Holding,
        "nothing refused is ever followed"
    );
}

#[test]
fn follows_recent_commands_then_holds_at_rest() {
    let robot = robot();
    let mut intake = CommandIntake::new(&robot.joint_vector(&[0.0; 7]), 4);
    let q = [0.1, 0.2, 0.0, -0.5, 0.0, 0.3, 0.0];
    intake.offer(&command(10, q, [0.1; 7]), &robot, 10).unwrap();
    assert!(intake.answers(10));
    assert_eq!(
        intake.offer(&command(9, q, [0.0; 7]), &robot, 10),
        Err(Rejection::Outdated)
    );
    let (setpoint, following) = intake.setpoint(&robot, 12);
    assert_eq!(following, Following::Command { age_steps: 2 });
    assert_eq!(setpoint.qd_rad_s[0], 0.1);
    let (setpoint, following) = intake.setpoint(&robot, 15);
    assert_eq!(following, Following::Holding);
    assert_eq!(
        setpoint.q_rad,
        robot.joint_vector(&q),
        "holds the last set-point"
    );
    assert_eq!(setpoint.qd_rad_s, model::JointVector::zeros(), "at rest");
}
