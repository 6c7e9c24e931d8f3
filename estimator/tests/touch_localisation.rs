//! The filter in lockstep against the simulated world: a scripted touch sequence.

mod common;

use common::TouchRun;
use estimator::{EstimatorConfig, ParticleFilter};

#[test]
fn touching_the_cube_from_two_sides_localises_it() {
    touch_and_check(1);
}

#[test]
fn the_filter_localises_with_worker_threads_too() {
    touch_and_check(2);
}

fn touch_and_check(threads: usize) {
    let mut run = TouchRun::new(21);
    let config = EstimatorConfig {
        threads,
        ..EstimatorConfig::default()
    };
    let mut filter = ParticleFilter::new(&run.task, config).unwrap();
    let setpoints = run.setpoints.clone();
    let mut entropies = Vec::new();
    let mut belief = None;
    for setpoint in &setpoints {
        let record = run.record(setpoint);
        let report = filter.step(&record).unwrap();
        entropies.push(report.belief.entropy_upper_bound_nat);
        belief = Some(report.belief);
        run.advance(setpoint);
    }
    let belief = belief.unwrap();
    let dominant = belief
        .components()
        .iter()
        .max_by(|a, b| a.heft.total_cmp(&b.heft))
        .unwrap();
    let truth = run.world.object_pose().translation.vector;
    let error_xy = (dominant.position_m[0] - truth.x).hypot(dominant.position_m[1] - truth.y);
    let (first, last) = (entropies[0], *entropies.last().unwrap());
    println!(
        "entropy bound {first:.2} -> {last:.2} nat; dominant mode (heft {:.2}) {:.1} mm from the truth; {:?}",
        dominant.heft,
        error_xy * 1e3,
        filter.counters()
    );
    assert!(
        last < first - 2.0,
        "the entropy bound fell by {} nat",
        first - last
    );
    assert!(
        error_xy < 0.01,
        "the dominant mode is {error_xy} m from the truth"
    );
}
