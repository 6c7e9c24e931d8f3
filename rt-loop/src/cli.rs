//! rt-loop's command line.

use std::path::PathBuf;

use crate::config::{QpBackend, RtConfig, WakeMode};

/// What the command line says.
#[derive(Clone, Debug, PartialEq)]
pub struct Cli {
    /// The task file.
    pub task: PathBuf,
    /// The configuration file (its `[rt_loop]` table).
    pub config: Option<PathBuf>,
    /// Service prefix.
    pub prefix: String,
    /// Run even where the host refuses a real-time step.
    pub allow_non_rt: bool,
    /// Stop after this many cycles.
    pub max_cycles: Option<u64>,
    /// Overrides of the configuration.
    pub output_dir: Option<PathBuf>,
    /// Wake mode override.
    pub wake: Option<WakeMode>,
    /// QP solver override.
    pub qp_solver: Option<QpBackend>,
    /// Skip SCHED_FIFO and pinning entirely (tests on shared machines).
    pub no_rt_scheduling: bool,
}

/// Command-line help.
pub const USAGE: &str = "usage: proprio-rt-loop --task FILE [options]

The 200 Hz controller: answers every JointState with a JointCommand from the active motion
controller, and hands the estimator each state with the command applied.

options:
  --task FILE             task file (TOML), required
  --config FILE           configuration file; its [rt_loop] table is read
  --prefix NAME           service name prefix [proprio]
  --allow-non-rt          run (with loud warnings) where mlockall, pinning or SCHED_FIFO is refused
  --no-rt-scheduling      do not request pinning or SCHED_FIFO at all (implies --allow-non-rt)
  --wake event|poll       override rt_loop.wake
  --qp active-set|clarabel  override rt_loop.qp_solver
  --output-dir DIR        override rt_loop.output_dir (histograms, fault dumps)
  --cycles N              stop after N cycles [run until SIGINT/SIGTERM]

signals: SIGTERM/SIGINT stop cleanly and write the histograms; SIGUSR1 writes them now.";

impl Cli {
    /// Parses the arguments (without the program name).
    pub fn parse(args: &[String]) -> Result<Self, String> {
        let mut cli = Self {
            task: PathBuf::new(),
            config: None,
            prefix: shm_types::DEFAULT_PREFIX.to_string(),
            allow_non_rt: false,
            max_cycles: None,
            output_dir: None,
            wake: None,
            qp_solver: None,
            no_rt_scheduling: false,
        };
        let mut task = None;
        let mut rest = args.iter();
        while let Some(flag) = rest.next() {
            match flag.as_str() {
                "--help" | "-h" => return Err(USAGE.to_string()),
                "--allow-non-rt" => cli.allow_non_rt = true,
                "--no-rt-scheduling" => {
                    cli.no_rt_scheduling = true;
                    cli.allow_non_rt = true;
                }
                _ => {
                    let value = rest
                        .next()
                        .ok_or_else(|| format!("{flag} needs a value\n\n{USAGE}"))?;
                    cli.set(flag, value, &mut task)?;
                }
            }
        }
        cli.task = task.ok_or_else(|| format!("--task is required\n\n{USAGE}"))?;
        shm_types::validate_prefix(&cli.prefix).map_err(|e| format!("--prefix: {e}"))?;
        Ok(cli)
    }

    fn set(&mut self, flag: &str, value: &str, task: &mut Option<PathBuf>) -> Result<(), String> {
        match flag {
            "--task" => *task = Some(PathBuf::from(value)),
            "--config" => self.config = Some(PathBuf::from(value)),
            "--prefix" => self.prefix = value.to_string(),
            "--output-dir" => self.output_dir = Some(PathBuf::from(value)),
            "--cycles" => {
                self.max_cycles = Some(
                    value
                        .parse()
                        .map_err(|_| format!("--cycles: `{value}` is not a count"))?,
                )
            }
            "--wake" => {
                self.wake = Some(match value {
                    "event" => WakeMode::Event,
                    "poll" => WakeMode::Poll,
                    _ => return Err(format!("--wake: expected event or poll, found `{value}`")),
                })
            }
            "--qp" => {
                self.qp_solver = Some(match value {
                    "active-set" => QpBackend::ActiveSet,
                    "clarabel" => QpBackend::Clarabel,
                    _ => {
                        return Err(format!(
                            "--qp: expected active-set or clarabel, found `{value}`"
                        ));
                    }
                })
            }
            _ => return Err(format!("unknown option {flag}\n\n{USAGE}")),
        }
        Ok(())
    }

    /// Applies the overrides to `config`.
    pub fn apply(&self, config: &mut RtConfig) {
        if let Some(dir) = &self.output_dir {
            config.output_dir = dir.clone();
        }
        if let Some(wake) = self.wake {
            config.wake = wake;
        }
        if let Some(qp) = self.qp_solver {
            config.qp_solver = qp;
        }
        if self.no_rt_scheduling {
            config.cpu_core = None;
            config.fifo_priority = None;
        }
    }
}
