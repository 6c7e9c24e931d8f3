//! `proprio-rt-loop`: the 200 Hz controller process.

use std::process::ExitCode;

use rt_loop::cli::Cli;
use rt_loop::process::{LoopParams, RtProcess};
use rt_loop::setup::{self, RtPorts, SetupError};
use rt_loop::wake::WakeParams;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // `[system]` gives the task and prefix; `--config` stays for the `[rt_loop]` table.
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
        Err(e) => {
            eprintln!("proprio-rt-loop: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: &Cli) -> Result<(), SetupError> {
    let report = |step: &str| eprintln!("proprio-rt-loop: setup: {step}");
    ipc::signals::install_termination_handler().map_err(SetupError::Signal)?;
    ipc::signals::install_dump_handler().map_err(SetupError::Signal)?;
    let mut config = setup::load_config(cli.config.as_deref())?;
    cli.apply(&mut config);
    report(&format!(
        "configuration {}",
        cli.config
            .as_ref()
            .map_or("(defaults)".to_string(), |p| p.display().to_string())
    ));
    let task = model::Task::load(&cli.task)?;
    report(&format!("task `{}` from {}", task.name, cli.task.display()));
    let cycle = setup::build_cycle(&task, &config)?;
    report(&format!(
        "robot `{}` ({} joints), {} controllers per mode, QP solver {:?}",
        cycle.robot().name,
        cycle.robot().dof(),
        cycle.grid().per_mode(),
        config.qp_solver
    ));
    let ports = RtPorts::open(&cli.prefix)?;
    report(&format!("iceoryx2 ports open under `{}`", cli.prefix));
    std::fs::create_dir_all(&config.output_dir).map_err(|e| {
        SetupError::Mismatch(format!("output_dir {}: {e}", config.output_dir.display()))
    })?;
    let period_ns = (task.physics.dt_s * 1e9).round() as u64;
    let params = LoopParams {
        wake: WakeParams {
            mode: config.wake,
            period_ns,
            margin_ns: config.poll_margin_us * 1000,
            window_ns: config.poll_window_us * 1000,
        },
        deadline_ns: config.deadline_us * 1000,
        health_every_cycles: config.health_every_cycles,
        max_cycles: cli.max_cycles,
        output_dir: config.output_dir.clone(),
    };
    // The dump writer thread starts before the real-time steps, so it stays SCHED_OTHER and
    // unpinned; pinning and SCHED_FIFO apply to this thread only.
    let mut process = RtProcess::new(cycle, ports, params);
    ipc::rt_setup::apply(&ipc::rt_setup::RtRequest {
        process: "proprio-rt-loop",
        lock_memory: config.lock_memory,
        cpu_core: config.cpu_core,
        fifo_priority: config.fifo_priority,
        allow_non_rt: cli.allow_non_rt,
    })?;
    report(&format!("running, wake {:?}", config.wake));
    let _watchdog = ipc::systemd::announce_ready("proprio-rt-loop", &process.heartbeat());
    process.run();
    process.write_histograms("exit");
    eprintln!("proprio-rt-loop: {}", process.summary());
    process.shutdown();
    Ok(())
}
