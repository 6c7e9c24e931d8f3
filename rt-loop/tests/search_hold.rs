//! A search's `hold_s`: once its clock runs, the searching controller keeps running for that
//! long whatever the choice says, and then the choice takes over again.

mod common;

use common::*;
use model::task::SearchSpec;
use rt_loop::config::RtConfig;
use rt_loop::{Active, setup};

/// The cube task with a search on its first target ("above") that engages at any height, so
/// that its clock starts on the first cycle that runs it.
fn cube_with_search(hold_s: f64) -> model::Task {
    let mut task = cube_task();
    task.controllers.targets[0].search = Some(SearchSpec {
        radius_m: 0.01,
        circle_period_s: 2.0,
        spiral_period_s: 8.0,
        yaw_rad: 0.0,
        yaw_period_s: 1.0,
        engage_m: 1.0,
        fade_m: 0.01,
        press_m: 0.004,
        hold_s,
    });
    task
}

/// Runs target 0 for `before_s`, then chooses target 1 and returns how long until the cycle runs
/// it (s).
fn time_until_the_switch_s(hold_s: f64, before_s: f64) -> f64 {
    let task = cube_with_search(hold_s);
    let cycle = setup::build_cycle(&task, &RtConfig::default()).unwrap();
    let mut run = Lockstep::with_cycle(cycle);
    run.step();
    let dt_s = run.world.dt_s();
    let start = run
        .world
        .robot()
        .forward(&run.cycle.reference().unwrap().q_rad);
    let above = task.controllers.targets[0].pose.isometry();
    let object = start.pose_world_tcp * above.inverse();
    for k in 0..(before_s / dt_s).round() as u32 {
        run.steer(&[object, object], 0);
        let out = run.step();
        assert_eq!(out.active, Active::Cartesian { index: 0 }, "cycle {k}");
    }
    for k in 0..1_000 {
        run.steer(&[object, object], 1);
        match run.step().active {
            Active::Cartesian { index: 1 } => return f64::from(k) * dt_s,
            Active::Cartesian { index: 0 } => {}
            other => panic!("cycle {k} after the switch: {other:?}"),
        }
    }
    panic!("the choice of target 1 never took over");
}

#[test]
fn a_search_holds_its_controller_for_hold_s_and_then_yields_to_the_choice() {
    // The clock starts on the first cycle on target 0, so a 1 s hold has 0.8 s left after 0.2 s.
    let held_s = time_until_the_switch_s(1.0, 0.2);
    assert!(
        (held_s - 0.8).abs() < 0.011,
        "held {held_s} s after the switch"
    );
    assert_eq!(
        time_until_the_switch_s(1.0, 1.5),
        0.0,
        "a search past its hold"
    );
    assert_eq!(
        time_until_the_switch_s(0.0, 0.2),
        0.0,
        "a search without a hold"
    );
}
