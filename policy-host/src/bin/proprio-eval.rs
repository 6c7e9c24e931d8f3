//! `proprio-eval`: the paper's comparison on fixed seeds, as a Markdown table.

use std::process::ExitCode;

use policy_host::cli::eval::EvalCli;
use policy_host::eval::{TableContext, evaluate, markdown};

fn main() -> ExitCode {
    policy_host::cli::main_of("proprio-eval", EvalCli::parse, run)
}

fn run(cli: EvalCli) -> Result<(), String> {
    let mut task = model::Task::load(&cli.task).map_err(|e| e.to_string())?;
    task.encoder.sigma_deg *= cli.encoder_sigma_scale;
    let mut results = Vec::new();
    for method in &cli.methods {
        results.push(evaluate(&task, method, &cli.plan).map_err(|e| e.to_string())?);
    }
    let context = TableContext {
        task_file: &cli.task,
        task: &task,
        plan: &cli.plan,
        condition: format!("encoder sigma {:.1} deg", task.encoder.sigma_deg),
    };
    let table = markdown(&context, &results);
    println!("{table}");
    if let Some(path) = &cli.out {
        std::fs::write(path, &table).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}
