//! `proprio-train`: trains a policy for one task in lockstep simulation.

use std::process::ExitCode;

use policy_host::cli::train::TrainCli;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cli = match TrainCli::parse(&args) {
        Ok(cli) => cli,
        Err(message) => {
            eprintln!("{message}");
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("proprio-train: {message}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: TrainCli) -> Result<(), String> {
    let task = model::Task::load(&cli.task).map_err(|e| e.to_string())?;
    let mut plan = cli.plan;
    plan.name = cli.name.unwrap_or_else(|| task.name.clone());
    let (_, report) =
        policy_host::train::train(&task, &plan, &cli.out).map_err(|e| e.to_string())?;
    let text = policy_host::train::report_markdown(&cli.task, &plan, &report);
    let path = cli.out.join(format!("{}.training.md", plan.name));
    std::fs::write(&path, &text).map_err(|e| format!("{}: {e}", path.display()))?;
    println!("{text}");
    eprintln!(
        "proprio-train: wrote {} and {}",
        report.model.display(),
        path.display()
    );
    Ok(())
}
