//! `proprio-fake-kuka`: a fake KUKA controller speaking FRI over loopback UDP.

use std::process::ExitCode;

use fri::fake::{FakeController, parse_args};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let config = match parse_args(&args) {
        Ok(config) => config,
        Err(message) => {
            eprintln!("{message}");
            return ExitCode::from(2);
        }
    };
    if let Err(e) = ipc::signals::install_termination_handler() {
        eprintln!("proprio-fake-kuka: signal handler: {e}");
        return ExitCode::FAILURE;
    }
    let rt = ipc::rt_setup::RtRequest {
        process: "proprio-fake-kuka",
        lock_memory: false,
        cpu_core: config.cpu_core,
        fifo_priority: config.fifo_priority,
        allow_non_rt: true,
    };
    let run = |mut fake: FakeController| {
        if rt.cpu_core.is_some() || rt.fifo_priority.is_some() {
            let _ = ipc::rt_setup::apply(&rt);
        }
        fake.run()
    };
    match FakeController::new(config).and_then(run) {
        Ok(report) => {
            eprintln!("proprio-fake-kuka: session ended: {report:?}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("proprio-fake-kuka: {e}");
            ExitCode::FAILURE
        }
    }
}
