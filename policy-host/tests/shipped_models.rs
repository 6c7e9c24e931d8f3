//! Every shipped belief policy loads for its task file as `proprio-policy-host` loads it: the
//! metadata matches the task's name, layout and controller count, and tract reproduces the
//! golden output shipped beside it.

use std::path::PathBuf;

use model::task::Task;
use policy_host::process::load_for_task;

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(path)
}

#[test]
fn every_shipped_belief_policy_loads_for_its_task() {
    let mut loaded = Vec::new();
    for entry in std::fs::read_dir(repo("policy-host/models")).unwrap() {
        let path = entry.unwrap().path();
        let Some(name) = path.file_stem().and_then(|s| s.to_str()) else {
            continue;
        };
        // The DQN+MLE baselines see the true state: they load only in the evaluation.
        if path.extension().is_none_or(|e| e != "onnx") || name.ends_with("-mle") {
            continue;
        }
        // A variant trained under other conditions is NAME.CONDITION.onnx (the cube network
        // for 2σ_nom: cube-on-table.2sigma.onnx), for the task file NAME.toml.
        let task_name = name.split('.').next().unwrap_or(name);
        let task = Task::load(&repo(&format!("assets/tasks/{task_name}.toml")))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        load_for_task(&path, &task).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        loaded.push(name.to_string());
    }
    loaded.sort();
    assert_eq!(
        loaded,
        [
            "cube-on-table",
            "cube-on-table.2sigma",
            "peg-in-hole",
            "peg-in-hole-guarded"
        ],
        "the shipped belief policies"
    );
}

#[test]
fn a_policy_trained_with_straight_controllers_is_refused_with_guarded_ones() {
    let guarded = Task::load(&repo("assets/tasks/peg-in-hole-guarded.toml")).unwrap();
    let error = load_for_task(&repo("policy-host/models/peg-in-hole.onnx"), &guarded)
        .err()
        .expect("another task's policy");
    let message = error.to_string();
    assert!(
        message.contains("for task `peg-in-hole`")
            && message.contains("expected task `peg-in-hole-guarded`"),
        "{message}"
    );
}
