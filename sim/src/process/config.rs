//! The simulator process's configuration, from its command line.

use std::path::PathBuf;

/// How the simulator advances time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pacing {
    /// One step per 5 ms period on absolute deadlines, like the robot: simulator-in-the-loop.
    RealTime,
    /// One step per command, as fast as commands come: tests and data generation.
    Lockstep,
}

/// Everything the simulator process needs to start.
#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    /// The task file.
    pub task: PathBuf,
    /// Service name prefix.
    pub prefix: String,
    /// Real time or lockstep.
    pub pacing: Pacing,
    /// Seed of the first episode (later episodes take the seed of their reset request).
    pub seed: u64,
    /// Stop after this many steps; run until SIGTERM if `None`.
    pub max_steps: Option<u64>,
    /// Overrides the task's encoder noise (deg).
    pub encoder_sigma_deg: Option<f64>,
    /// After this long without a fresh command the robot holds its last set-point at rest (ms).
    pub command_timeout_ms: f64,
    /// In lockstep, how long to wait for the command answering a state before stepping on (ms).
    pub lockstep_wait_ms: f64,
}

impl SimConfig {
    /// Defaults for `task`.
    pub fn new(task: PathBuf) -> Self {
        Self {
            task,
            prefix: shm_types::DEFAULT_PREFIX.to_string(),
            pacing: Pacing::RealTime,
            seed: 1,
            max_steps: None,
            encoder_sigma_deg: None,
            command_timeout_ms: 20.0,
            lockstep_wait_ms: 1000.0,
        }
    }

    /// Parses the command line (without the program name).
    pub fn from_args(args: &[String]) -> Result<Self, String> {
        let mut task = None;
        let mut config = Self::new(PathBuf::new());
        let mut rest = args.iter();
        while let Some(flag) = rest.next() {
            if flag == "--help" || flag == "-h" {
                return Err(USAGE.to_string());
            }
            let value = rest
                .next()
                .ok_or_else(|| format!("{flag} needs a value\n\n{USAGE}"))?;
            match flag.as_str() {
                "--task" => task = Some(PathBuf::from(value)),
                "--prefix" => config.prefix = value.clone(),
                "--pacing" => config.pacing = parse_pacing(value)?,
                "--seed" => config.seed = parse(flag, value)?,
                "--steps" => config.max_steps = Some(parse(flag, value)?),
                "--encoder-sigma-deg" => {
                    config.encoder_sigma_deg = Some(parse_non_negative(flag, value)?)
                }
                "--command-timeout-ms" => {
                    config.command_timeout_ms = parse_non_negative(flag, value)?
                }
                "--lockstep-wait-ms" => config.lockstep_wait_ms = parse_non_negative(flag, value)?,
                _ => return Err(format!("unknown option {flag}\n\n{USAGE}")),
            }
        }
        config.task = task.ok_or_else(|| format!("--task is required\n\n{USAGE}"))?;
        shm_types::validate_prefix(&config.prefix).map_err(|e| format!("--prefix: {e}"))?;
        Ok(config)
    }
}

/// Command-line help.
pub const USAGE: &str = "usage: proprio-sim --task FILE [options]

The simulated robot: publishes JointState and GroundTruth every step and applies JointCommands.

options:
  --task FILE                 task file (TOML), required
  --prefix NAME               service name prefix [proprio]
  --pacing realtime|lockstep  absolute 5 ms deadlines, or one step per command [realtime]
  --seed N                    seed of the first episode [1]
  --steps N                   stop after N steps [run until SIGINT/SIGTERM]
  --encoder-sigma-deg X       override the task's encoder noise (deg)
  --command-timeout-ms X      hold the last set-point at rest after X ms without a command [20]
  --lockstep-wait-ms X        in lockstep, step on after X ms without the answering command [1000]";

fn parse<T: std::str::FromStr>(flag: &str, value: &str) -> Result<T, String> {
    value
        .parse()
        .map_err(|_| format!("{flag}: `{value}` is not a valid number"))
}

fn parse_non_negative(flag: &str, value: &str) -> Result<f64, String> {
    let number: f64 = parse(flag, value)?;
    if number.is_finite() && number >= 0.0 {
        Ok(number)
    } else {
        Err(format!(
            "{flag}: expected a finite value >= 0, found {value}"
        ))
    }
}

fn parse_pacing(value: &str) -> Result<Pacing, String> {
    match value {
        "realtime" => Ok(Pacing::RealTime),
        "lockstep" => Ok(Pacing::Lockstep),
        _ => Err(format!(
            "--pacing: expected realtime or lockstep, found `{value}`"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn parses_every_option() {
        let config = SimConfig::from_args(&args(&[
            "--task",
            "t.toml",
            "--prefix",
            "lab2",
            "--pacing",
            "lockstep",
            "--seed",
            "42",
            "--steps",
            "100",
            "--encoder-sigma-deg",
            "2",
            "--command-timeout-ms",
            "10",
        ]))
        .unwrap();
        assert_eq!(config.task, PathBuf::from("t.toml"));
        assert_eq!(config.prefix, "lab2");
        assert_eq!(config.pacing, Pacing::Lockstep);
        assert_eq!((config.seed, config.max_steps), (42, Some(100)));
        assert_eq!(config.encoder_sigma_deg, Some(2.0));
        assert_eq!(config.command_timeout_ms, 10.0);
    }

    #[test]
    fn refuses_bad_input_with_a_reason() {
        let cases = [
            (vec!["--seed", "1"], "--task is required"),
            (
                vec!["--task", "t", "--pacing", "fast"],
                "realtime or lockstep",
            ),
            (vec!["--task", "t", "--seed", "x"], "not a valid number"),
            (vec!["--task", "t", "--encoder-sigma-deg", "-1"], ">= 0"),
            (vec!["--task", "t", "--prefix", "a/b"], "--prefix"),
            (vec!["--task", "t", "--bogus", "1"], "unknown option"),
            (vec!["--task"], "needs a value"),
        ];
        for (list, reason) in cases {
            let err = SimConfig::from_args(&args(&list)).unwrap_err();
            assert!(err.contains(reason), "{list:?}: {err}");
        }
    }
}
