//! `proprio`'s command line: what the main job passes on, and what it refuses.

use launcher::cli::{Command, parse};

fn demo(extra: &[&str]) -> Result<launcher::demo::DemoPlan, String> {
    let all: Vec<String> = ["demo"]
        .iter()
        .chain(extra)
        .map(|s| s.to_string())
        .collect();
    match parse(&all)? {
        Command::Demo(plan) => Ok(plan),
        other => panic!("demo parsed as {other:?}"),
    }
}

#[test]
fn the_main_job_plays_the_guarded_task_with_its_policy_by_default() {
    let plan = demo(&[]).unwrap();
    assert_eq!(plan.task, std::path::Path::new(launcher::cli::DEFAULT_TASK));
    assert_eq!(
        plan.policy,
        std::path::Path::new(launcher::cli::DEFAULT_POLICY)
    );
    // The pair belongs together: the policy's metadata names the task it was trained for.
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let task = model::task::Task::load(&repo.join(&plan.task)).unwrap();
    let policy = policy_host::process::load_for_task(&repo.join(&plan.policy), &task);
    assert!(policy.is_ok(), "{:?}", policy.err());
}

#[test]
fn the_main_job_holds_exploration_only_when_asked() {
    let plain = demo(&[]).unwrap();
    assert_eq!(plain.policy_exploration_hold, 1);
    assert_eq!(plain.policy_epsilon, 0.1);
    let held = demo(&["--exploration-hold", "8"]).unwrap();
    assert_eq!(held.policy_exploration_hold, 8);
    for bad in ["0", "many"] {
        let e = demo(&["--exploration-hold", bad]).unwrap_err();
        assert!(e.contains("--exploration-hold"), "{bad}: {e}");
    }
}

#[test]
fn the_main_job_chooses_by_the_plain_argmax_unless_given_a_switch_margin() {
    assert_eq!(demo(&[]).unwrap().policy_switch_margin, 0.0);
    let sticky = demo(&["--switch-margin", "0.5"]).unwrap();
    assert_eq!(sticky.policy_switch_margin, 0.5);
    for bad in ["-1", "nan", "some"] {
        let e = demo(&["--switch-margin", bad]).unwrap_err();
        assert!(e.starts_with("--switch-margin"), "{bad}: {e}");
    }
}

#[test]
fn the_main_job_runs_the_papers_method_unless_given_a_handover() {
    assert_eq!(demo(&[]).unwrap().policy_handover, None);
    let plan = demo(&["--handover-script", "probe +x edge:5,insert:16"]).unwrap();
    let (script, after) = plan.policy_handover.expect("a handover");
    assert_eq!(
        (script.to_string().as_str(), after),
        ("probe +x edge:5,insert:16", 60)
    );
    let e = demo(&["--handover-after", "10"]).unwrap_err();
    assert!(e.contains("needs --handover-script"), "{e}");
}
