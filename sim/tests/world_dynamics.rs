//! The simulated robot under joint impedance control: holding, step response, tracking.

mod common;

use common::*;
use sim::Setpoint;

#[test]
fn holds_its_pose_under_gravity_compensation() {
    let mut world = cube_world();
    let q0 = world.robot_q();
    let hold = Setpoint::hold(&q0);
    let mut rng = rng(1);
    let mut worst = 0.0f64;
    for _ in 0..2000 {
        world.step(&hold, &mut rng);
        worst = worst.max((world.robot_q() - q0).amax());
    }
    let drift = (world.robot_q() - q0).amax();
    let gravity = world.robot().gravity_torques(&world.robot().forward(&q0));
    assert!(gravity.amax() > 10.0, "the compensation carries real load");
    println!("hold: worst deviation {worst:.3e} rad, drift after 10 s {drift:.3e} rad");
    assert!(drift < 1e-4, "drift {drift} rad over 10 s");
    assert!(worst < 1e-4, "worst deviation {worst} rad");
}

#[test]
fn step_response_is_critically_damped() {
    let mut world = cube_world();
    let q0 = world.robot_q();
    let joint = 1;
    let step_rad = 0.05;
    let mut target = q0;
    target[joint] += step_rad;
    let mass = world.robot().mass_matrix(&world.robot().forward(&q0));
    let omega = (200.0 / mass[(joint, joint)]).sqrt();
    let mut rng = rng(2);
    let (mut overshoot, mut worst_model_error) = (0.0f64, 0.0f64);
    for k in 1..=600 {
        world.step(&Setpoint::hold(&target), &mut rng);
        let t = k as f64 * world.dt_s();
        let error = target[joint] - world.robot_q()[joint];
        let critically_damped = step_rad * (1.0 + omega * t) * (-omega * t).exp();
        overshoot = overshoot.max(-error);
        worst_model_error = worst_model_error.max((error - critically_damped).abs());
    }
    let final_error = (target - world.robot_q()).amax();
    println!(
        "step: omega {omega:.2} rad/s, overshoot {:.3}%, worst deviation from (1+wt)e^-wt {:.3}% of the step, final {final_error:.2e}",
        100.0 * overshoot / step_rad,
        100.0 * worst_model_error / step_rad
    );
    assert!(overshoot < 0.01 * step_rad);
    assert!(worst_model_error < 0.05 * step_rad);
    assert!(final_error < 1e-4);
}

/// Worst tracking error (rad) over a rest-to-rest move of `duration_s`.
fn worst_tracking_error(duration_s: f64) -> f64 {
    let mut world = cube_world();
    let q0 = world.robot_q();
    let mut q1 = q0;
    q1[0] += 0.4;
    q1[1] -= 0.2;
    q1[3] += 0.3;
    q1[5] -= 0.3;
    let mut rng = rng(3);
    let mut worst = 0.0f64;
    let steps = (duration_s / world.dt_s()).round() as usize + 100;
    for k in 1..=steps {
        let setpoint = quintic(&q0, &q1, duration_s, k as f64 * world.dt_s());
        world.step(&setpoint, &mut rng);
        worst = worst.max((setpoint.q_rad - world.robot_q()).amax());
    }
    worst
}

/// The law τ = M q̈_d + K e + D ė + g (paper, V-A) has no Coriolis term, so the tracking error
/// is the Coriolis torque over K: small, and quadratic in speed. A lag or a missing
/// feed-forward would scale linearly and be far larger (M q̈_d / K is about 0.1 rad here).
#[test]
fn tracks_a_joint_trajectory_with_the_feedforward() {
    let fast = worst_tracking_error(1.0);
    let slow = worst_tracking_error(2.0);
    println!("tracking: worst error {fast:.3e} rad over 1 s, {slow:.3e} rad over 2 s");
    assert!(fast < 5e-3, "tracking error {fast} rad");
    assert!(
        slow < 0.35 * fast,
        "error should fall quadratically with speed"
    );
}

#[test]
fn rapier_links_sit_where_the_model_puts_them() {
    let mut world = cube_world();
    let q = world
        .robot()
        .joint_vector(&[0.3, -0.5, 0.7, 1.2, -0.4, 0.9, 1.1]);
    world.set_robot_state(&q, &model::JointVector::zeros());
    let poses = world.robot().forward(&q);
    for i in 0..world.robot().dof() {
        let rapier = world.link_pose(i);
        let model = poses.pose_world_link[i];
        let position = (rapier.translation.vector - model.translation.vector).norm();
        let angle = (rapier.rotation * model.rotation.inverse()).angle();
        assert!(
            position < 1e-5 && angle < 1e-5,
            "link {i}: {position} m, {angle} rad"
        );
    }
    let q_back = world.robot_q();
    assert!((q_back - q).amax() < 1e-6, "coordinates read back");
}
