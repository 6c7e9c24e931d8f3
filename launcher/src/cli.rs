//! The `proprio` command line.

use std::path::PathBuf;

use policy_host::cli::Flags;

use crate::bench::{BenchPlan, num_cores};
use crate::demo::{DemoPlan, Hardware};
use crate::doctor::Host;

/// Command-line help.
pub const USAGE: &str = "usage: proprio demo [options]
       proprio doctor [--root DIR] [--prefix NAME]
       proprio bench [--duration S] [--load N] [--rt-core N] [--output-dir DIR]

bench: the latency benchmark suite. Runs the stack over FRI (fake KUKA controller, bridge,
rt-loop, estimator, policy host) for S seconds [45] with rt-loop and the bridge pinned to core N
[the last] at SCHED_FIFO 80, N busy threads on the other cores [one per other core], and an
iceoryx2 probe pair; then cyclictest (Debian's rt-tests) on the same core at the same period
for as long. Writes .hgrm histograms, PNG percentile plots and report.md to DIR
[target/proprio-bench]. Options --particles [150] and --fri-port [30200] as for demo.

doctor: checks this host for a deployment (real-time kernel, core isolation, rtprio and memlock
limits, the proprio user, /dev/cpu_dma_latency, /dev/shm and iceoryx2's root, the installed
binaries, units and configuration under DIR [/], stale iceoryx2 shared memory under NAME
[proprio]) and says what is missing; exits 1 if anything is.

demo:

The main job: runs the whole system in simulation as separate processes over iceoryx2
(proprio-sim in real time, proprio-rt-loop, proprio-estimator, proprio-policy-host), plays
episodes of a task with a trained policy, prints each outcome, the success rate and rt-loop's
latency summary, and checks that no shared memory is left behind. Run it from the repository
root after `cargo build --release`.

options:
  --task FILE          task file [assets/tasks/peg-in-hole-guarded.toml: PEG-IN-HOLE with
                       guarded approaches; assets/tasks/peg-in-hole.toml is the paper's
                       straight controllers, with policy-host/models/peg-in-hole.onnx]
  --policy FILE        policy model [policy-host/models/peg-in-hole-guarded.onnx]
  --epsilon X          the policy's exploration, a random controller with probability X per
                       decision [0.1: how the shipped models are evaluated]
  --exploration-hold N keep each random controller for 1..=N decisions, drawn uniformly
                       (for the guarded task's controllers, which take several) [1]
  --switch-margin Q    keep the controller chosen before unless another's Q-value is higher
                       by Q (decisions saved) [0: the argmax]
  --handover-script STEPS
                       after --handover-after decisions of each episode, a script chooses
                       instead of the policy (proprio-policy-host --help; not the paper's
                       method, docs/decisions/0022-scripted-handover.md) [none]
  --handover-after N   the policy's decisions in each episode before the handover [60]
  --episodes N         episodes [3]
  --seed N             seed of the first episode; the others follow [10000000]
  --particles N        the estimator's particles [150: what keeps up beside rt-loop and the
                       simulator on a 2-core machine; the paper's 300 need more cores]
  --max-actions N      end each episode after N actions [the task's limit]
  --output-dir DIR     logs and latency histograms [target/proprio-demo]
  --hardware sim|fake-fri
                       the hardware role: the simulator over iceoryx2, or the FRI bridge
                       talking to a fake KUKA controller (with the simulated robot) over
                       loopback UDP; fake-fri runs one episode [sim]
  --fri-port N         the bridge's UDP port with fake-fri [30200]";

/// The main job's and the benchmark's task: PEG-IN-HOLE with guarded approaches, which never
/// push the hole part out of reach (docs/decisions/0012-guarded-approaches.md, "The default").
pub const DEFAULT_TASK: &str = "assets/tasks/peg-in-hole-guarded.toml";
/// The policy trained for [`DEFAULT_TASK`].
pub const DEFAULT_POLICY: &str = "policy-host/models/peg-in-hole-guarded.onnx";

/// What `proprio` was asked to do.
#[derive(Clone, Debug)]
pub enum Command {
    /// The main job.
    Demo(DemoPlan),
    /// Check the host.
    Doctor(Host),
    /// The latency benchmark suite.
    Bench(BenchPlan),
    /// One side of the benchmark's iceoryx2 probe (started by `proprio bench`).
    IpcProbe {
        /// Service prefix.
        prefix: String,
        /// How long to publish (s).
        seconds: f64,
        /// Core to pin to.
        core: usize,
        /// SCHED_FIFO priority.
        priority: i32,
    },
}

/// Parses `proprio`'s arguments (without the program name).
pub fn parse(args: &[String]) -> Result<Command, String> {
    match args.first().map(String::as_str) {
        Some("demo") => parse_demo(args).map(Command::Demo),
        Some("doctor") => parse_doctor(args).map(Command::Doctor),
        Some("bench") => parse_bench(args).map(Command::Bench),
        Some("ipc-probe") => parse_probe(args),
        Some("--help" | "-h") | None => Err(USAGE.to_string()),
        Some(other) => Err(format!("unknown command `{other}`\n\n{USAGE}")),
    }
}

fn parse_bench(args: &[String]) -> Result<BenchPlan, String> {
    let flags = Flags::parse(
        &args[1..],
        &[
            "--duration",
            "--load",
            "--rt-core",
            "--output-dir",
            "--particles",
            "--fri-port",
        ],
        USAGE,
    )?;
    let cores = num_cores();
    let plan = BenchPlan {
        duration_s: flags.get("--duration", 45)?,
        load_threads: flags.get("--load", cores.saturating_sub(1))?,
        rt_core: flags.get("--rt-core", cores - 1)?,
        task: PathBuf::from(DEFAULT_TASK),
        policy: PathBuf::from(DEFAULT_POLICY),
        particles: flags.get("--particles", 150)?,
        fri_port: flags.get("--fri-port", 30200)?,
        output_dir: flags.get("--output-dir", PathBuf::from("target/proprio-bench"))?,
        prefix: format!("bench{}", std::process::id()),
    };
    if plan.duration_s == 0 || plan.rt_core >= cores {
        return Err(format!(
            "--duration must be at least 1 s and --rt-core one of the {cores} cores"
        ));
    }
    Ok(plan)
}

fn parse_probe(args: &[String]) -> Result<Command, String> {
    let flags = Flags::parse(
        &args[1..],
        &["--prefix", "--seconds", "--core", "--priority"],
        USAGE,
    )?;
    Ok(Command::IpcProbe {
        prefix: flags.get("--prefix", "probe".to_string())?,
        seconds: flags.get("--seconds", 10.0)?,
        core: flags.get("--core", 0)?,
        priority: flags.get("--priority", 70)?,
    })
}

fn parse_doctor(args: &[String]) -> Result<Host, String> {
    let flags = Flags::parse(&args[1..], &["--root", "--prefix"], USAGE)?;
    Ok(Host {
        root: flags.get("--root", PathBuf::from("/"))?,
        prefix: flags.get("--prefix", shm_types::DEFAULT_PREFIX.to_string())?,
    })
}

fn parse_demo(args: &[String]) -> Result<DemoPlan, String> {
    let flags = Flags::parse(
        &args[1..],
        &[
            "--task",
            "--policy",
            "--epsilon",
            "--exploration-hold",
            "--switch-margin",
            "--handover-script",
            "--handover-after",
            "--episodes",
            "--seed",
            "--particles",
            "--max-actions",
            "--output-dir",
            "--hardware",
            "--fri-port",
        ],
        USAGE,
    )?;
    let plan = DemoPlan {
        task: flags.get("--task", PathBuf::from(DEFAULT_TASK))?,
        policy: flags.get("--policy", PathBuf::from(DEFAULT_POLICY))?,
        policy_epsilon: flags.get("--epsilon", policy_host::episode::chooser::SHIPPED_EPSILON)?,
        policy_exploration_hold: flags.get("--exploration-hold", 1)?,
        policy_switch_margin: flags.switch_margin()?,
        policy_handover: flags.handover()?,
        episodes: flags.get("--episodes", 3)?,
        first_seed: flags.get("--seed", policy_host::eval::EVAL_SEED_BASE)?,
        particles: flags.get("--particles", 150)?,
        max_actions: flags.optional("--max-actions")?,
        output_dir: flags.get("--output-dir", PathBuf::from("target/proprio-demo"))?,
        prefix: format!("demo{}", std::process::id()),
        hardware: match flags.get("--hardware", "sim".to_string())?.as_str() {
            "sim" => Hardware::Sim,
            "fake-fri" => Hardware::FakeFri {
                port: flags.get("--fri-port", 30200)?,
            },
            other => {
                return Err(format!(
                    "--hardware: expected sim or fake-fri, found `{other}`"
                ));
            }
        },
        rt_placement: None,
    };
    if matches!(plan.hardware, Hardware::FakeFri { .. }) && plan.episodes != 1 {
        return Err(
            "--hardware fake-fri runs one episode (a robot behind FRI is not reset): pass --episodes 1"
                .into(),
        );
    }
    if plan.episodes == 0 || plan.particles < 2 || plan.policy_exploration_hold == 0 {
        return Err(
            "--episodes and --exploration-hold must be at least 1, --particles at least 2".into(),
        );
    }
    Ok(plan)
}
