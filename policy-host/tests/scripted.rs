//! The scripted sequence through the evaluation harness: every decision takes the script's
//! step at the heaviest mode of the belief it was made on, and the table names the script.

mod common;

use std::path::{Path, PathBuf};

use model::task::Task;
use policy_host::eval::{EvalPlan, Method, MethodResult, TableContext, evaluate, markdown};

const TARGETS_PER_MODE: usize = 10;

/// The guarded task without its crossing hold: with it (decision 0021) a decision taken while
/// a move is still coming down records the held controller, not the script's step, and these
/// tests are about the script.
fn guarded_peg() -> (PathBuf, Task) {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/tasks/peg-in-hole-guarded.toml");
    let mut task = Task::load(&path).expect("shipped task");
    task.episode.max_actions = 12;
    task.controllers
        .transit
        .as_mut()
        .expect("the guarded task has a transit")
        .hold_s = 0.0;
    (path, task)
}

fn plan() -> EvalPlan {
    common::small_plan(1, 1)
}

/// The evaluation table of `result` alone.
fn table_of(path: &Path, task: &Task, plan: &EvalPlan, result: MethodResult) -> String {
    let context = TableContext {
        task_file: path,
        task,
        plan,
        condition: "test".to_string(),
    };
    markdown(&context, &[result])
}

/// The component with the largest heft in an observation of `components` blocks.
fn heaviest(observation: &[f32], components: usize) -> usize {
    let block = observation.len() / components;
    (0..components).fold(0, |best, c| {
        if observation[c * block] > observation[best * block] {
            c
        } else {
            best
        }
    })
}

#[test]
fn each_decision_follows_the_script_at_the_heaviest_mode() {
    let (path, task) = guarded_peg();
    let script = "probe +y edge:3,insert:2".parse().unwrap();
    let method = Method::Scripted { script };
    let plan = plan();
    let (result, episodes) = evaluate(&task, &method, &plan).unwrap();
    let episode = &episodes[0];
    assert!(episode.actions.len() >= 10, "{:?}", episode.outcome);
    // "probe +y edge" is the 8th target of the task, "insert" the 2nd.
    let steps = [7, 7, 7, 1, 1];
    let components = 2;
    for (k, &action) in episode.actions.iter().enumerate() {
        let action = action as usize;
        assert_eq!(
            action % TARGETS_PER_MODE,
            steps[k % steps.len()],
            "decision {k}"
        );
        let mode = heaviest(&episode.observations[k], components);
        assert_eq!(action / TARGETS_PER_MODE, mode, "decision {k}");
    }
    assert_eq!(result.label, "scripted sequence");
    let table = table_of(&path, &task, &plan, result);
    assert!(
        table.contains("script `probe +y edge:3,insert:2`"),
        "{table}"
    );
}

fn shipped_policy() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/peg-in-hole-guarded.onnx")
}

#[test]
fn a_handover_plays_the_policys_episode_then_the_script_at_the_heaviest_mode() {
    let (path, task) = guarded_peg();
    let mut plan = plan();
    plan.epsilon = 0.5;
    let alone = Method::Proposed {
        policy: shipped_policy(),
    };
    let (_, alone) = evaluate(&task, &alone, &plan).unwrap();
    let after = 5;
    let handover = Method::ProposedThenScript {
        policy: shipped_policy(),
        script: "insert:2,probe -x edge:1".parse().unwrap(),
        after_decisions: after as u32,
    };
    let (result, episodes) = evaluate(&task, &handover, &plan).unwrap();
    let (alone, episode) = (&alone[0], &episodes[0]);
    assert!(episode.actions.len() >= 10, "{:?}", episode.outcome);
    assert_eq!(
        episode.actions[..after],
        alone.actions[..after],
        "the policy's own choices, exploration included, up to the handover"
    );
    assert!(
        episode.trace[..after]
            .iter()
            .all(|t| !t.q_values.is_empty()),
        "the policy's Q-values are traced before the handover"
    );
    // "insert" is the 2nd target of the task, "probe -x edge" the 6th.
    let steps = [1, 1, 5];
    for (k, &action) in episode.actions.iter().enumerate().skip(after) {
        let action = action as usize;
        assert_eq!(
            action % TARGETS_PER_MODE,
            steps[(k - after) % 3],
            "decision {k}"
        );
        let mode = heaviest(&episode.observations[k], 2);
        assert_eq!(action / TARGETS_PER_MODE, mode, "decision {k}");
        assert!(episode.trace[k].q_values.is_empty(), "decision {k}");
    }
    assert_eq!(result.label, "proposed then script");
    let table = table_of(&path, &task, &plan, result);
    assert!(
        table.contains(
            "`peg-in-hole-guarded.onnx` for 5 decisions, then script `insert:2,probe -x edge:1`"
        ),
        "{table}"
    );
}

#[test]
fn a_script_naming_no_target_of_the_task_is_refused_before_any_episode() {
    let (_, task) = guarded_peg();
    let script = "insert:2,probe +z edge:3".parse().unwrap();
    let error = evaluate(&task, &Method::Scripted { script }, &plan()).unwrap_err();
    assert!(error.to_string().contains("probe +z edge"), "{error}");
}

#[test]
fn scripted_episodes_join_the_first_data_set_of_a_training_run() {
    use policy_host::dataset::Rollouts;
    use policy_host::train::{report_markdown, train};

    let (path, mut task) = guarded_peg();
    task.episode.max_actions = 6;
    let out = std::env::temp_dir().join(format!("proprio-scripted-train-{}", std::process::id()));
    let (_, plan) = common::training_plan(
        &[
            "--task",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--random-episodes",
            "1",
            "--script",
            "probe +y edge:2,insert:1",
            "--script-episodes",
            "2",
            "--greedy-episodes",
            "0",
            "--initial-steps",
            "50",
            "--final-steps",
            "50",
            "--particles",
            "10",
            "--threads",
            "1",
        ],
        "scripted",
    );
    let (_, report) = train(&task, &plan, &out).unwrap();
    let scripted = report.scripted.expect("the scripted stage ran");
    assert_eq!(scripted.episodes, 2);
    assert_eq!(
        report.episodes,
        (3, 0),
        "one random and two scripted episodes"
    );
    let saved = Rollouts::load(&out.join("scripted.episodes")).unwrap();
    assert_eq!(saved.episodes.len(), 2);
    for episode in &saved.episodes {
        let targets: Vec<u32> = episode.actions.iter().map(|a| a % 10).collect();
        assert_eq!(targets, [7, 7, 1, 7, 7, 1][..targets.len()], "{targets:?}");
    }
    let text = report_markdown(&path, &task, &plan, &report);
    assert!(
        text.contains("| random episodes | 1 |")
            && text.contains("| 2 of `probe +y edge:2,insert:1` |")
            && text.contains("| scripted episodes | "),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&out);
}
