//! `proprio-estimator`: the particle filter process.

use std::path::Path;
use std::process::ExitCode;

use estimator::EstimatorConfig;
use estimator::cli::Cli;
use estimator::process::{EstimatorPorts, EstimatorProcess, LoopParams};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // `[system]` gives the task and prefix; `--config` stays for the `[estimator]` table.
    let args = ipc::options::expand(&args, &["system"], true);
    let cli = match args.and_then(|args| Cli::parse(&args)) {
        Ok(cli) => cli,
        Err(message) => {
            eprintln!("{message}");
            return ExitCode::from(2);
        }
    };
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("proprio-estimator: {message}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: &Cli) -> Result<(), String> {
    ipc::signals::install_termination_handler().map_err(|e| format!("signal handler: {e}"))?;
    let mut config = match &cli.config {
        Some(path) => EstimatorConfig::load(path).map_err(|e| e.to_string())?,
        None => EstimatorConfig::default(),
    };
    cli.apply(&mut config);
    config
        .validate(Path::new("<command line>"))
        .map_err(|e| e.to_string())?;
    let task = model::Task::load(&cli.task).map_err(|e| e.to_string())?;
    if let Some(core) = config.cpu_core {
        pin(core)?;
    }
    let filter =
        estimator::ParticleFilter::new(&task, config.clone()).map_err(|e| e.to_string())?;
    let ports = EstimatorPorts::open(&cli.prefix).map_err(|e| e.to_string())?;
    eprintln!(
        "proprio-estimator: task `{}`, {} particles, likelihood sigma {:.2} deg, prefix `{}`",
        task.name,
        config.particles,
        task.encoder.sigma_deg * config.sigma_multiplier,
        cli.prefix
    );
    let params = LoopParams {
        max_catch_up: config.max_catch_up,
        max_steps: cli.max_steps,
        output_dir: config.output_dir.clone(),
    };
    let mut process = EstimatorProcess::new(filter, ports, params);
    let _watchdog = ipc::systemd::announce_ready("proprio-estimator", &process.heartbeat());
    process.run();
    eprintln!("proprio-estimator: {}", process.finish());
    Ok(())
}

fn pin(core: usize) -> Result<(), String> {
    let id = core_affinity::get_core_ids()
        .and_then(|ids| ids.into_iter().find(|c| c.id == core))
        .ok_or_else(|| format!("cpu_core {core} does not exist"))?;
    if core_affinity::set_for_current(id) {
        Ok(())
    } else {
        Err(format!("cannot pin to core {core}"))
    }
}
