//! The Cartesian controllers in lockstep against the simulated world.

mod common;

use common::*;
use nalgebra::{Translation3, Vector3};
use rt_loop::Active;
use rt_loop::config::RtConfig;

/// The object pose that puts grid target `j` at `target`.
fn object_for_target(
    task: &model::Task,
    j: usize,
    target: &nalgebra::Isometry3<f64>,
) -> nalgebra::Isometry3<f64> {
    target * task.controllers.targets[j].pose.isometry().inverse()
}

#[test]
fn the_tool_converges_with_the_time_constant_of_the_error_dynamics() {
    let task = cube_task();
    let mut run = Lockstep::new(&RtConfig::default());
    run.step();
    let robot = run.world.robot().clone();
    let start = robot
        .forward(&run.cycle.reference().unwrap().q_rad)
        .pose_world_tcp;
    let offset = Vector3::new(0.03, -0.02, -0.02);
    let target = Translation3::from(offset) * start;
    let object = object_for_target(&task, 0, &target);
    let tau = task.controllers.time_constant_s;
    let (mut worst_reference, mut worst_true) = (0.0f64, 0.0f64);
    for k in 1..=300 {
        run.steer(&[object, object], 0);
        let out = run.step();
        assert_eq!(
            out.active,
            Active::Cartesian { index: 0 },
            "cycle {k}: {:?}",
            out.fallback
        );
        let t = k as f64 * run.world.dt_s();
        let expected = offset.norm() * (1.0 + t / tau) * (-t / tau).exp();
        let reference = robot
            .forward(&run.cycle.reference().unwrap().q_rad)
            .pose_world_tcp;
        let actual = robot.forward(&run.world.robot_q()).pose_world_tcp;
        let remaining = |pose: &nalgebra::Isometry3<f64>| {
            (target.translation.vector - pose.translation.vector).norm()
        };
        worst_reference = worst_reference.max((remaining(&reference) - expected).abs());
        worst_true = worst_true.max((remaining(&actual) - expected).abs());
    }
    let final_error = (target.translation.vector
        - robot
            .forward(&run.world.robot_q())
            .pose_world_tcp
            .translation
            .vector)
        .norm();
    println!(
        "convergence from {:.3} m: reference within {:.2} mm of e0(1+t/τ)e^(-t/τ), the real tool within {:.2} mm; after 1.5 s {:.2} mm",
        offset.norm(),
        worst_reference * 1e3,
        worst_true * 1e3,
        final_error * 1e3
    );
    assert!(
        worst_reference < 0.05 * offset.norm(),
        "reference deviates {worst_reference} m"
    );
    assert!(
        worst_true < 0.10 * offset.norm(),
        "tool deviates {worst_true} m"
    );
    assert!(final_error < 2e-3, "final error {final_error} m");
}
