//! `proprio-estimator`: the particle filter process.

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
    cli.check(&config)?;
    let task = model::Task::load(&cli.task).map_err(|e| e.to_string())?;
    if let Some(core) = config.cpu_core {
        pin(core)?;
    }
    warn_if_threads_share_cores(config.threads);
    let filter =
        estimator::ParticleFilter::new(&task, config.clone()).map_err(|e| e.to_string())?;
    let ports = EstimatorPorts::open(&cli.prefix).map_err(|e| e.to_string())?;
    eprintln!(
        "proprio-estimator: task `{}`, {} particles on {} thread(s), likelihood sigma {:.2} deg, \
         prefix `{}`",
        task.name,
        config.particles,
        config.threads,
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

/// More workers than the cores this process may run on (its affinity mask, for example the
/// unit's `CPUAffinity=`) only take turns; say so, and run anyway.
fn warn_if_threads_share_cores(threads: usize) {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if threads > cores {
        eprintln!(
            "proprio-estimator: warning: threads = {threads}, but this process may run on \
             {cores} core(s); the workers will share them (widen CPUAffinity= or lower threads)"
        );
    }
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
