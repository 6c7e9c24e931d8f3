//! The main job: the whole system in simulation as separate processes over iceoryx2, a few
//! episodes of a task with the shipped policy, and what happened.
//!
//! It starts, each under its own service prefix:
//! `proprio-sim` (real time) → `proprio-rt-loop` → `proprio-estimator` → `proprio-policy-host`,
//! or with [`Hardware::FakeFri`] the hardware role over FRI: `proprio-fri-bridge` first, and
//! once the others are up `proprio-fake-kuka` (the simulated robot behind a fake KUKA
//! controller on loopback UDP), supervises the episodes (see [`crate::supervisor`]), stops the processes in reverse order
//! with SIGTERM, prints rt-loop's latency summary and checks that no iceoryx2 service or dead
//! node is left behind.

use std::path::{Path, PathBuf};
use std::time::Duration;

use policy_host::episode::Outcome;

use crate::children::{ChildError, Process, binary_dir};
use crate::supervisor::{EpisodeReport, Start, Supervisor};

/// Which process plays the hardware role.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hardware {
    /// `proprio-sim` over iceoryx2.
    Sim,
    /// `proprio-fri-bridge` talking FRI over loopback UDP to `proprio-fake-kuka` on this port.
    /// Its robot cannot be reset, so it runs one episode.
    FakeFri {
        /// UDP port of the bridge.
        port: u16,
    },
}

/// Where the real-time processes go (the benchmark pins them; the demo does not).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RtPlacement {
    /// The core of rt-loop and the FRI bridge.
    pub core: usize,
    /// Their SCHED_FIFO priority.
    pub fifo_priority: i32,
}

/// Settings of the main job.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoPlan {
    /// The task file.
    pub task: PathBuf,
    /// The policy (ONNX, with its golden file).
    pub policy: PathBuf,
    /// The policy's exploration ε (see `proprio-policy-host --help`).
    pub policy_epsilon: f64,
    /// Longest hold of the policy's random controllers, in decisions (1: no hold).
    pub policy_exploration_hold: u32,
    /// Hysteresis of the policy's greedy choice, in Q-value units (0: the plain argmax).
    pub policy_switch_margin: f32,
    /// The script the policy hands over to, and after how many decisions of an episode (see
    /// `proprio-policy-host --help`; not the paper's method).
    pub policy_handover: Option<(policy_host::episode::script::Script, u32)>,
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
    /// The hardware role.
    pub hardware: Hardware,
    /// Pinning and priority of rt-loop and the bridge; `None` leaves them to the defaults.
    pub rt_placement: Option<RtPlacement>,
}

/// What the main job found.
#[derive(Clone, Debug)]
pub struct DemoReport {
    /// Each episode.
    pub episodes: Vec<EpisodeReport>,
    /// rt-loop's latency summary lines.
    pub rt_loop_summary: Vec<String>,
    /// The FRI bridge's summary line (with [`Hardware::FakeFri`]).
    pub bridge_summary: Vec<String>,
    /// The estimator's summary line: beliefs, records caught up through and dropped, step
    /// time. It says whether the estimator kept up.
    pub estimator_summary: Vec<String>,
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
    // The supervisor subscribes first, so that it sees each process's first health message:
    // with FRI nothing else comes from the estimator until the fake controller starts.
    let supervisor = Supervisor::new(&task, &plan.prefix).map_err(|e| e.to_string())?;
    let mut processes = start_all(plan, &logs).map_err(|e| e.to_string())?;
    let result = supervise(supervisor, &task, plan, &mut processes, &logs);
    let (summaries, unclean_exits) = stop_all(&mut processes);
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
        rt_loop_summary: summaries.rt_loop,
        bridge_summary: summaries.bridge,
        estimator_summary: summaries.estimator,
        unclean_exits,
        stale,
    })
}

/// Starts the processes, the hardware role first (with FRI: the bridge; the fake controller
/// comes once the others are up, see [`start_fake_kuka`]).
pub(crate) fn start_all(plan: &DemoPlan, logs: &Path) -> Result<Vec<Process>, ChildError> {
    let dir = binary_dir();
    let task = plan.task.to_string_lossy().to_string();
    let out = plan.output_dir.to_string_lossy().to_string();
    let prefix = plan.prefix.as_str();
    let particles = plan.particles.to_string();
    let policy = plan.policy.to_string_lossy().to_string();
    let epsilon = plan.policy_epsilon.to_string();
    let hold = plan.policy_exploration_hold.to_string();
    let margin = plan.policy_switch_margin.to_string();
    let handover: Vec<String> = match &plan.policy_handover {
        None => Vec::new(),
        Some((script, after)) => vec![
            "--handover-script".into(),
            script.to_string(),
            "--handover-after".into(),
            after.to_string(),
        ],
    };
    let common = ["--task", task.as_str(), "--prefix", prefix];
    let (bind, histogram) = match plan.hardware {
        Hardware::Sim => (String::new(), String::new()),
        Hardware::FakeFri { port } => (
            format!("127.0.0.1:{port}"),
            plan.output_dir
                .join("fri-bridge-receive-to-reply.hgrm")
                .to_string_lossy()
                .to_string(),
        ),
    };
    let (rt_loop_placement, bridge_placement) = placement_args(plan)?;
    let hardware: (&str, Vec<&str>) = match plan.hardware {
        Hardware::Sim => ("proprio-sim", vec!["--pacing", "realtime"]),
        Hardware::FakeFri { .. } => (
            "proprio-fri-bridge",
            ["--bind", &bind, "--allow-non-rt", "--histogram", &histogram]
                .into_iter()
                .chain(bridge_placement.iter().map(String::as_str))
                .collect(),
        ),
    };
    let list: [(&str, Vec<&str>); 4] = [
        hardware,
        (
            "proprio-rt-loop",
            ["--allow-non-rt", "--output-dir", &out]
                .into_iter()
                .chain(rt_loop_placement.iter().map(String::as_str))
                .collect(),
        ),
        (
            "proprio-estimator",
            vec!["--particles", &particles, "--output-dir", &out],
        ),
        (
            "proprio-policy-host",
            vec![
                "--policy",
                &policy,
                "--epsilon",
                &epsilon,
                "--exploration-hold",
                &hold,
                "--switch-margin",
                &margin,
                "--output-dir",
                &out,
            ]
            .into_iter()
            .chain(handover.iter().map(String::as_str))
            .collect(),
        ),
    ];
    let mut started = Vec::new();
    for (name, extra) in list {
        let all: Vec<&str> = common.iter().copied().chain(extra).collect();
        started.push(Process::start(&dir, name, &args(&all), logs)?);
    }
    Ok(started)
}

/// The bridge runs this far above rt-loop on their shared core: rt-loop polls (spins) for the
/// state just before it is due, and a bridge at the same priority could not preempt it to
/// publish that state.
pub const BRIDGE_ABOVE_RT_LOOP: i32 = 5;

/// rt-loop's and the bridge's extra arguments for [`DemoPlan::rt_placement`]. rt-loop takes its
/// core and priority from a configuration file, written beside the logs.
fn placement_args(plan: &DemoPlan) -> Result<(Vec<String>, Vec<String>), ChildError> {
    let Some(p) = plan.rt_placement else {
        return Ok((Vec::new(), Vec::new()));
    };
    let config = plan.output_dir.join("rt-loop-placement.toml");
    let text = format!(
        "# Written by proprio for this run.\n[rt_loop]\ncpu_core = {}\nfifo_priority = {}\nlock_memory = true\n",
        p.core, p.fifo_priority
    );
    std::fs::write(&config, text).map_err(|source| ChildError::Spawn {
        name: format!("proprio-rt-loop (writing {})", config.display()),
        source,
    })?;
    let rt_loop = vec!["--config".to_string(), config.to_string_lossy().to_string()];
    let bridge = vec![
        "--cpu-core".to_string(),
        p.core.to_string(),
        "--fifo-priority".to_string(),
        (p.fifo_priority + BRIDGE_ABOVE_RT_LOOP).to_string(),
    ];
    Ok((rt_loop, bridge))
}

/// The fake KUKA controller: commanding until stopped, ground truth for the supervisor.
pub(crate) fn start_fake_kuka(
    plan: &DemoPlan,
    port: u16,
    logs: &Path,
) -> Result<Process, ChildError> {
    let client = format!("127.0.0.1:{port}");
    let seed = plan.first_seed.to_string();
    // With placed real-time processes, the fake robot's clock runs at real-time priority on
    // another core, as a robot controller's would, so that a load does not disturb it.
    let placement: Vec<String> = plan.rt_placement.map_or_else(Vec::new, |p| {
        let other = if p.core == 0 { 1 } else { 0 };
        [
            "--cpu-core".to_string(),
            other.to_string(),
            "--fifo-priority".to_string(),
            (p.fifo_priority - 10).to_string(),
        ]
        .to_vec()
    });
    let list = [
        "--task",
        &plan.task.to_string_lossy(),
        "--client",
        &client,
        "--active",
        "forever",
        "--seed",
        &seed,
        "--ground-truth-prefix",
        &plan.prefix,
    ]
    .map(|s| s.to_string());
    let all: Vec<String> = list.into_iter().chain(placement).collect();
    Process::start(&binary_dir(), "proprio-fake-kuka", &all, logs)
}

pub(crate) fn alive(processes: &mut [Process]) -> Result<(), String> {
    if ipc::signals::termination_requested() {
        return Err("interrupted".into());
    }
    processes
        .iter_mut()
        .try_for_each(|p| p.check_alive())
        .map_err(|e| e.to_string())
}

fn supervise(
    mut supervisor: Supervisor,
    task: &model::Task,
    plan: &DemoPlan,
    processes: &mut Vec<Process>,
    logs: &Path,
) -> Result<Vec<EpisodeReport>, String> {
    let with_sim = plan.hardware == Hardware::Sim;
    supervisor.wait_ready(Duration::from_secs(60), with_sim, || alive(processes))?;
    if let Hardware::FakeFri { port } = plan.hardware {
        processes.push(start_fake_kuka(plan, port, logs).map_err(|e| e.to_string())?);
    }
    let handover = match &plan.policy_handover {
        None => String::new(),
        Some((script, after)) => format!(
            ", the policy handing over to the script `{script}` after {after} decisions (not the \
             paper's method)"
        ),
    };
    eprintln!(
        "proprio: all processes are up; {} episodes of `{}`{handover}",
        plan.episodes, task.name
    );
    let mut reports = Vec::with_capacity(plan.episodes);
    for i in 0..plan.episodes {
        let seed = plan.first_seed + i as u64;
        let start = if with_sim { Start::Reset } else { Start::AsIs };
        let report = supervisor.run_episode(seed, start, || alive(processes))?;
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

/// The summary lines the processes print when they stop.
#[derive(Default)]
pub(crate) struct Summaries {
    pub(crate) rt_loop: Vec<String>,
    pub(crate) bridge: Vec<String>,
    pub(crate) estimator: Vec<String>,
}

/// Stops the processes in reverse order; returns their summaries and who exited uncleanly.
pub(crate) fn stop_all(processes: &mut [Process]) -> (Summaries, Vec<String>) {
    let mut summaries = Summaries::default();
    let mut unclean = Vec::new();
    for process in processes.iter_mut().rev() {
        let (clean, log) = process.stop(Duration::from_secs(10));
        if !clean {
            unclean.push(process.name().to_string());
        }
        match process.name() {
            "proprio-rt-loop" => {
                summaries.rt_loop = lines_of(&log, "proprio-rt-loop: ", &[" p50 ", "cycles "])
            }
            "proprio-fri-bridge" => {
                summaries.bridge = lines_of(&log, "proprio-fri-bridge: ", &["stopped:", "STOPPED"])
            }
            "proprio-estimator" => {
                summaries.estimator = lines_of(&log, "proprio-estimator: ", &["beliefs "])
            }
            _ => {}
        }
    }
    (summaries, unclean)
}

fn lines_of(log: &str, prefix: &str, markers: &[&str]) -> Vec<String> {
    log.lines()
        .filter(|l| markers.iter().any(|m| l.contains(m)))
        .map(|l| l.trim_start_matches(prefix).to_string())
        .collect()
}
