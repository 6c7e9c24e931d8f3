//! A transit's `hold_s`: a move that has begun to cross keeps its controller until it has come
//! down, whatever the choice says, for at most `hold_s`; then the choice takes over again.

mod common;

use common::*;
use model::task::TransitSpec;
use nalgebra::{Isometry3, Point3};
use rt_loop::config::RtConfig;
use rt_loop::{Active, setup};

const HEIGHT_M: f64 = 0.12;
const LIFT_BAND_M: f64 = 0.01;

/// The cube task with guarded approaches, and targets 1 and 2 moved 15 cm to either side of
/// the cube, 2 cm up, so that moving between them crosses in free space.
fn cube_with_transit(hold_s: f64) -> model::Task {
    let mut task = cube_task();
    task.controllers.transit = Some(TransitSpec {
        height_m: HEIGHT_M,
        capture_radius_m: 0.004,
        funnel_slope: 0.1,
        lift_band_m: LIFT_BAND_M,
        hold_s,
    });
    task.controllers.targets[1].pose.xyz_m = [0.15, 0.0, 0.02];
    task.controllers.targets[2].pose.xyz_m = [-0.15, 0.0, 0.02];
    task
}

/// What happened after the switch.
struct Switch {
    /// Time from the switch until the cycle ran the new choice (s).
    after_s: f64,
    /// The reference TCP in the object frame when it did.
    tcp_in_object: Point3<f64>,
}

/// Chooses target 1 until its move has crossed for `crossing_s`, then target 2, and tells when
/// the cycle ran target 2.
fn switch_while_crossing(hold_s: f64, crossing_s: f64) -> Switch {
    let task = cube_with_transit(hold_s);
    let cycle = setup::build_cycle(&task, &RtConfig::default()).unwrap();
    let mut run = Lockstep::with_cycle(cycle);
    let object = task.prior.modes[0].mean.isometry();
    let dt_s = run.world.dt_s();
    let tcp = |run: &Lockstep| -> Point3<f64> {
        let q = run.cycle.reference().unwrap().q_rad;
        let world = run.world.robot().forward(&q).pose_world_tcp;
        object.inverse_transform_point(&Point3::from(world.translation.vector))
    };
    let mut crossed_s = None;
    for k in 0..2_000 {
        run.steer(&[object], 1);
        assert_eq!(
            run.step().active,
            Active::Cartesian { index: 1 },
            "cycle {k}"
        );
        let high = tcp(&run).z >= HEIGHT_M - LIFT_BAND_M;
        crossed_s = crossed_s.map(|s| s + dt_s).or(high.then_some(0.0));
        if crossed_s.is_some_and(|s| s >= crossing_s) {
            break;
        }
    }
    assert!(
        crossed_s.is_some(),
        "the move to target 1 never rose to the crossing height"
    );
    for k in 0..2_000 {
        run.steer(&[object], 2);
        match run.step().active {
            Active::Cartesian { index: 2 } => {
                return Switch {
                    after_s: f64::from(k) * dt_s,
                    tcp_in_object: tcp(&run),
                };
            }
            Active::Cartesian { index: 1 } => {}
            other => panic!("cycle {k} after the switch: {other:?}"),
        }
    }
    panic!("the choice of target 2 never took over");
}

fn target_1(task: &model::Task) -> Isometry3<f64> {
    task.controllers.targets[1].pose.isometry()
}

#[test]
fn a_crossing_move_holds_its_controller_until_it_has_come_down() {
    let held = switch_while_crossing(5.0, 0.05);
    let target = target_1(&cube_with_transit(5.0)).translation.vector;
    let p = held.tcp_in_object;
    assert!(held.after_s > 0.3, "held only {} s", held.after_s);
    assert!(
        p.z <= target.z + LIFT_BAND_M + 1e-3,
        "the hold ended {} m above target 1",
        p.z - target.z
    );
    let off_m = (p.x - target.x).hypot(p.y - target.y);
    assert!(off_m < 0.01, "the hold ended {off_m} m beside target 1");
}

#[test]
fn without_a_hold_or_past_it_the_choice_goes_through() {
    assert_eq!(switch_while_crossing(0.0, 0.05).after_s, 0.0, "no hold");
    let capped = switch_while_crossing(0.2, 0.05);
    assert!(
        // 0.2 s from the cycle the crossing began on, less the 0.05 s before the switch and
        // that first cycle.
        (capped.after_s - 0.145).abs() < 0.006,
        "a 0.2 s hold, 0.05 s into the crossing, held {} s",
        capped.after_s
    );
    assert!(
        capped.tcp_in_object.z > HEIGHT_M - 3.0 * LIFT_BAND_M,
        "a capped hold ends before the descent"
    );
}
