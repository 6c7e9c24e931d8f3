//! Roughening copies whose arm is in contact (decision 0019): the scripted touches press on the
//! cube's sides long enough for resampling to copy particles in contact.

mod common;

use common::TouchRun;
use estimator::filter::FilterCounters;
use estimator::touch::TouchTest;
use estimator::{EstimatorConfig, ParticleFilter};

/// With roughening in contact, copies made during a press are jittered while their arm still
/// presses, and some jitters, those that would push the cube into the arm, are refused; the
/// cubes reach no deeper into their arms than without it (the deepest overlap, the same with or
/// without, is presumably a particle's arm sweeping into a cube that is not there, which the
/// contact solver then pushes out). Without it (the default), a copy in contact waits for its
/// arm to be free.
#[test]
fn copies_in_contact_are_roughened_only_when_asked_and_never_into_the_arm() {
    let with = run_touches(EstimatorConfig {
        roughening_contact_wait_s: 0.0,
        ..EstimatorConfig::default()
    });
    let without = run_touches(EstimatorConfig::default());
    let (c, d) = (with.counters, without.counters);
    println!(
        "with: {c:?}, deepest overlap {:.2} mm; without: {d:?}, {:.2} mm",
        with.deepest_overlap_m * 1e3,
        without.deepest_overlap_m * 1e3
    );
    assert!(c.roughened_in_contact > 0, "{c:?}");
    assert!(c.roughened_in_contact <= c.roughened_copies, "{c:?}");
    assert!(
        c.refused_contact_jitters > 0,
        "no jitter pressed into a side contact: the check was not exercised; {c:?}"
    );
    assert!(
        with.deepest_overlap_m <= without.deepest_overlap_m + 1e-3,
        "a cube reached {:.2} mm into its arm, {:.2} mm without roughening in contact",
        with.deepest_overlap_m * 1e3,
        without.deepest_overlap_m * 1e3
    );
    assert!(d.resampled_copies > 0 && d.roughened_copies > 0, "{d:?}");
    assert_eq!(d.roughened_in_contact, 0, "{d:?}");
    assert_eq!(d.refused_contact_jitters, 0, "{d:?}");
}

/// The overlap that decides whether a jitter is taken, on the guarded PEG-IN-HOLE task's peg
/// (a 4 cm square box) and hole part (walls 3 cm thick around a 5 cm hole, tops at 5 cm).
#[test]
fn the_overlap_grows_only_when_the_object_is_pushed_into_the_tool() {
    let task = model::Task::load(
        &std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../assets/tasks/peg-in-hole-guarded.toml"),
    )
    .unwrap();
    let robot = task.robot_model().unwrap();
    let touch = TouchTest::new(&task, &robot);
    let seed = robot.joint_vector(&task.robot.q_initial_rad);
    let part_at = |dx: f64| nalgebra::Isometry3::translation(0.6 + dx, 0.0, 0.0);
    let overlap_mm = |tcp: [f64; 3], dx: f64| {
        let tcp = [0.6 + tcp[0], tcp[1], tcp[2]];
        let q = robot
            .inverse_kinematics(&common::tool_down_at(tcp), &seed)
            .unwrap();
        touch.deepest_overlap_m(&robot.forward(&q), &part_at(dx)) * 1e3
    };
    // The peg resting 0.5 mm deep on the +x wall's top, its centre 4 cm off the hole's.
    let on_rim = [0.04, 0.0, 0.0495];
    let rim_mm = overlap_mm(on_rim, 0.0);
    assert!((rim_mm - 0.5).abs() < 0.1, "{rim_mm} mm on the rim");
    // The part slid along under it, either way, by as much as the rim allows: the same.
    for dx in [-0.02, 0.005, 0.03] {
        let slid_mm = overlap_mm(on_rim, dx);
        assert!(
            (slid_mm - rim_mm).abs() < 0.1,
            "{slid_mm} mm with the part {dx} m over"
        );
    }
    // The hole slid under it: no overlap at all.
    assert_eq!(overlap_mm(on_rim, 0.04), 0.0);
    // The peg 5 mm down in the hole, its side 1 mm from the +x wall's inner face: the wall
    // pushed 3 mm into its side reaches 2 mm deep; pulled away, nothing.
    let sunk = [0.004, 0.0, 0.045];
    assert_eq!(overlap_mm(sunk, 0.0), 0.0);
    let pushed_mm = overlap_mm(sunk, -0.003);
    assert!((pushed_mm - 2.0).abs() < 0.1, "{pushed_mm} mm pushed in");
    assert_eq!(overlap_mm(sunk, 0.003), 0.0);
}

struct Run {
    counters: FilterCounters,
    /// The deepest any particle's object reached into its own arm after a step (m).
    deepest_overlap_m: f64,
}

fn run_touches(config: EstimatorConfig) -> Run {
    run_touches_losing(config, None)
}

/// The touch script, the filter never shown every `lose_one_in`-th record (as a real-time
/// estimator drops records it cannot catch up on).
fn run_touches_losing(config: EstimatorConfig, lose_one_in: Option<usize>) -> Run {
    let mut run = TouchRun::new(21);
    let robot = run.task.robot_model().unwrap();
    let touch = TouchTest::new(&run.task, &robot);
    let mut filter = ParticleFilter::new(&run.task, config).unwrap();
    let setpoints = run.setpoints.clone();
    let mut deepest_overlap_m = 0.0_f64;
    for (k, setpoint) in setpoints.iter().enumerate() {
        let record = run.record(setpoint);
        if lose_one_in.is_some_and(|n| k > 0 && k % n == 0) {
            run.advance(setpoint);
            continue;
        }
        filter.step(&record).unwrap();
        for p in filter.particles().iter().filter(|p| !p.shared_arm) {
            let poses = robot.forward(&p.state.q_rad);
            deepest_overlap_m =
                deepest_overlap_m.max(touch.deepest_overlap_m(&poses, &p.state.pose_world_object));
        }
        run.advance(setpoint);
    }
    Run {
        counters: *filter.counters(),
        deepest_overlap_m,
    }
}

/// Records lost while the arm presses (a real-time estimator that falls behind drops all but
/// the newest few) re-anchor every arm at the measurement, but a copy whose arm is still in
/// contact after that has been in contact all along: its wait goes on. Before, each re-anchor
/// began the wait again, so that with a record lost more often than the wait no copy in
/// contact was ever roughened (decision 0019, "Lost records").
#[test]
fn lost_records_do_not_restart_the_wait_of_a_copy_in_contact() {
    let config = EstimatorConfig {
        roughening_contact_wait_s: 0.5,
        ..EstimatorConfig::default()
    };
    let whole = run_touches_losing(config.clone(), None);
    let losing = run_touches_losing(config, Some(LOSE_ONE_IN));
    let (w, l) = (whole.counters, losing.counters);
    println!("every record: {w:?}\none in {LOSE_ONE_IN} lost: {l:?}");
    assert!(w.roughened_in_contact > 0, "{w:?}");
    assert!(
        l.reinitialisations > 10,
        "too few records lost to test anything: {l:?}"
    );
    // 14 against 29 when this was written (0 before the fix): the lost records change where
    // the set resamples, so only the order of magnitude is the same.
    assert!(
        l.roughened_in_contact > 0 && l.roughened_in_contact * 3 >= w.roughened_in_contact,
        "losing records roughened {} copies in contact, every record {}",
        l.roughened_in_contact,
        w.roughened_in_contact
    );
}

/// A record lost every 0.3 s, more often than the 0.5 s wait.
const LOSE_ONE_IN: usize = 60;
