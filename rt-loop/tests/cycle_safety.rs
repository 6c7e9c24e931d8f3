//! Limits, switching and faults of the cycle, in lockstep against the simulated world.

mod common;

use common::*;
use model::JointVector;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use rt_loop::config::RtConfig;
use rt_loop::qp::BoxQp;
use rt_loop::tick::{Cycle, Solver};
use rt_loop::{Active, Fallback, setup};
use shm_types::JointCommand;

/// Whether `command` is within every limit of the robot.
fn within_limits(robot: &model::RobotModel, command: &JointCommand) -> Result<(), String> {
    for (i, joint) in robot.joints().iter().enumerate() {
        let l = &joint.limits;
        let (q, v, a) = (
            command.q_d_rad[i],
            command.qd_d_rad_s[i],
            command.qdd_d_rad_s2[i],
        );
        let slack = 1e-9;
        if !(q >= l.lower - slack && q <= l.upper + slack) {
            return Err(format!(
                "joint {i}: q_d {q} outside [{}, {}]",
                l.lower, l.upper
            ));
        }
        if v.abs() > l.velocity * (1.0 + slack) {
            return Err(format!("joint {i}: q̇_d {v} beyond {}", l.velocity));
        }
        if a.abs() > l.acceleration * (1.0 + slack) {
            return Err(format!("joint {i}: q̈_d {a} beyond {}", l.acceleration));
        }
    }
    Ok(())
}

fn pose(xyz: [f64; 3], yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
    )
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 24,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5afe),
        ..ProptestConfig::default()
    })]
    /// Random object modes (so random targets, many unreachable or beyond the limits), random
    /// switching, random start states: every command stays within the limits.
    #[test]
    fn commands_never_leave_the_limits(
        start in proptest::collection::vec(-1.0f64..1.0, 7),
        modes in proptest::collection::vec(((-1.2f64..1.2, -1.2f64..1.2, -0.5f64..1.5), -3.0f64..3.0), 2..=2),
        choices in proptest::collection::vec(0u32..10, 4),
    ) {
        let mut run = Lockstep::new(&RtConfig::default());
        let robot = run.world.robot().clone();
        let mut q0 = JointVector::zeros();
        for (i, joint) in robot.joints().iter().enumerate() {
            q0[i] = start[i] * 0.9 * joint.limits.upper;
        }
        run.world.set_robot_state(&q0, &JointVector::zeros());
        let poses: Vec<_> = modes.iter().map(|((x, y, z), yaw)| pose([*x, *y, *z], *yaw)).collect();
        for (phase, index) in choices.iter().enumerate() {
            for k in 0..60 {
                run.steer(&poses, *index);
                let out = run.step();
                if let Err(e) = within_limits(&robot, &out.command) {
                    return Err(TestCaseError::fail(format!("phase {phase} cycle {k}: {e}")));
                }
            }
        }
        // The limit rows alone kept every set-point inside: the guard never had to step in.
        prop_assert_eq!(run.cycle.counters().guard_replacements, 0);
    }
}

#[test]
fn switching_controllers_mid_motion_keeps_the_velocity_continuous() {
    let task = cube_task();
    let mut run = Lockstep::new(&RtConfig::default());
    let cube = task.prior.modes[0].mean.isometry();
    let robot = run.world.robot().clone();
    let mut previous = JointVector::zeros();
    let mut peak_speed = 0.0f64;
    for (phase, index) in [0u32, 3, 1, 4].into_iter().enumerate() {
        for k in 0..80 {
            run.steer(&[cube, cube], index);
            let out = run.step();
            assert_eq!(out.active, Active::Cartesian { index });
            let velocity = robot.joint_vector(&out.command.qd_d_rad_s[..7]);
            for (i, joint) in robot.joints().iter().enumerate() {
                let jump = (velocity[i] - previous[i]).abs();
                let bound = joint.limits.acceleration * run.world.dt_s() * (1.0 + 1e-9);
                assert!(
                    jump <= bound,
                    "phase {phase} cycle {k} joint {i}: q̇_d jumped {jump} > {bound}"
                );
            }
            peak_speed = peak_speed.max(velocity.amax());
            previous = velocity;
        }
    }
    assert!(
        peak_speed > 0.1,
        "the switches happened while moving (peak {peak_speed} rad/s)"
    );
}

/// Runs `cycles` cycles after `prepare`, returning the last output.
fn after(
    run: &mut Lockstep,
    cycles: usize,
    mut prepare: impl FnMut(&mut Lockstep),
) -> rt_loop::TickOutput {
    let mut out = None;
    for _ in 0..cycles {
        prepare(run);
        out = Some(run.step());
    }
    out.unwrap()
}

#[test]
fn a_stale_belief_leads_to_hold() {
    let cube = cube_task().prior.modes[0].mean.isometry();
    let mut run = Lockstep::new(&RtConfig::default());
    after(&mut run, 20, |r| r.steer(&[cube, cube], 0));
    // The estimator stops: no new belief or choice for 100 ms.
    let out = after(&mut run, 20, |_| {});
    assert_eq!(out.active, Active::Hold);
    assert!(matches!(out.fallback, Some(Fallback::StaleBelief { age_ms }) if age_ms > 50));
    assert!(run.cycle.counters().fallbacks[Fallback::StaleBelief { age_ms: 0 }.kind()] > 0);
    // Hold decelerates to rest.
    let out = after(&mut run, 200, |_| {});
    assert!(
        out.command.qd_d_rad_s.iter().all(|v| v.abs() < 1e-9),
        "at rest"
    );
}

#[test]
fn a_new_episode_forgets_the_last_belief_and_choice() {
    let cube = cube_task().prior.modes[0].mean.isometry();
    let mut run = Lockstep::new(&RtConfig::default());
    let out = after(&mut run, 20, |r| r.steer(&[cube, cube], 0));
    assert!(matches!(out.active, Active::Cartesian { .. }));
    run.episode += 1;
    let out = run.step();
    assert_eq!(out.active, Active::Hold);
    assert_eq!(out.fallback, Some(Fallback::NoBelief));
}

#[test]
fn a_restarted_estimator_and_policy_are_heard_at_once() {
    // After a restart their sequence numbers begin again at 1; their stamps are still new.
    let cube = cube_task().prior.modes[0].mean.isometry();
    let mut run = Lockstep::new(&RtConfig::default());
    after(&mut run, 20, |r| r.steer(&[cube, cube], 0));
    let dof = run.world.robot().dof();
    let n = run.cycle.grid().n_controllers(2) as u32;
    let out = after(&mut run, 40, |r| {
        let stamp = r.seq * r.dt_ns();
        r.cycle.offer_belief(&belief(&[cube, cube], 1, stamp, dof));
        r.cycle.offer_choice(&choice(1, n, 1, stamp));
    });
    assert_eq!(out.fallback, None);
    assert_eq!(out.active, Active::Cartesian { index: 1 });
}

#[test]
fn a_nan_in_a_belief_leads_to_hold() {
    let cube = cube_task().prior.modes[0].mean.isometry();
    let mut run = Lockstep::new(&RtConfig::default());
    after(&mut run, 20, |r| r.steer(&[cube, cube], 0));
    let out = after(&mut run, 1, |r| {
        let stamp = r.seq * r.dt_ns();
        let mut bad = belief(&[cube, cube], r.seq + 1, stamp, 7);
        bad.components[1].position_m[0] = f64::NAN;
        r.cycle.offer_belief(&bad);
    });
    assert_eq!(out.active, Active::Hold);
    assert_eq!(out.fallback, Some(Fallback::InvalidBelief));
    assert_eq!(run.cycle.counters().refused_beliefs, 1);
    // A valid belief restores the controller.
    let out = after(&mut run, 1, |r| r.steer(&[cube, cube], 0));
    assert_eq!(out.active, Active::Cartesian { index: 0 });
}

#[test]
fn an_out_of_range_controller_index_leads_to_hold() {
    let cube = cube_task().prior.modes[0].mean.isometry();
    let mut run = Lockstep::new(&RtConfig::default());
    let out = after(&mut run, 5, |r| {
        let stamp = r.seq * r.dt_ns();
        r.cycle
            .offer_belief(&belief(&[cube, cube], r.seq + 1, stamp, 7));
        // 10 controllers (5 targets x 2 modes); index 12 is beyond them, though the message
        // itself is consistent (n_controllers 16).
        r.cycle.offer_choice(&choice(12, 16, r.seq + 1, stamp));
    });
    assert_eq!(out.active, Active::Hold);
    assert_eq!(out.fallback, Some(Fallback::ChoiceOutOfRange { index: 12 }));
    assert_eq!(
        run.cycle.counters().fallbacks[Fallback::ChoiceOutOfRange { index: 0 }.kind()],
        5
    );
}

#[test]
fn a_qp_failure_leads_to_hold() {
    let task = cube_task();
    let config = RtConfig::default();
    let robot = task.robot_model().unwrap();
    let params = setup::cycle_params(&task, &config, &robot).unwrap();
    let grid = rt_loop::controllers::grid::TargetGrid::new(&task.controllers).unwrap();
    // A solver allowed no iterations always fails, with IterationLimit.
    let starved = Solver::ActiveSet(BoxQp {
        max_iterations: 0,
        tolerance: 1e-12,
    });
    let cycle = Cycle::new(robot, params, grid, starved, ipc::clock::monotonic_ns);
    let mut run = Lockstep::with_cycle(cycle);
    let cube = task.prior.modes[0].mean.isometry();
    let out = after(&mut run, 10, |r| r.steer(&[cube, cube], 0));
    assert_eq!(out.active, Active::Hold);
    assert_eq!(
        out.fallback,
        Some(Fallback::QpFailed(rt_loop::qp::QpFailure::IterationLimit))
    );
    assert_eq!(run.cycle.counters().fallbacks[7], 10);
}

#[test]
fn a_state_with_nan_is_refused_and_the_reference_holds() {
    let cube = cube_task().prior.modes[0].mean.isometry();
    let mut run = Lockstep::new(&RtConfig::default());
    after(&mut run, 10, |r| r.steer(&[cube, cube], 0));
    let mut state = run.measure();
    state.q_rad[3] = f64::NAN;
    let out = run
        .cycle
        .tick(&state)
        .expect("a reference exists, so the cycle answers");
    assert_eq!(out.fallback, Some(Fallback::InvalidState));
    assert!(out.command.q_d_rad.iter().all(|v| v.is_finite()));
}

#[test]
fn a_sustained_load_is_a_fault() {
    let cube = cube_task().prior.modes[0].mean.isometry();
    let mut run = Lockstep::new(&RtConfig::default());
    after(&mut run, 10, |r| r.steer(&[cube, cube], 0));
    // An external push holds A2 0.5 rad off its reference: 100 N·m against a 88 N·m limit.
    let mut pushed = run.world.robot_q();
    pushed[1] += 0.5;
    let mut tripped = None;
    for cycle in 1..=60 {
        run.world.set_robot_state(&pushed, &JointVector::zeros());
        let out = after(&mut run, 1, |r| r.steer(&[cube, cube], 0));
        if out.fallback.is_some() {
            tripped = Some((cycle, out));
            break;
        }
    }
    let (cycle, out) = tripped.expect("the load check trips while the push lasts");
    assert_eq!(out.fallback, Some(Fallback::LoadLimit { joint: 1 }));
    assert_eq!(out.active, Active::Yield);
    // The low-passed error (τ = 50 ms, 5 ms cycles) reaches 88% of the step in 22 cycles:
    // not on the first sample, but well within a tenth of a second or so.
    assert!((15..=30).contains(&cycle), "tripped after {cycle} cycles");
    // Released, the reference gives way to the displaced arm until the load is relieved.
    let out = after(&mut run, 100, |r| r.steer(&[cube, cube], 0));
    assert_eq!(
        out.active,
        Active::Cartesian { index: 0 },
        "the load was relieved"
    );
    assert!(run.cycle.counters().fallbacks[Fallback::LoadLimit { joint: 0 }.kind()] > 1);
}

/// Load-limit faults in 2,000 cycles (10 s) of tracking a free-space target with 2° of
/// encoder noise (the paper's 2σ_nom).
fn load_faults_under_encoder_noise(config: &RtConfig) -> u64 {
    let cube = cube_task().prior.modes[0].mean.isometry();
    let mut run = Lockstep::new(config);
    run.sigma_rad = 2.0f64.to_radians();
    after(&mut run, 2_000, |r| r.steer(&[cube, cube], 0));
    run.cycle.counters().fallbacks[Fallback::LoadLimit { joint: 0 }.kind()]
}

#[test]
fn encoder_noise_alone_does_not_trip_the_filtered_load_check() {
    // Raw, 2° of noise is 7 N·m per σ of K (q_d − q) against the wrist's 20 N·m limit.
    let raw = RtConfig {
        load_filter_time_constant_s: 0.0,
        ..RtConfig::default()
    };
    assert!(
        load_faults_under_encoder_noise(&raw) > 0,
        "the raw check is expected to trip on noise: the filter has something to do"
    );
    assert_eq!(load_faults_under_encoder_noise(&RtConfig::default()), 0);
}

#[test]
fn retract_moves_to_the_safe_pose_and_hold_can_hand_over_to_it() {
    let config = RtConfig {
        safe_controller: rt_loop::config::SafeMode::Hold,
        retract_after_s: Some(0.5),
        ..RtConfig::default()
    };
    let mut run = Lockstep::new(&config);
    let q_safe = run.world.robot_q();
    let mut displaced = q_safe;
    displaced[0] += 0.4;
    displaced[3] -= 0.3;
    run.world.set_robot_state(&displaced, &JointVector::zeros());
    // No belief ever arrives: hold first, then retract after 0.5 s.
    let first = run.step();
    assert_eq!(
        (first.active, first.fallback),
        (Active::Hold, Some(Fallback::NoBelief))
    );
    let mut retracting = 0;
    let mut peak_speed = 0.0f64;
    for _ in 0..1200 {
        let out = run.step();
        if out.active == Active::Retract {
            retracting += 1;
        }
        peak_speed = peak_speed.max(
            out.command
                .qd_d_rad_s
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs())),
        );
    }
    let reference = run.cycle.reference().unwrap();
    let remaining = (reference.q_rad - q_safe).amax();
    assert!(
        retracting > 1000,
        "retract took over after the hold ({retracting} cycles)"
    );
    assert!(
        remaining < 0.01,
        "the reference reached the safe pose ({remaining} rad left)"
    );
    assert!(
        peak_speed <= 0.5 + 1e-9,
        "retract keeps its speed cap ({peak_speed} rad/s)"
    );
}
