//! Real-time throughput of the filter on the scripted touch sequence (approach, two presses),
//! and the GMM fit time, beside scikit-learn's GaussianMixture on the same particle sets.
//!
//! Prints per-step time (p50, p99, max), particle-steps per second and the ratio to the 60,000/s
//! that 300 particles at 200 Hz require, split into the stretches out of and in contact. The
//! particle sets are written to `target/gmm-sets.csv` for `benches/sklearn_gmm.py`, which this
//! benchmark runs when Python is available.
//!
//! `PROPRIO_PARTICLES` sets the particles (300), `PROPRIO_ROUGHENING` the roughening bandwidth,
//! `PROPRIO_ROUGHENING_SHRINKS` (true or false) its Liu–West shrinkage and
//! `PROPRIO_ROUGHENING_CONTACT_WAIT_S` how long a contact lasts before its copies are roughened
//! too (`inf`: never; all three the estimator's defaults).

#[path = "../tests/common/mod.rs"]
mod common;

use std::io::Write;
use std::time::Instant;

use common::{TouchRun, print_latency, step_histogram};
use estimator::filter::sample_of;
use estimator::gmm::Sample;
use estimator::gmm::em::{EmFitter, EmSettings};
use estimator::gmm::quaternion::tangent;
use estimator::{EstimatorConfig, ParticleFilter};

fn samples_of(filter: &ParticleFilter) -> Vec<Sample> {
    let dof = filter.robot().dof();
    filter
        .particles()
        .iter()
        .map(|p| sample_of(p, dof))
        .collect()
}

/// The environment variable `name` parsed, or `default` if it is not set.
fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    match std::env::var(name) {
        Ok(text) => text
            .parse()
            .unwrap_or_else(|_| panic!("{name}={text} does not parse")),
        Err(_) => default,
    }
}

fn main() {
    let particles = env_or("PROPRIO_PARTICLES", 300usize);
    let defaults = EstimatorConfig::default();
    let roughening = env_or("PROPRIO_ROUGHENING", defaults.roughening);
    let roughening_shrinks = env_or("PROPRIO_ROUGHENING_SHRINKS", defaults.roughening_shrinks);
    let roughening_contact_wait_s = env_or(
        "PROPRIO_ROUGHENING_CONTACT_WAIT_S",
        defaults.roughening_contact_wait_s,
    );
    let config = EstimatorConfig {
        particles,
        roughening,
        roughening_shrinks,
        roughening_contact_wait_s,
        ..defaults
    };
    let mut run = TouchRun::new(21);
    let mut filter = ParticleFilter::new(&run.task, config).unwrap();
    let (mut free, mut contact) = (step_histogram(), step_histogram());
    let (mut free_ns, mut contact_ns, mut free_steps, mut contact_steps) =
        (0u128, 0u128, 0u64, 0u64);
    let mut counts = [0usize; 3];
    let (mut sets, mut next_sets) = (Vec::new(), Vec::new());
    for (k, setpoint) in run.setpoints.clone().iter().enumerate() {
        let record = run.record(setpoint);
        let start = Instant::now();
        let report = filter.step(&record).unwrap();
        let ns = start.elapsed().as_nanos();
        let c = report.counts;
        counts[0] += c.full;
        counts[1] += c.object_only;
        counts[2] += c.frozen;
        if c.full > 0 {
            contact.record(ns as u64).unwrap();
            contact_ns += ns;
            contact_steps += 1;
        } else {
            free.record(ns as u64).unwrap();
            free_ns += ns;
            free_steps += 1;
        }
        match k % 20 {
            10 => sets.push(samples_of(&filter)),
            11 => next_sets.push(samples_of(&filter)),
            _ => {}
        }
        run.advance(setpoint);
    }
    println!(
        "filter step, {particles} particles, roughening {roughening} (shrinks: {roughening_shrinks}, in contact after: {roughening_contact_wait_s} s), scripted touch sequence ({} steps)",
        run.setpoints.len()
    );
    print_latency("step, no particle near contact", &free);
    print_latency("step, some particles in the full world", &contact);
    let rate = |ns: u128, steps: u64| particles as f64 * steps as f64 / (ns as f64 * 1e-9);
    let (free_rate, contact_rate) = (rate(free_ns, free_steps), rate(contact_ns, contact_steps));
    let overall = rate(free_ns + contact_ns, free_steps + contact_steps);
    println!(
        "particle-steps per second: out of contact {free_rate:.0} ({:.2}x real time), near contact {contact_rate:.0} ({:.2}x), overall {overall:.0} ({:.2}x)",
        free_rate / 60_000.0,
        contact_rate / 60_000.0,
        overall / 60_000.0
    );
    let total: usize = counts.iter().sum();
    println!(
        "particles stepped: full world {:.1}%, object alone {:.1}%, frozen at rest {:.1}%",
        100.0 * counts[0] as f64 / total as f64,
        100.0 * counts[1] as f64 / total as f64,
        100.0 * counts[2] as f64 / total as f64
    );

    let dof = filter.robot().dof();
    let mut fits = step_histogram();
    let mut fitter = EmFitter::default();
    let mut refines = step_histogram();
    let (mut iterations, mut refine_iterations) = (Vec::new(), Vec::new());
    for (set, next) in sets.iter().zip(&next_sets) {
        let start = Instant::now();
        let fit = fitter.fit(set, dof + 3, &EmSettings::default());
        fits.record(start.elapsed().as_nanos() as u64).unwrap();
        iterations.push(fit.iterations);
        // What the filter does on most steps: refine the previous step's mixture.
        let start = Instant::now();
        let refined = fitter.refine(next, &fit, &EmSettings::default());
        refines.record(start.elapsed().as_nanos() as u64).unwrap();
        refine_iterations.push(refined.iterations);
    }
    let median = |v: &mut Vec<usize>| {
        v.sort();
        (v[v.len() / 2], *v.last().unwrap())
    };
    let (cold, cold_max) = median(&mut iterations);
    let (warm, warm_max) = median(&mut refine_iterations);
    println!(
        "EM iterations: cold median {cold}, max {cold_max}; warm median {warm}, max {warm_max}"
    );
    print_latency("GMM fit (k-medoids + EM, 2 components)", &fits);
    print_latency("GMM warm refine (EM from the previous step)", &refines);
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/gmm-sets.csv");
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    let mut out = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    for (i, set) in sets.iter().enumerate() {
        let reference = set[0].orientation;
        for s in set {
            let v = tangent(&s.orientation, &reference);
            let row: Vec<String> = s
                .linear
                .iter()
                .take(dof + 3)
                .chain(v.iter())
                .map(|x| format!("{x:.9e}"))
                .collect();
            writeln!(out, "{i},{:.9e},{}", s.weight, row.join(",")).unwrap();
        }
    }
    drop(out);
    let script =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("benches/sklearn_gmm.py");
    let ours_p50_us = fits.value_at_quantile(0.5) as f64 / 1e3;
    match std::process::Command::new("python3")
        .arg(&script)
        .arg(&path)
        .arg(format!("{ours_p50_us}"))
        .status()
    {
        Ok(status) if status.success() => {}
        other => println!(
            "scikit-learn comparison not run ({other:?}); run: python3 {} {}",
            script.display(),
            path.display()
        ),
    }
}
