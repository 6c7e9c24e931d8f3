//! The filter's behaviour beyond localisation: bimodality kept, determinism, bad input.

mod common;

use common::TouchRun;
use estimator::{EstimatorConfig, ParticleFilter, Rejection};
use proptest::prelude::*;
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
