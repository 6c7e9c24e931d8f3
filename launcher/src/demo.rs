//! The main job: the whole system in simulation as separate processes over iceoryx2, a few
//! episodes of a task with the shipped policy, and what happened.
//!
//! It starts, each under its own service prefix:
//! `proprio-sim` (real time) → `proprio-rt-loop` → `proprio-estimator` → `proprio-policy-host`,
//! supervises the episodes (see [`crate::supervisor`]), stops the processes in reverse order
//! with SIGTERM, prints rt-loop's latency summary and checks that no iceoryx2 service or dead
//! node is left behind.

use std::path::{Path, PathBuf};
use std::time::Duration;

use policy_host::episode::Outcome;

use crate::children::{ChildError, Process, binary_dir};
use crate::supervisor::{EpisodeReport, Supervisor};

/// Settings of the main job.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoPlan {
    /// The task file.
    pub task: PathBuf,
    /// The policy (ONNX, with its golden file).
    pub policy: PathBuf,
    /// Episodes to run.
    pub episodes: usize,
    /// Seed of the first episode; the others follow.
    pub first_seed: u64,
    /// The estimator's particles.
    pub particles: usize,
    /// Stop each episode after this many actions (the task's limit if unset).
    pub max_actions: Option<u32>,
    /// Logs and histograms.
    pub output_dir: PathBuf,
    /// Service prefix.
    pub prefix: String,
}

/// What the main job found.
#[derive(Clone, Debug)]
pub struct DemoReport {
    /// Each episode.
    pub episodes: Vec<EpisodeReport>,
    /// rt-loop's latency summary lines.
    pub rt_loop_summary: Vec<String>,
    /// Processes that did not exit cleanly on SIGTERM.
    pub unclean_exits: Vec<String>,
    /// iceoryx2 services and dead nodes left behind.
    pub stale: Vec<String>,
}

impl DemoReport {
    /// Successful episodes.
    pub fn successes(&self) -> usize {
        self.episodes
            .iter()
            .filter(|e| e.outcome == Outcome::Success)
            .count()
    }
}

fn args(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

/// Runs the main job.
pub fn run(plan: &DemoPlan) -> Result<DemoReport, String> {
    let mut task = model::Task::load(&plan.task).map_err(|e| e.to_string())?;
    if let Some(max) = plan.max_actions {
        task.episode.max_actions = max;
    }
    let logs = plan.output_dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| format!("{}: {e}", logs.display()))?;
    let mut processes = start_all(plan, &logs).map_err(|e| e.to_string())?;
    let result = supervise(&task, plan, &mut processes);
    let (rt_loop_summary, unclean_exits) = stop_all(&mut processes);
    let episodes = result?;
    let mut stale = ipc::inventory::services_under(&plan.prefix).map_err(|e| e.to_string())?;
    stale.extend(
        ipc::inventory::dead_nodes()
            .map_err(|e| e.to_string())?
            .into_iter()
            .map(|n| format!("dead node {n}")),
    );
    Ok(DemoReport {
        episodes,
        rt_loop_summary,
        unclean_exits,
        stale,
    })
}

/// Starts the four processes, the hardware role first.
fn start_all(plan: &DemoPlan, logs: &Path) -> Result<Vec<Process>, ChildError> {
    let dir = binary_dir();
    let task = plan.task.to_string_lossy().to_string();
    let out = plan.output_dir.to_string_lossy().to_string();
    let prefix = plan.prefix.as_str();
    let particles = plan.particles.to_string();
    let policy = plan.policy.to_string_lossy().to_string();
    let common = ["--task", task.as_str(), "--prefix", prefix];
    let list: [(&str, Vec<&str>); 4] = [
        ("proprio-sim", vec!["--pacing", "realtime"]),
        (
            "proprio-rt-loop",
            vec!["--allow-non-rt", "--output-dir", &out],
        ),
        (
            "proprio-estimator",
            vec!["--particles", &particles, "--output-dir", &out],
        ),
        (
            "proprio-policy-host",
            vec!["--policy", &policy, "--output-dir", &out],
        ),
    ];
    let mut started = Vec::new();
    for (name, extra) in list {
        let all: Vec<&str> = common.iter().copied().chain(extra).collect();
        started.push(Process::start(&dir, name, &args(&all), logs)?);
    }
    Ok(started)
}

fn alive(processes: &mut [Process]) -> Result<(), String> {
    if ipc::signals::termination_requested() {
        return Err("interrupted".into());
    }
    processes
        .iter_mut()
        .try_for_each(|p| p.check_alive())
        .map_err(|e| e.to_string())
}

fn supervise(
    task: &model::Task,
    plan: &DemoPlan,
    processes: &mut [Process],
) -> Result<Vec<EpisodeReport>, String> {
    let mut supervisor = Supervisor::new(task, &plan.prefix).map_err(|e| e.to_string())?;
    supervisor.wait_ready(Duration::from_secs(60), || alive(processes))?;
    eprintln!(
        "proprio: all processes are up; {} episodes of `{}`",
        plan.episodes, task.name
    );
    let mut reports = Vec::with_capacity(plan.episodes);
    for i in 0..plan.episodes {
        let seed = plan.first_seed + i as u64;
        let report = supervisor.run_episode(seed, || alive(processes))?;
        println!("{}", episode_line(i + 1, &report));
        reports.push(report);
    }
    Ok(reports)
}

/// One episode as a line of the output.
pub fn episode_line(number: usize, e: &EpisodeReport) -> String {
    format!(
        "episode {number} (seed {}): {:?} after {:.1} s, {} controller choices, {} beliefs",
        e.seed, e.outcome, e.duration_s, e.choices, e.beliefs
    )
}

/// Stops the processes in reverse order; returns rt-loop's summary and who exited uncleanly.
fn stop_all(processes: &mut [Process]) -> (Vec<String>, Vec<String>) {
    let mut summary = Vec::new();
    let mut unclean = Vec::new();
    for process in processes.iter_mut().rev() {
        let (clean, log) = process.stop(Duration::from_secs(10));
        if !clean {
            unclean.push(process.name().to_string());
        }
        if process.name() == "proprio-rt-loop" {
            summary = log
                .lines()
                .filter(|l| l.contains(" p50 ") || l.contains("cycles "))
                .map(|l| l.trim_start_matches("proprio-rt-loop: ").to_string())
                .collect();
        }
    }
    (summary, unclean)
}
