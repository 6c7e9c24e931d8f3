//! `proprio-policy-host`: the policy process.

use std::process::ExitCode;

use policy_host::cli::host::HostCli;
use policy_host::episode::script::{HandoverPlan, ResolvedScript};
use policy_host::process::{HostParams, HostPorts, PolicyHost};

fn main() -> ExitCode {
    let parse = |args: &[String]| {
        HostCli::parse(&ipc::options::expand(
            args,
            &["system", "policy_host"],
            false,
        )?)
    };
    policy_host::cli::main_of("proprio-policy-host", parse, run)
}

fn run(cli: HostCli) -> Result<(), String> {
    ipc::signals::install_termination_handler().map_err(|e| format!("signal handler: {e}"))?;
    let task = model::Task::load(&cli.task).map_err(|e| e.to_string())?;
    let (policy, layout) =
        policy_host::process::load_for_task(&cli.policy, &task).map_err(|e| e.to_string())?;
    let ports = HostPorts::open(&cli.prefix).map_err(|e| e.to_string())?;
    eprintln!(
        "proprio-policy-host: task `{}`, policy {} ({} controllers), every {:.3} s, prefix `{}`",
        task.name,
        cli.policy.display(),
        policy.metadata().n_controllers,
        cli.period_ns as f64 / 1e9,
        cli.prefix
    );
    let handover = cli
        .handover
        .as_ref()
        .map(|(script, after_decisions)| {
            ResolvedScript::new(script, &task).map(|script| HandoverPlan {
                script,
                after_decisions: *after_decisions,
            })
        })
        .transpose()
        .map_err(|e| format!("--handover-script: {e}"))?;
    if let Some((script, after)) = &cli.handover {
        eprintln!(
            "proprio-policy-host: hands over to the script `{script}` after {after} decisions of \
             each episode (not the paper's method)"
        );
    }
    let params = HostParams {
        period_ns: cli.period_ns,
        max_choices: cli.max_choices,
        output_dir: cli.output_dir.clone(),
        epsilon: cli.epsilon,
        exploration_hold: cli.exploration_hold,
        switch_margin: cli.switch_margin,
        seed: cli.seed,
        handover,
    };
    let mut host = PolicyHost::new(policy, layout, ports, params);
    let _watchdog = ipc::systemd::announce_ready("proprio-policy-host", &host.heartbeat());
    host.run();
    eprintln!("proprio-policy-host: {}", host.finish());
    Ok(())
}
