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

/// Resampling during a press copies the particles that explain it. Their arms are in contact
/// then, so without roughening in contact (decision 0019) their objects are not jittered at
/// once, but later, once the arm is free and the object at rest: some copies are roughened at
/// steps that did not resample, and when the script has backed off, none is left waiting.
#[test]
fn copies_made_in_contact_are_roughened_once_the_arm_is_free() {
    let touches = run_touches(EstimatorConfig {
        roughening_contact_wait_s: f64::INFINITY,
        ..EstimatorConfig::default()
    });
    let counters = touches.counters;
    assert!(counters.resampled_copies > 0, "{counters:?}");
    assert!(
        touches.roughened_later > 0,
        "every copy was roughened at its resampling; {counters:?}"
    );
    assert!(counters.roughened_copies <= counters.resampled_copies);
    assert!(touches.particles.iter().all(|p| !p.awaits_roughening));
}

/// With roughening off, nothing is jittered: what the previous test sees is the roughening.
#[test]
fn without_roughening_no_copy_is_jittered() {
    let config = EstimatorConfig {
        roughening: 0.0,
        ..EstimatorConfig::default()
    };
    let touches = run_touches(config);
    assert!(
        touches.counters.resampled_copies > 0,
        "{:?}",
        touches.counters
    );
    assert_eq!(touches.counters.roughened_copies, 0);
}

struct Touches {
    counters: estimator::filter::FilterCounters,
    /// Copies roughened at steps that did not resample.
    roughened_later: u64,
    particles: Vec<estimator::particle::Particle>,
}

fn run_touches(config: EstimatorConfig) -> Touches {
    let mut run = TouchRun::new(21);
    let mut filter = ParticleFilter::new(&run.task, config).unwrap();
    let setpoints = run.setpoints.clone();
    let mut roughened_later = 0;
    for setpoint in &setpoints {
        let record = run.record(setpoint);
        let before = filter.counters().roughened_copies;
        let report = filter.step(&record).unwrap();
        if !report.resampled {
            roughened_later += filter.counters().roughened_copies - before;
        }
        run.advance(setpoint);
    }
    Touches {
        counters: *filter.counters(),
        roughened_later,
        particles: filter.particles().to_vec(),
    }
}
