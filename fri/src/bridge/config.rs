//! The bridge process's configuration, from its command line.

use std::net::SocketAddr;
use std::path::PathBuf;

use crate::session::CommandMode;
use crate::wire::framing::Framing;

/// The FRI version of the robot controller, which fixes the framing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FriVersion {
    /// 1.11 to 1.16: bare protobuf; monitoring replies echo `commandedJointPosition`.
    V1,
    /// 2.5: bare protobuf.
    V2_5,
    /// 2.7: length + CRC-32 framing.
    V2_7,
}

impl FriVersion {
    /// The framing this version uses.
    pub fn framing(self) -> Framing {
        match self {
            Self::V1 | Self::V2_5 => Framing::Bare,
            Self::V2_7 => Framing::LengthCrc,
        }
    }
}

/// Everything the bridge needs to start.
#[derive(Clone, Debug, PartialEq)]
pub struct BridgeConfig {
    /// The task file: its robot model gives the limits and the mass matrix.
    pub task: PathBuf,
    /// Service name prefix.
    pub prefix: String,
    /// UDP address to bind; the robot controller sends here.
    pub bind: SocketAddr,
    /// FRI version, or `None` to detect the framing from the first datagram.
    pub version: Option<FriVersion>,
    /// What to command in COMMANDING_ACTIVE.
    pub mode: CommandMode,
    /// Consecutive misses after which commanding stops (libfranka uses 20).
    pub miss_limit: u32,
    /// How long to wait for rt-loop's command after publishing a state (µs); `None` takes half
    /// the send period, at most 2 ms.
    pub reply_budget_us: Option<u64>,
    /// A gap this long without any datagram counts as a miss while commanding (ms).
    pub receive_timeout_ms: u64,
    /// Margin inside the joint position limits (deg).
    pub limit_margin_deg: f64,
    /// Share of the effort limits a torque command may use.
    pub torque_share: f64,
    /// Stop after this many datagrams; run until SIGTERM if `None`.
    pub max_datagrams: Option<u64>,
    /// Where to write the receive → reply latency histogram.
    pub histogram: PathBuf,
    /// Real-time setup.
    pub rt: RtSettings,
}

/// The real-time setup, as for rt-loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RtSettings {
    /// `mlockall`.
    pub lock_memory: bool,
    /// Core to pin to.
    pub cpu_core: Option<usize>,
    /// SCHED_FIFO priority.
    pub fifo_priority: Option<i32>,
    /// Run on when the host refuses a step.
    pub allow_non_rt: bool,
}

impl BridgeConfig {
    /// Defaults for `task`.
    pub fn new(task: PathBuf) -> Self {
        Self {
            task,
            prefix: shm_types::DEFAULT_PREFIX.to_string(),
            bind: SocketAddr::from(([0, 0, 0, 0], 30200)),
            version: None,
            mode: CommandMode::JointPosition,
            miss_limit: 20,
            reply_budget_us: None,
            receive_timeout_ms: 100,
            limit_margin_deg: 1.0,
            torque_share: 0.5,
            max_datagrams: None,
            histogram: PathBuf::from("fri-bridge-receive-to-reply.hgrm"),
            rt: RtSettings {
                lock_memory: true,
                cpu_core: None,
                fifo_priority: Some(80),
                allow_non_rt: false,
            },
        }
    }

    /// Parses the command line (without the program name).
    pub fn from_args(args: &[String]) -> Result<Self, String> {
        let mut task = None;
        let mut config = Self::new(PathBuf::new());
        let mut rest = args.iter();
        while let Some(flag) = rest.next() {
            match flag.as_str() {
                "--help" | "-h" => return Err(USAGE.to_string()),
                "--allow-non-rt" => config.rt.allow_non_rt = true,
                "--no-mlock" => config.rt.lock_memory = false,
                _ => {
                    let value = rest
                        .next()
                        .ok_or_else(|| format!("{flag} needs a value\n\n{USAGE}"))?;
                    config.set(flag, value, &mut task)?;
                }
            }
        }
        config.task = task.ok_or_else(|| format!("--task is required\n\n{USAGE}"))?;
        shm_types::validate_prefix(&config.prefix).map_err(|e| format!("--prefix: {e}"))?;
        Ok(config)
    }

    fn set(&mut self, flag: &str, value: &str, task: &mut Option<PathBuf>) -> Result<(), String> {
        match flag {
            "--task" => *task = Some(PathBuf::from(value)),
            "--prefix" => self.prefix = value.to_string(),
            "--bind" => self.bind = parse(flag, value)?,
            "--version" => self.version = parse_version(value)?,
            "--mode" => self.mode = parse_mode(value)?,
            "--miss-limit" => self.miss_limit = parse_positive(flag, value)?,
            "--reply-budget-us" => self.reply_budget_us = Some(parse_positive(flag, value)?),
            "--receive-timeout-ms" => self.receive_timeout_ms = parse_positive(flag, value)?,
            "--limit-margin-deg" => self.limit_margin_deg = parse_fraction(flag, value, 10.0)?,
            "--torque-share" => self.torque_share = parse_fraction(flag, value, 1.0)?,
            "--datagrams" => self.max_datagrams = Some(parse_positive(flag, value)?),
            "--histogram" => self.histogram = PathBuf::from(value),
            "--cpu-core" => self.rt.cpu_core = Some(parse(flag, value)?),
            "--fifo-priority" => self.rt.fifo_priority = Some(parse(flag, value)?),
            _ => return Err(format!("unknown option {flag}\n\n{USAGE}")),
        }
        Ok(())
    }
}

/// Command-line help.
pub const USAGE: &str = "usage: proprio-fri-bridge --task FILE [options]

The hardware process for a KUKA LBR iiwa over FRI: publishes each monitoring message's joint
state over iceoryx2 and answers it with rt-loop's JointCommand (or a hold at the measured
position when none came in time).

options:
  --task FILE                 task file (TOML): its robot gives the limits, required
  --prefix NAME               service name prefix [proprio]
  --bind ADDR:PORT            UDP address the controller sends to [0.0.0.0:30200]
  --version 1|2.5|2.7|auto    FRI version; auto detects the framing [auto]
  --mode position|torque      JOINT_POSITION, or TORQUE (position + M(q) q̈_d) [position]
  --miss-limit N              stop commanding after N consecutive misses [20]
  --reply-budget-us N         wait at most N µs for rt-loop's command [half the send period, ≤ 2000]
  --receive-timeout-ms N      no datagram for N ms while commanding is a miss [100]
  --limit-margin-deg X        margin inside the joint limits [1]
  --torque-share X            share of the effort limits a torque may use [0.5]
  --datagrams N               stop after N datagrams [run until SIGINT/SIGTERM]
  --histogram FILE            receive → reply latency histogram [fri-bridge-receive-to-reply.hgrm]
  --cpu-core N                pin to core N
  --fifo-priority N           SCHED_FIFO priority [80]
  --no-mlock                  do not lock memory
  --allow-non-rt              run on when the host refuses a real-time step";

fn parse<T: std::str::FromStr>(flag: &str, value: &str) -> Result<T, String> {
    value
        .parse()
        .map_err(|_| format!("{flag}: `{value}` is not valid"))
}

fn parse_positive<T: std::str::FromStr + PartialOrd + Default>(
    flag: &str,
    value: &str,
) -> Result<T, String> {
    let number: T = parse(flag, value)?;
    if number > T::default() {
        Ok(number)
    } else {
        Err(format!("{flag}: expected a value > 0, found {value}"))
    }
}

fn parse_fraction(flag: &str, value: &str, max: f64) -> Result<f64, String> {
    let number: f64 = parse(flag, value)?;
    if number.is_finite() && (0.0..=max).contains(&number) {
        Ok(number)
    } else {
        Err(format!(
            "{flag}: expected a value in [0, {max}], found {value}"
        ))
    }
}

fn parse_version(value: &str) -> Result<Option<FriVersion>, String> {
    match value {
        "auto" => Ok(None),
        "1" | "1.x" => Ok(Some(FriVersion::V1)),
        "2.5" => Ok(Some(FriVersion::V2_5)),
        "2.7" => Ok(Some(FriVersion::V2_7)),
        _ => Err(format!(
            "--version: expected 1, 2.5, 2.7 or auto, found `{value}`"
        )),
    }
}

fn parse_mode(value: &str) -> Result<CommandMode, String> {
    match value {
        "position" => Ok(CommandMode::JointPosition),
        "torque" => Ok(CommandMode::Torque),
        _ => Err(format!(
            "--mode: expected position or torque, found `{value}`"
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
    fn parses_options() {
        let config = BridgeConfig::from_args(&args(&[
            "--task",
            "t.toml",
            "--bind",
            "127.0.0.1:30201",
            "--version",
            "2.7",
            "--mode",
            "torque",
            "--miss-limit",
            "5",
            "--allow-non-rt",
        ]))
        .unwrap();
        assert_eq!(config.bind, "127.0.0.1:30201".parse().unwrap());
        assert_eq!(config.version, Some(FriVersion::V2_7));
        assert_eq!(config.mode, CommandMode::Torque);
        assert_eq!(config.miss_limit, 5);
        assert!(config.rt.allow_non_rt);
    }

    #[test]
    fn refuses_bad_input_with_a_reason() {
        let cases = [
            (vec!["--mode", "position"], "--task is required"),
            (vec!["--task", "t", "--version", "3"], "1, 2.5, 2.7 or auto"),
            (vec!["--task", "t", "--bind", "localhost"], "not valid"),
            (vec!["--task", "t", "--miss-limit", "0"], "> 0"),
            (vec!["--task", "t", "--torque-share", "2"], "[0, 1]"),
            (vec!["--task", "t", "--bogus", "1"], "unknown option"),
        ];
        for (list, reason) in cases {
            let err = BridgeConfig::from_args(&args(&list)).unwrap_err();
            assert!(err.contains(reason), "{list:?}: {err}");
        }
    }
}
