//! `proprio-train`: trains a policy for one task in lockstep simulation.

use std::process::ExitCode;

use policy_host::cli::train::TrainCli;

fn main() -> ExitCode {
    policy_host::cli::main_of("proprio-train", TrainCli::parse, run)
}

fn run(cli: TrainCli) -> Result<(), String> {
    let mut task = model::Task::load(&cli.task).map_err(|e| e.to_string())?;
    task.encoder.sigma_deg *= cli.encoder_sigma_scale;
    let mut plan = cli.plan;
    plan.name = cli.name.unwrap_or_else(|| task.name.clone());
    let (_, report) =
        policy_host::train::train(&task, &plan, &cli.out).map_err(|e| e.to_string())?;
    let text = policy_host::train::report_markdown(&cli.task, &task, &plan, &report);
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
