//! QP solve time and cycle time on the same QPs: clarabel (built once, updated in place) beside
//! our dense active-set solver, measured in the same run.
//!
//! The QPs are the ones the cycle builds in a lockstep run against the simulated world, the
//! controller switching among the cube task's targets every half second.

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use common::*;
use hdrhistogram::Histogram;
use model::JointVector;
use rt_loop::config::{QpBackend, RtConfig};
use rt_loop::qp::{BoxQp, ClarabelQp, QpProblem, QpSolver};

fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, 10_000_000_000, 3).unwrap()
}

fn line(name: &str, h: &Histogram<u64>) {
    println!(
        "{name:<34} p50 {:>7.2} µs  p99 {:>7.2} µs  max {:>8.2} µs  (n = {})",
        h.value_at_quantile(0.5) as f64 / 1e3,
        h.value_at_quantile(0.99) as f64 / 1e3,
        h.max() as f64 / 1e3,
        h.len()
    );
}

/// Runs the cycle in lockstep with `backend`, timing each tick; returns the tick histogram and
/// the QPs built.
fn lockstep(backend: QpBackend, cycles: u64) -> (Histogram<u64>, Vec<QpProblem>) {
    let config = RtConfig {
        qp_solver: backend,
        ..RtConfig::default()
    };
    let cube = cube_task().prior.modes[0].mean.isometry();
    let mut run = Lockstep::new(&config);
    let mut ticks = histogram();
    let mut problems = Vec::new();
    for k in 0..cycles {
        run.steer(&[cube, cube], ((k / 100) % 10) as u32);
        let state = run.measure();
        let start = Instant::now();
        let out = run.cycle.tick(&state).unwrap();
        ticks
            .record(start.elapsed().as_nanos().max(1) as u64)
            .unwrap();
        assert!(out.fallback.is_none(), "cycle {k}: {:?}", out.fallback);
        problems.push(*run.cycle.last_problem());
        run.apply(&out.command);
    }
    (ticks, problems)
}

fn time_solver(
    solver: &mut impl QpSolver,
    problems: &[QpProblem],
) -> (Histogram<u64>, Vec<JointVector>) {
    let mut h = histogram();
    let mut solutions = Vec::with_capacity(problems.len());
    let mut x = JointVector::zeros();
    for p in problems {
        let start = Instant::now();
        solver
            .solve(p, &mut x)
            .expect("the cycle's QPs are feasible");
        h.record(start.elapsed().as_nanos().max(1) as u64).unwrap();
        solutions.push(x);
    }
    (h, solutions)
}

fn main() {
    let cycles = 4000;
    let (active_set_ticks, problems) = lockstep(QpBackend::ActiveSet, cycles);
    let (clarabel_ticks, _) = lockstep(QpBackend::Clarabel, cycles);
    let n = problems[0].n;
    let (ours, ours_x) = time_solver(&mut BoxQp::default(), &problems);
    let (clarabel, clarabel_x) = time_solver(&mut ClarabelQp::new(n), &problems);
    let worst = ours_x
        .iter()
        .zip(&clarabel_x)
        .map(|(a, b)| (a - b).amax())
        .fold(0.0f64, f64::max);
    println!(
        "{} QPs of {n} variables and {} limit rows, from a lockstep run of the cube task",
        problems.len(),
        8 * n
    );
    line("QP solve, clarabel (updated)", &clarabel);
    line("QP solve, active set (ours)", &ours);
    line("cycle (tick), clarabel", &clarabel_ticks);
    line("cycle (tick), active set", &active_set_ticks);
    println!(
        "clarabel / active set, QP p50: {:.1}x; largest difference between their solutions {worst:.2e} rad/s²",
        clarabel.value_at_quantile(0.5) as f64 / ours.value_at_quantile(0.5) as f64
    );
}
