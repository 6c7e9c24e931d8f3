//! `proprio bench`: the latency benchmark suite. One command runs the stack over FRI (fake KUKA
//! controller → bridge → rt-loop → estimator → policy host) with rt-loop and the bridge pinned to
//! the real-time core at SCHED_FIFO, a busy load on the other cores, and an iceoryx2 probe pair,
//! for a set duration; then cyclictest on the same core, at the same period, under the same load.
//!
//! It writes into the output folder: `.hgrm` histograms (state → command, cycle compute, period
//! jitter, QP solve, iceoryx2 one-way, FRI receive → reply, cyclictest), a PNG
//! latency-by-percentile plot of each, and `report.md` (percentiles, deadline misses, host
//! facts, the ratio of rt-loop's period jitter to cyclictest's).

mod cyclictest;
mod load;
pub mod probe;
mod report;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::children::{Process, binary_dir};
use crate::demo::{self, DemoPlan, Hardware, RtPlacement};
use crate::supervisor::Supervisor;

pub use load::num_cores;
pub use report::{Percentiles, read_hgrm};

/// The benchmark's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchPlan {
    /// How long the stack runs, and then cyclictest (s).
    pub duration_s: u64,
    /// Busy threads on the other cores.
    pub load_threads: usize,
    /// The real-time core (rt-loop, bridge, probe, cyclictest).
    pub rt_core: usize,
    /// Task and policy of the stack.
    pub task: PathBuf,
    /// The policy.
    pub policy: PathBuf,
    /// The estimator's particles.
    pub particles: usize,
    /// UDP port of the bridge.
    pub fri_port: u16,
    /// Where everything goes.
    pub output_dir: PathBuf,
    /// Service prefix of the stack.
    pub prefix: String,
}

/// Period of rt-loop and of the hardware role (µs).
const PERIOD_US: u64 = 5000;
/// SCHED_FIFO priority of rt-loop, the bridge and cyclictest; the probe runs just below.
const FIFO_PRIORITY: i32 = 80;

/// The histograms of the report: (row name, file name).
const ROWS: [(&str, &str); 7] = [
    ("rt-loop state → command", "rt-loop-state_to_command.hgrm"),
    ("rt-loop cycle compute", "rt-loop-cycle_compute.hgrm"),
    ("rt-loop period jitter", "rt-loop-period_jitter.hgrm"),
    ("rt-loop QP solve", "rt-loop-qp_solve.hgrm"),
    ("iceoryx2 one-way, cross-process", "ipc-one-way.hgrm"),
    (
        "FRI receive → reply (fake controller)",
        "fri-bridge-receive-to-reply.hgrm",
    ),
    ("cyclictest (baseline)", "cyclictest.hgrm"),
];

/// Runs the benchmark; returns the report's path.
pub fn run(plan: &BenchPlan) -> Result<PathBuf, String> {
    let logs = plan.output_dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| format!("{}: {e}", logs.display()))?;
    let started = Instant::now();
    let load = load::Load::start(plan.load_threads, plan.rt_core);
    let stack = run_stack(plan, &logs)?;
    let (cyclic, cyclic_command) =
        cyclictest::run(plan.duration_s, plan.rt_core, FIFO_PRIORITY, PERIOD_US)?;
    let loaded = load.cores.clone();
    drop(load);
    write(&plan.output_dir.join("cyclictest.hgrm"), &cyclic)?;
    let setup = vec![
        format!(
            "stack over FRI for {} s, then cyclictest for {} s: {} s in all",
            plan.duration_s,
            plan.duration_s,
            started.elapsed().as_secs()
        ),
        format!(
            "the fake KUKA controller (the robot's clock) at SCHED_FIFO {} on another core",
            FIFO_PRIORITY - 10
        ),
        format!(
            "real-time core {}: rt-loop at SCHED_FIFO {FIFO_PRIORITY}, the FRI bridge at {}, the iceoryx2 probe pair at {}",
            plan.rt_core,
            FIFO_PRIORITY + demo::BRIDGE_ABOVE_RT_LOOP,
            FIFO_PRIORITY - 10
        ),
        format!(
            "load: {} busy thread(s) on core(s) {loaded:?}",
            loaded.len()
        ),
        format!(
            "period {PERIOD_US} µs; estimator {} particles; baseline `{cyclic_command}`",
            plan.particles
        ),
    ];
    write_report(plan, &setup, &stack)
}

/// What the stack run left besides its histogram files.
struct StackRun {
    summaries: Vec<String>,
}

fn run_stack(plan: &BenchPlan, logs: &Path) -> Result<StackRun, String> {
    let demo_plan = DemoPlan {
        task: plan.task.clone(),
        policy: plan.policy.clone(),
        policy_epsilon: policy_host::episode::chooser::SHIPPED_EPSILON,
        policy_exploration_hold: 1,
        policy_switch_margin: 0.0,
        policy_handover: None,
        episodes: 1,
        first_seed: policy_host::eval::EVAL_SEED_BASE,
        particles: plan.particles,
        max_actions: None,
        output_dir: plan.output_dir.clone(),
        prefix: plan.prefix.clone(),
        hardware: Hardware::FakeFri {
            port: plan.fri_port,
        },
        rt_placement: Some(RtPlacement {
            core: plan.rt_core,
            fifo_priority: FIFO_PRIORITY,
        }),
    };
    let task = model::Task::load(&plan.task).map_err(|e| e.to_string())?;
    let mut supervisor = Supervisor::new(&task, &plan.prefix).map_err(|e| e.to_string())?;
    let mut processes = demo::start_all(&demo_plan, logs).map_err(|e| e.to_string())?;
    let result = measure(plan, &demo_plan, &mut supervisor, &mut processes, logs);
    let (summaries, unclean) = demo::stop_all(&mut processes);
    let ipc = result?;
    write(&plan.output_dir.join("ipc-one-way.hgrm"), &ipc)?;
    if !unclean.is_empty() {
        return Err(format!(
            "did not exit cleanly: {unclean:?} (logs in {})",
            logs.display()
        ));
    }
    let mut lines = summaries.rt_loop;
    lines.extend(summaries.bridge);
    lines.extend(summaries.estimator);
    Ok(StackRun { summaries: lines })
}

/// Brings the stack up, runs the probe beside it for the duration; returns the probe's
/// histogram.
fn measure(
    plan: &BenchPlan,
    demo_plan: &DemoPlan,
    supervisor: &mut Supervisor,
    processes: &mut Vec<Process>,
    logs: &Path,
) -> Result<hdrhistogram::Histogram<u64>, String> {
    supervisor.wait_ready(Duration::from_secs(60), false, || demo::alive(processes))?;
    processes
        .push(demo::start_fake_kuka(demo_plan, plan.fri_port, logs).map_err(|e| e.to_string())?);
    let probe_prefix = format!("{}p", plan.prefix);
    let receiver = probe::Receiver::start(&probe_prefix, plan.rt_core, FIFO_PRIORITY - 10)?;
    let args = [
        "ipc-probe".to_string(),
        "--prefix".to_string(),
        probe_prefix,
        "--seconds".to_string(),
        plan.duration_s.to_string(),
        "--core".to_string(),
        plan.rt_core.to_string(),
        "--priority".to_string(),
        (FIFO_PRIORITY - 10).to_string(),
    ];
    let mut probe =
        Process::start(&binary_dir(), "proprio", &args, logs).map_err(|e| e.to_string())?;
    let end = Instant::now() + Duration::from_secs(plan.duration_s);
    while Instant::now() < end {
        demo::alive(processes)?;
        std::thread::sleep(Duration::from_millis(200));
    }
    let (probe_clean, probe_log) = probe.stop(Duration::from_secs(5));
    let histogram = receiver.finish()?;
    if histogram.is_empty() {
        return Err(format!(
            "the iceoryx2 probe delivered nothing (clean exit {probe_clean}):\n{probe_log}"
        ));
    }
    Ok(histogram)
}

fn write(path: &Path, h: &hdrhistogram::Histogram<u64>) -> Result<(), String> {
    ipc::histogram::write_hgrm(path, h).map_err(|e| format!("{}: {e}", path.display()))
}

fn write_report(plan: &BenchPlan, setup: &[String], stack: &StackRun) -> Result<PathBuf, String> {
    let out = &plan.output_dir;
    let mut rows = Vec::new();
    for (name, file) in ROWS {
        let path = out.join(file);
        let percentiles = read_hgrm(&path)?;
        let png = path.with_extension("png");
        report::plot(&png, name, &[(name, &percentiles)])?;
        rows.push(report::Row {
            name: name.to_string(),
            file: path,
            percentiles,
        });
    }
    let jitter = &rows[2].percentiles;
    let cyclic = &rows[6].percentiles;
    report::plot(
        &out.join("period-jitter-vs-cyclictest.png"),
        "rt-loop period jitter beside cyclictest",
        &[("rt-loop period jitter", jitter), ("cyclictest", cyclic)],
    )?;
    let ratio = Some((
        jitter.p[1] / cyclic.p[1],
        jitter.p[2] / cyclic.p[2],
        jitter.max / cyclic.max,
    ));
    let host = report::HostFacts::read();
    let text = report::markdown(&report::Report {
        rows: &rows,
        host: &host,
        setup,
        summaries: &stack.summaries,
        ratio,
    });
    let path = out.join("report.md");
    std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}
