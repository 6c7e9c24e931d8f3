//! `proprio-fri-bridge`: the hardware process for a KUKA LBR iiwa over FRI.

use std::process::ExitCode;

use fri::bridge::{Bridge, BridgeConfig};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let args = ipc::options::expand(&args, &["system", "fri_bridge"], false);
    let config = match args.and_then(|args| BridgeConfig::from_args(&args)) {
        Ok(config) => config,
        Err(message) => {
            eprintln!("{message}");
            return ExitCode::from(2);
        }
    };
    match run(config) {
        Ok(code) => code,
        Err(message) => {
            eprintln!("proprio-fri-bridge: {message}");
            ExitCode::FAILURE
        }
    }
}

fn run(config: BridgeConfig) -> Result<ExitCode, String> {
    ipc::signals::install_termination_handler().map_err(|e| format!("signal handler: {e}"))?;
    let histogram = config.histogram.clone();
    let rt = config.rt;
    let mut bridge = Bridge::new(config).map_err(|e| e.to_string())?;
    ipc::rt_setup::apply(&ipc::rt_setup::RtRequest {
        process: "proprio-fri-bridge",
        lock_memory: rt.lock_memory,
        cpu_core: rt.cpu_core,
        fifo_priority: rt.fifo_priority,
        allow_non_rt: rt.allow_non_rt,
    })
    .map_err(|e| e.to_string())?;
    let _watchdog = ipc::systemd::announce_ready("proprio-fri-bridge", &bridge.heartbeat());
    let summary = bridge.run();
    if let Err(e) = bridge.write_histogram(&histogram) {
        eprintln!(
            "proprio-fri-bridge: cannot write {}: {e}",
            histogram.display()
        );
    }
    let [p50, p99, p999, _, max] = summary.latency_us;
    eprintln!(
        "proprio-fri-bridge: stopped: {:?}; {:?}; command success rate {:.4}; receive → reply p50 {p50:.1} µs, p99 {p99:.1} µs, p99.9 {p999:.1} µs, max {max:.1} µs",
        summary.counters,
        summary.session,
        summary.session.command_success_rate()
    );
    Ok(match summary.fault {
        Some(fault) => {
            eprintln!("proprio-fri-bridge: exiting with the fault: {fault}");
            ExitCode::FAILURE
        }
        None => ExitCode::SUCCESS,
    })
}
