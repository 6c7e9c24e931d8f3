//! `proprio-eval`: the paper's comparison on fixed seeds, as a Markdown table.

use std::process::ExitCode;

use policy_host::cli::eval::EvalCli;
use policy_host::eval::{TableContext, evaluate, markdown};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cli = match EvalCli::parse(&args) {
        Ok(cli) => cli,
        Err(message) => {
            eprintln!("{message}");
            return ExitCode::from(2);
        }
    };
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("proprio-eval: {message}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: &EvalCli) -> Result<(), String> {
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
