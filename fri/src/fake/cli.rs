//! The fake controller's command line.

use std::net::SocketAddr;
use std::path::PathBuf;

use super::config::FakeConfig;
use crate::bridge::FriVersion;
use crate::messages::{ClientCommandMode, Quality};

/// Command-line help.
pub const USAGE: &str = "usage: proprio-fake-kuka --task FILE [options]

A fake KUKA controller on loopback: runs one FRI session against the client (the bridge),
moving the task's simulated robot, and prints what it saw of the client.

options:
  --task FILE                  task file (TOML): the simulated robot and scene, required
  --client ADDR:PORT           the bridge's address [127.0.0.1:30200]
  --bind ADDR:PORT             own address [127.0.0.1:0]
  --version 1|2.5|2.7          protocol version [2.7]
  --mode position|torque       command mode of the robot application [position]
  --period-ms N                send period, 1 to 10 [5]
  --multiplier N               receive multiplier [1]
  --active N|forever           messages in COMMANDING_ACTIVE [400]
  --seed N                     world and encoder-noise seed [1]
  --encoder-sigma-deg X        encoder noise [the task's]
  --ground-truth-prefix NAME   publish GroundTruth over iceoryx2 under NAME
  --max-missing N              abort commanding after N messages without an on-time reply [30]
  --drop-every N               drop every N-th message
  --drop-burst AT:LEN          drop LEN messages from message AT
  --delay-every N:MS           hold every N-th message back by MS ms
  --duplicate-every N          send every N-th message twice
  --reorder-every N            swap every N-th message with the next
  --corrupt-every N            flip a byte in every N-th message
  --truncate-every N           cut every N-th message short
  --quality-drop AT:LEN:Q      report quality Q (poor|fair) for LEN messages from AT
  --safety-stop-at AT          a safety stop at message AT
  --cpu-core N                 pin to core N
  --fifo-priority N            SCHED_FIFO priority N (warns and runs on where refused)";

/// Parses the command line (without the program name).
pub fn parse_args(args: &[String]) -> Result<FakeConfig, String> {
    let mut config = FakeConfig::new(PathBuf::new(), SocketAddr::from(([127, 0, 0, 1], 30200)));
    let mut task = None;
    let mut rest = args.iter();
    while let Some(flag) = rest.next() {
        if flag == "--help" || flag == "-h" {
            return Err(USAGE.to_string());
        }
        let value = rest
            .next()
            .ok_or_else(|| format!("{flag} needs a value\n\n{USAGE}"))?;
        if flag == "--task" {
            task = Some(PathBuf::from(value));
        } else {
            set(&mut config, flag, value)?;
        }
    }
    config.task = task.ok_or_else(|| format!("--task is required\n\n{USAGE}"))?;
    config.validate()?;
    Ok(config)
}

fn set(config: &mut FakeConfig, flag: &str, value: &str) -> Result<(), String> {
    let f = &mut config.faults;
    match flag {
        "--client" => config.client = parse(flag, value)?,
        "--bind" => config.bind = parse(flag, value)?,
        "--version" => config.version = parse_version(value)?,
        "--mode" => config.mode = parse_mode(value)?,
        "--period-ms" => config.send_period_ms = parse(flag, value)?,
        "--multiplier" => config.receive_multiplier = parse(flag, value)?,
        "--active" if value == "forever" => config.script.commanding_active = None,
        "--active" => config.script.commanding_active = Some(parse(flag, value)?),
        "--seed" => config.seed = parse(flag, value)?,
        "--encoder-sigma-deg" => config.encoder_sigma_deg = Some(parse(flag, value)?),
        "--ground-truth-prefix" => config.ground_truth_prefix = Some(value.to_string()),
        "--max-missing" => config.supervision.max_missing_replies = parse(flag, value)?,
        "--drop-every" => f.drop_every = Some(parse(flag, value)?),
        "--drop-burst" => f.drop_burst = Some(pair(flag, value)?),
        "--delay-every" => f.delay_every = Some(pair(flag, value)?),
        "--duplicate-every" => f.duplicate_every = Some(parse(flag, value)?),
        "--reorder-every" => f.reorder_every = Some(parse(flag, value)?),
        "--corrupt-every" => f.corrupt_every = Some(parse(flag, value)?),
        "--truncate-every" => f.truncate_every = Some(parse(flag, value)?),
        "--quality-drop" => f.quality_drop = Some(quality_drop(value)?),
        "--safety-stop-at" => f.safety_stop_at = Some(parse(flag, value)?),
        "--cpu-core" => config.cpu_core = Some(parse(flag, value)?),
        "--fifo-priority" => config.fifo_priority = Some(parse(flag, value)?),
        _ => return Err(format!("unknown option {flag}\n\n{USAGE}")),
    }
    Ok(())
}

fn parse<T: std::str::FromStr>(flag: &str, value: &str) -> Result<T, String> {
    value
        .parse()
        .map_err(|_| format!("{flag}: `{value}` is not valid"))
}

fn pair(flag: &str, value: &str) -> Result<(u64, u64), String> {
    let (a, b) = value
        .split_once(':')
        .ok_or_else(|| format!("{flag}: expected A:B, found `{value}`"))?;
    Ok((parse(flag, a)?, parse(flag, b)?))
}

fn quality_drop(value: &str) -> Result<(u64, u64, Quality), String> {
    let parts: Vec<&str> = value.split(':').collect();
    let [at, len, quality] = parts[..] else {
        return Err(format!(
            "--quality-drop: expected AT:LEN:Q, found `{value}`"
        ));
    };
    let quality = match quality {
        "poor" => Quality::Poor,
        "fair" => Quality::Fair,
        _ => {
            return Err(format!(
                "--quality-drop: quality poor or fair, found `{quality}`"
            ));
        }
    };
    Ok((
        parse("--quality-drop", at)?,
        parse("--quality-drop", len)?,
        quality,
    ))
}

fn parse_version(value: &str) -> Result<FriVersion, String> {
    match value {
        "1" | "1.x" => Ok(FriVersion::V1),
        "2.5" => Ok(FriVersion::V2_5),
        "2.7" => Ok(FriVersion::V2_7),
        _ => Err(format!(
            "--version: expected 1, 2.5 or 2.7, found `{value}`"
        )),
    }
}

fn parse_mode(value: &str) -> Result<ClientCommandMode, String> {
    match value {
        "position" => Ok(ClientCommandMode::JointPosition),
        "torque" => Ok(ClientCommandMode::Torque),
        _ => Err(format!(
            "--mode: expected position or torque, found `{value}`"
        )),
    }
}
