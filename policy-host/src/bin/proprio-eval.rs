//! `proprio-eval`: the paper's comparison on fixed seeds, as a Markdown table.

use std::process::ExitCode;

use policy_host::cli::eval::EvalCli;
use policy_host::episode::Episode;
use policy_host::eval::{EvalPlan, TableContext, evaluate_with, markdown};
use policy_host::trace_csv::{Columns, ParticleTraceFile, TraceFile};

fn main() -> ExitCode {
    policy_host::cli::main_of("proprio-eval", EvalCli::parse, run)
}

fn run(cli: EvalCli) -> Result<(), String> {
    let mut task = model::Task::load(&cli.task).map_err(|e| e.to_string())?;
    task.encoder.sigma_deg *= cli.encoder_sigma_scale;
    let modes = estimator::EstimatorConfig::default().components;
    let columns = Columns {
        modes,
        controllers: modes * task.controllers.targets.len(),
    };
    let trace = cli
        .trace
        .as_deref()
        .map(|path| TraceFile::create(path, columns))
        .transpose()?;
    let particle_trace = cli
        .particle_trace
        .as_deref()
        .map(ParticleTraceFile::create)
        .transpose()?;
    let context = TableContext {
        task_file: &cli.task,
        task: &task,
        plan: &cli.plan,
        condition: condition(&task, &cli.plan),
    };
    let mut results = Vec::new();
    let mut table = String::new();
    for method in &cli.methods {
        let mut write_traces = |episode: &Episode| {
            let one = std::slice::from_ref(episode);
            if let Some(trace) = &trace {
                trace.append(&task, method.label(), one)?;
            }
            if let Some(particle_trace) = &particle_trace {
                particle_trace.append(method.label(), one)?;
            }
            Ok(())
        };
        let (result, _) = evaluate_with(&task, method, &cli.plan, &mut write_traces)
            .map_err(|e| e.to_string())?;
        results.push(result);
        table = markdown(&context, &results);
        if let Some(path) = &cli.out {
            std::fs::write(path, &table).map_err(|e| format!("{}: {e}", path.display()))?;
        }
    }
    println!("{table}");
    Ok(())
}

/// The table's line on what the filter assumes and what is simulated.
fn condition(task: &model::Task, plan: &EvalPlan) -> String {
    let sigma_deg = task.encoder.sigma_deg;
    let mut condition = match plan.measurement_sigma_deg {
        None => format!("encoder sigma {sigma_deg:.1} deg"),
        Some(measured) => {
            format!(
                "encoder sigma {sigma_deg:.1} deg assumed by the filter, {measured} deg simulated"
            )
        }
    };
    if !plan.truth.is_nominal() {
        condition = format!("{condition}; {}", plan.truth.describe());
    }
    condition
}
