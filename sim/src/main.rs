//! `proprio-sim`: the simulated robot, in place of the hardware process.

use std::process::ExitCode;

use sim::process::{SimConfig, Simulator};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let args = ipc::options::expand(&args, &["system", "sim"], false);
    let config = match args.and_then(|args| SimConfig::from_args(&args)) {
        Ok(config) => config,
        Err(message) => {
            eprintln!("{message}");
            return ExitCode::from(2);
        }
    };
    let run = |mut sim: Simulator| {
        let _watchdog = ipc::systemd::announce_ready("proprio-sim", &sim.heartbeat());
        sim.run()
    };
    match Simulator::new(config).and_then(run) {
        Ok(counters) => {
            eprintln!("proprio-sim: stopped: {counters:?}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("proprio-sim: {e}");
            ExitCode::FAILURE
        }
    }
}
