//! The filter's behaviour beyond localisation: bimodality kept, determinism, bad input.

mod common;

use common::TouchRun;
use estimator::{EstimatorConfig, ParticleFilter, Rejection};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use shm_types::StepRecord;
use sim::Setpoint;

/// Bit patterns of everything a belief carries.
fn bits(belief: &shm_types::Belief) -> Vec<u64> {
    let mut out = vec![
        belief.header.seq,
        belief.source_state_seq,
        u64::from(belief.flags),
        belief.entropy_upper_bound_nat.to_bits(),
        belief.effective_sample_size.to_bits(),
    ];
    for c in belief.components() {
        out.push(c.heft.to_bits());
        out.extend(
            c.position_m
                .iter()
                .chain(&c.orientation_wxyz)
                .chain(&c.var_position_m2)
                .chain(&c.var_orientation_rad2)
                .chain(&c.q_robot_rad)
                .map(|v| v.to_bits()),
        );
    }
    out
}

#[test]
fn a_belief_nothing_disambiguates_stays_bimodal() {
    let mut run = TouchRun::new(3);
    let mut filter = ParticleFilter::new(&run.task, EstimatorConfig::default()).unwrap();
    // The robot holds still above the table for 3 s: no touch tells the two modes apart.
    let hold = Setpoint::hold(&run.world.robot_q());
    let mut belief = None;
    for _ in 0..600 {
        let record = run.record(&hold);
        belief = Some(filter.step(&record).unwrap().belief);
        run.advance(&hold);
    }
    let belief = belief.unwrap();
    let components = belief.components();
    assert_eq!(components.len(), 2);
    let mut ys: Vec<(f64, f64)> = components
        .iter()
        .map(|c| (c.position_m[1], c.heft))
        .collect();
    ys.sort_by(|a, b| a.0.total_cmp(&b.0));
    println!(
        "modes at y = {:.3} (heft {:.2}) and y = {:.3} (heft {:.2})",
        ys[0].0, ys[0].1, ys[1].0, ys[1].1
    );
    for ((y, heft), expected) in ys.iter().zip([-0.12, 0.12]) {
        assert!(
            (y - expected).abs() < 0.02,
            "a mode at y = {y}, expected near {expected}"
        );
        assert!(
            (0.3..0.7).contains(heft),
            "heft {heft}: both modes keep their mass"
        );
    }
}

fn belief_trace(seed: u64, threads: usize) -> Vec<Vec<u64>> {
    let mut run = TouchRun::new(21);
    let config = EstimatorConfig {
        seed,
        threads,
        ..EstimatorConfig::default()
    };
    let mut filter = ParticleFilter::new(&run.task, config).unwrap();
    let setpoints: Vec<_> = run.setpoints.iter().take(900).cloned().collect();
    setpoints
        .iter()
        .map(|setpoint| {
            let record = run.record(setpoint);
            let belief = filter.step(&record).unwrap().belief;
            run.advance(setpoint);
            bits(&belief)
        })
        .collect()
}

#[test]
fn the_same_seed_gives_the_same_belief_bit_for_bit() {
    let (first, second) = (belief_trace(9, 1), belief_trace(9, 1));
    assert_eq!(first, second);
    assert_ne!(first.last(), belief_trace(10, 1).last(), "the seed matters");
}

/// With worker threads the filter is as reproducible. (Not bit-identical to one thread: a
/// world keeps rapier's contact warm start from the particle it stepped before, and the
/// shares give the workers other predecessors. `touch_localisation.rs` checks that the
/// threaded filter still localises.)
#[test]
fn worker_threads_keep_the_same_seed_bit_for_bit() {
    assert_eq!(belief_trace(9, 2), belief_trace(9, 2));
}

#[test]
fn bad_records_are_refused_and_counted() {
    let mut run = TouchRun::new(4);
    let mut filter = ParticleFilter::new(
        &run.task,
        EstimatorConfig {
            particles: 50,
            ..EstimatorConfig::default()
        },
    )
    .unwrap();
    let hold = Setpoint::hold(&run.world.robot_q());
    let first = run.record(&hold);
    filter.step(&first).unwrap();
    run.advance(&hold);
    let good = run.record(&hold);

    let mut nan = good;
    nan.state.q_rad[2] = f64::NAN;
    assert!(matches!(filter.step(&nan), Err(Rejection::Malformed(_))));
    let mut six = good;
    six.state.n_joints = 6;
    six.command.n_joints = 6;
    assert!(matches!(
        filter.step(&six),
        Err(Rejection::JointCount { found: 6 }) | Err(Rejection::Malformed(_))
    ));
    assert!(matches!(
        filter.step(&first),
        Err(Rejection::OutOfOrder { seq: 1, last: 1 })
    ));
    assert_eq!(filter.counters().rejected, 3);
    // Nothing was disturbed: the next good record is processed normally.
    let report = filter.step(&good).unwrap();
    assert!(report.belief.validate().is_ok());
    assert_eq!(report.belief.source_state_seq, good.header.seq);
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0xe57),
        ..ProptestConfig::default()
    })]
    /// Arbitrary bytes as a record never panic the filter; whatever it accepts yields a valid
    /// belief.
    #[test]
    fn arbitrary_records_never_panic(bytes in proptest::collection::vec(any::<u8>(), std::mem::size_of::<StepRecord>())) {
        let run = TouchRun::new(5);
        let mut filter = ParticleFilter::new(&run.task, EstimatorConfig { particles: 20, ..EstimatorConfig::default() }).unwrap();
        // SAFETY: StepRecord holds only integers and floats (the wire contract), so any bit
        // pattern is a valid value; read_unaligned handles the byte buffer's alignment.
        let record: StepRecord = unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast()) };
        if let Ok(report) = filter.step(&record) {
            prop_assert!(report.belief.validate().is_ok());
        }
    }
}

/// The guarded PEG-IN-HOLE task's part drawn from its prior with `seed`, and a filter whose
/// prior puts it `offset_y_m` beside that, 1 mm wide, so that no particle is near the truth
/// and re-seeding cannot find it either. The peg goes down where the filter believes the hole
/// is, after 6 s above it, and rests there for 6 s: on the floor of the hole in every
/// particle, 15 mm up, but on the table in truth. Returns each step's flags and the filter's
/// counters.
fn a_peg_set_down_beside_the_part(
    seed: u64,
    offset_y_m: f64,
    inconsistency_rise_chi2: f64,
) -> (Vec<u32>, estimator::filter::FilterCounters) {
    let task = model::Task::load(
        &std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../assets/tasks/peg-in-hole-guarded.toml"),
    )
    .unwrap();
    let mut world = sim::World::new(&task).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let truth = sim::prior::sample_object_pose(&task.prior, &mut rng);
    world.reset(&truth, &mut rng);
    let believed = [truth.translation.x, truth.translation.y + offset_y_m];
    let yaw = truth.rotation.euler_angles().2;
    let mut filter_task = task.clone();
    filter_task.prior.modes = vec![model::task::PriorModeSpec {
        weight: 1.0,
        mean: model::task::PoseSpec {
            xyz_m: [believed[0], believed[1], truth.translation.z],
            rpy_rad: [0.0, 0.0, yaw],
        },
        xyz_sigma_m: [0.001, 0.001, 0.0],
        rotvec_sigma_rad: [0.0, 0.0, 0.005],
    }];
    let config = EstimatorConfig {
        particles: 40,
        inconsistency_rise_chi2,
        ..EstimatorConfig::default()
    };
    let mut filter = ParticleFilter::new(&filter_task, config).unwrap();
    let down_at = |z: f64| {
        let mut pose = common::tool_down_at([believed[0], believed[1], z]);
        pose.rotation = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, yaw) * pose.rotation;
        pose
    };
    let robot = world.robot().clone();
    let start = world.robot_q();
    let above = robot.inverse_kinematics(&down_at(0.12), &start).unwrap();
    let down = robot.inverse_kinematics(&down_at(0.0), &above).unwrap();
    let moves = [(start, above, 2.0, 6.0), (above, down, 2.0, 6.0)];
    let setpoints = common::quintic_moves(&moves, world.dt_s());
    let mut flags = Vec::new();
    for (k, setpoint) in setpoints.iter().enumerate() {
        let record = common::record_of(&task, &world, k as u64 + 1, setpoint, &mut rng);
        flags.push(filter.step(&record).unwrap().belief.flags);
        world.step(setpoint, &mut rng);
    }
    (flags, *filter.counters())
}

#[test]
fn a_lasting_misfit_no_single_step_shows_is_caught_and_re_seeded() {
    use shm_types::BeliefFlags;
    let flagged = |flags: &[u32], bit: u32| flags.iter().filter(|f| *f & bit != 0).count();
    let on = EstimatorConfig::default().inconsistency_rise_chi2;
    // Seed 10000025 of the evaluation ended so: the peg on the table 75 mm from the part,
    // every particle's part under it, for the last 16 decisions.
    for seed in [1, 2] {
        let (flags, counters) = a_peg_set_down_beside_the_part(seed, 0.08, f64::INFINITY);
        assert_eq!(
            counters.degenerate_steps, 0,
            "seed {seed}: a single step showed it"
        );
        assert_eq!(
            flagged(&flags, BeliefFlags::INCONSISTENT),
            0,
            "seed {seed}: check off"
        );
        let (flags, counters) = a_peg_set_down_beside_the_part(seed, 0.08, on);
        let first = flags
            .iter()
            .position(|f| f & BeliefFlags::INCONSISTENT != 0)
            .unwrap_or_else(|| panic!("seed {seed}: never caught"));
        println!(
            "seed {seed}: caught at step {first}, {} times in {} steps",
            counters.inconsistent_steps,
            flags.len()
        );
        assert_eq!(
            counters.inconsistent_steps as usize,
            flagged(&flags, BeliefFlags::INCONSISTENT)
        );
        // Caught only once the peg is down (after 9.5 s), not while it moves freely.
        assert!(
            first > 1900,
            "seed {seed}: caught at step {first}, before the peg was down"
        );
    }
    // Believed where it is, the same moves (the peg in the hole, on its floor) are never
    // flagged.
    for seed in [1, 2] {
        let (flags, counters) = a_peg_set_down_beside_the_part(seed, 0.0, on);
        assert_eq!(counters.inconsistent_steps, 0, "seed {seed}: a false alarm");
        assert_eq!(flagged(&flags, BeliefFlags::INCONSISTENT), 0);
    }
}
