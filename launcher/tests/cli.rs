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
