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
    match FakeController::new(config).and_then(|mut fake| fake.run()) {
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
