//! `proprio-train --start-from`: training continues from a shipped policy's own network, read
//! back from its ONNX file, and refuses a policy of another task.

use std::path::{Path, PathBuf};

use policy_host::features::BELIEF_LAYOUT;
use policy_host::network::QNetwork;
use policy_host::onnx::PolicyMetadata;
use policy_host::policy::{Policy, PolicyError, golden_path, load_network, read_golden};
use policy_host::train::{TrainingError, train};

mod common;

fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(path)
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("proprio-start-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A run on PEG-IN-HOLE from `start` with no episodes and no gradient steps.
fn run_without_steps(start: &Path, out: &Path) -> Result<QNetwork, TrainingError> {
    let (task_path, plan) = common::training_plan(
        &[
            "--task",
            repo("assets/tasks/peg-in-hole.toml").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--start-from",
            start.to_str().unwrap(),
            "--random-episodes",
            "0",
            "--greedy-episodes",
            "0",
            "--initial-steps",
            "0",
            "--final-steps",
            "0",
        ],
        "continued",
    );
    let task = model::Task::load(&task_path).unwrap();
    train(&task, &plan, out).map(|(network, _)| network)
}

#[test]
fn a_run_without_steps_exports_the_network_it_started_from() {
    let shipped = repo("policy-host/models/peg-in-hole.onnx");
    let out = temp_dir("same");
    let network = run_without_steps(&shipped, &out).expect("trains");

    let expected = PolicyMetadata {
        task: "peg-in-hole".into(),
        layout: BELIEF_LAYOUT.into(),
        n_joints: 7,
        n_components: 2,
        n_controllers: 20,
    };
    assert_eq!(network, load_network(&shipped, &expected).unwrap());

    // Under tract, the exported copy gives the shipped model's Q-values.
    let mut ours = Policy::load(&out.join("continued.onnx"), &expected).unwrap();
    let mut theirs = Policy::load(&shipped, &expected).unwrap();
    let golden = read_golden(&golden_path(&shipped)).unwrap();
    let (mut q_ours, mut q_theirs) = (vec![0.0; 20], vec![0.0; 20]);
    ours.q_values(&golden.input, &mut q_ours).unwrap();
    theirs.q_values(&golden.input, &mut q_theirs).unwrap();
    assert_eq!(q_ours, q_theirs);
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn a_policy_of_another_task_is_refused_and_no_model_is_written() {
    let out = temp_dir("other");
    let error = run_without_steps(&repo("policy-host/models/cube-on-table.onnx"), &out)
        .expect_err("refused");
    assert!(
        matches!(
            error,
            TrainingError::StartFrom(PolicyError::WrongTask { .. })
        ),
        "{error}"
    );
    assert!(error.to_string().contains("cube-on-table"), "{error}");
    assert!(!out.join("continued.onnx").exists());
    let _ = std::fs::remove_dir_all(out);
}
