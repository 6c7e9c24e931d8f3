//! The `proprio` command line.

use std::path::PathBuf;

use policy_host::cli::Flags;

use crate::demo::DemoPlan;

/// Command-line help.
pub const USAGE: &str = "usage: proprio demo [options]

The main job: runs the whole system in simulation as separate processes over iceoryx2
(proprio-sim in real time, proprio-rt-loop, proprio-estimator, proprio-policy-host), plays
episodes of a task with a trained policy, prints each outcome, the success rate and rt-loop's
latency summary, and checks that no shared memory is left behind. Run it from the repository
root after `cargo build --release`.

options:
  --task FILE          task file [assets/tasks/peg-in-hole.toml]
  --policy FILE        policy model [policy-host/models/peg-in-hole.onnx]
  --episodes N         episodes [3]
  --seed N             seed of the first episode; the others follow [10000000]
  --particles N        the estimator's particles [150: what keeps up beside rt-loop and the
                       simulator on a 2-core machine; the paper's 300 need more cores]
  --max-actions N      end each episode after N actions [the task's limit]
  --output-dir DIR     logs and latency histograms [target/proprio-demo]";

/// Parses `proprio`'s arguments (without the program name).
pub fn parse(args: &[String]) -> Result<DemoPlan, String> {
    match args.first().map(String::as_str) {
        Some("demo") => {}
        Some("--help" | "-h") | None => return Err(USAGE.to_string()),
        Some(other) => return Err(format!("unknown command `{other}`\n\n{USAGE}")),
    }
    let flags = Flags::parse(
        &args[1..],
        &[
            "--task",
            "--policy",
            "--episodes",
            "--seed",
            "--particles",
            "--max-actions",
            "--output-dir",
        ],
        USAGE,
    )?;
    let plan = DemoPlan {
        task: flags.get("--task", PathBuf::from("assets/tasks/peg-in-hole.toml"))?,
        policy: flags.get(
            "--policy",
            PathBuf::from("policy-host/models/peg-in-hole.onnx"),
        )?,
        episodes: flags.get("--episodes", 3)?,
        first_seed: flags.get("--seed", policy_host::eval::EVAL_SEED_BASE)?,
        particles: flags.get("--particles", 150)?,
        max_actions: flags.optional("--max-actions")?,
        output_dir: flags.get("--output-dir", PathBuf::from("target/proprio-demo"))?,
        prefix: format!("demo{}", std::process::id()),
    };
    if plan.episodes == 0 || plan.particles < 2 {
        return Err("--episodes must be at least 1 and --particles at least 2".into());
    }
    Ok(plan)
}
