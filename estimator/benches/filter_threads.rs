//! The filter's step time with worker threads (`EstimatorConfig::threads`), against one thread
//! in the same run, on the scripted touch sequence (approach, two presses).
//!
//! Prints, for each thread count, the step time (p50, p99, max) out of and in contact, and the
//! ratio of the mean step time in contact to one thread's. Thread counts: 1 up to
//! `PROPRIO_THREADS_MAX` (default: the machine's cores). Particles: `PROPRIO_PARTICLES` [300].

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use common::{TouchRun, print_latency, step_histogram};
use estimator::{EstimatorConfig, ParticleFilter};
use hdrhistogram::Histogram;

/// Step times out of and in contact, and the total time in contact.
struct Timing {
    free: Histogram<u64>,
    contact: Histogram<u64>,
    contact_ns: u128,
}

fn env_or(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn run(particles: usize, threads: usize) -> Timing {
    let config = EstimatorConfig {
        particles,
        threads,
        ..EstimatorConfig::default()
    };
    let mut run = TouchRun::new(21);
    let mut filter = ParticleFilter::new(&run.task, config).unwrap();
    let mut timing = Timing {
        free: step_histogram(),
        contact: step_histogram(),
        contact_ns: 0,
    };
    for setpoint in run.setpoints.clone().iter() {
        let record = run.record(setpoint);
        let start = Instant::now();
        let report = filter.step(&record).unwrap();
        let ns = start.elapsed().as_nanos();
        if report.counts.full > 0 {
            timing.contact.record(ns as u64).unwrap();
            timing.contact_ns += ns;
        } else {
            timing.free.record(ns as u64).unwrap();
        }
        run.advance(setpoint);
    }
    timing
}

fn main() {
    let particles = env_or("PROPRIO_PARTICLES", 300);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let max_threads = env_or("PROPRIO_THREADS_MAX", cores).max(1);
    println!("filter step, {particles} particles, scripted touch sequence, {cores} cores");
    let mut baseline_ns_per_step = None;
    for threads in 1..=max_threads {
        let timing = run(particles, threads);
        let per_step = timing.contact_ns as f64 / timing.contact.len().max(1) as f64;
        let baseline = *baseline_ns_per_step.get_or_insert(per_step);
        println!(
            "{threads} thread(s): mean step in contact {:.1} µs, {:.2}x one thread's",
            per_step / 1e3,
            per_step / baseline
        );
        print_latency("  no contact", &timing.free);
        print_latency("  in contact", &timing.contact);
    }
}
