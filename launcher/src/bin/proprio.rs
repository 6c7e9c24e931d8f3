//! `proprio`: the main job (`proprio demo`).

use std::process::ExitCode;

use launcher::cli::Command;
use launcher::demo::{self, DemoReport};
use launcher::doctor::{self, Host};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Err(e) = ipc::signals::install_termination_handler() {
        eprintln!("proprio: signal handler: {e}");
        return ExitCode::FAILURE;
    }
    let plan = match launcher::cli::parse(&args) {
        Ok(Command::Demo(plan)) => plan,
        Ok(Command::Doctor(host)) => return doctor(&host),
        Ok(Command::Bench(plan)) => return bench(&plan),
        Ok(Command::IpcProbe {
            prefix,
            seconds,
            core,
            priority,
        }) => return probe(&prefix, seconds, core, priority),
        Err(message) => {
            eprintln!("{message}");
            return ExitCode::from(2);
        }
    };
    match demo::run(&plan) {
        Ok(report) => {
            print_report(&report);
            if report.unclean_exits.is_empty() && report.stale.is_empty() {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            }
        }
        Err(message) => {
            eprintln!("proprio: {message}");
            ExitCode::FAILURE
        }
    }
}

fn print_report(report: &DemoReport) {
    let n = report.episodes.len();
    println!(
        "success rate: {}/{n} ({:.0}%)",
        report.successes(),
        100.0 * report.successes() as f64 / n.max(1) as f64
    );
    println!("rt-loop latency:");
    for line in &report.rt_loop_summary {
        println!("  {line}");
    }
    println!(
        "estimator (200 records a second, a belief for each but those caught up through or dropped):"
    );
    for line in &report.estimator_summary {
        println!("  {line}");
    }
    if !report.bridge_summary.is_empty() {
        println!("FRI bridge:");
        for line in &report.bridge_summary {
            println!("  {line}");
        }
    }
    match (report.unclean_exits.is_empty(), report.stale.is_empty()) {
        (true, true) => println!("all processes exited cleanly; no shared memory left behind"),
        _ => {
            for name in &report.unclean_exits {
                println!("did not exit cleanly: {name}");
            }
            for name in &report.stale {
                println!("left behind: {name}");
            }
        }
    }
}

fn doctor(host: &Host) -> ExitCode {
    let (text, missing) = doctor::report(&doctor::examine(host));
    print!("{text}");
    if missing {
        println!("proprio doctor: something is missing (see MISSING above)");
        ExitCode::FAILURE
    } else {
        println!("proprio doctor: this host has what proprio needs");
        ExitCode::SUCCESS
    }
}

fn bench(plan: &launcher::bench::BenchPlan) -> ExitCode {
    match launcher::bench::run(plan) {
        Ok(report) => {
            match std::fs::read_to_string(&report) {
                Ok(text) => print!("{text}"),
                Err(e) => eprintln!("proprio bench: {}: {e}", report.display()),
            }
            println!(
                "\nreport, histograms and plots in {}",
                plan.output_dir.display()
            );
            ExitCode::SUCCESS
        }
        Err(message) => {
            eprintln!("proprio bench: {message}");
            ExitCode::FAILURE
        }
    }
}

fn probe(prefix: &str, seconds: f64, core: usize, priority: i32) -> ExitCode {
    match launcher::bench::probe::publish(prefix, seconds, core, priority) {
        Ok(sent) => {
            eprintln!("proprio ipc-probe: sent {sent} states");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("proprio ipc-probe: {e}");
            ExitCode::FAILURE
        }
    }
}
