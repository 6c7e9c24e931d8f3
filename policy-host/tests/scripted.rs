//! The scripted sequence through the evaluation harness: every decision takes the script's
//! step at the heaviest mode of the belief it was made on, and the table names the script.

use std::path::PathBuf;

use model::task::Task;
use policy_host::eval::{EvalPlan, FilterOverrides, Method, TableContext, evaluate, markdown};

const TARGETS_PER_MODE: usize = 10;

fn guarded_peg() -> (PathBuf, Task) {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/tasks/peg-in-hole-guarded.toml");
    let mut task = Task::load(&path).expect("shipped task");
    task.episode.max_actions = 12;
    (path, task)
}

fn plan() -> EvalPlan {
    EvalPlan {
        episodes: 1,
        first_episode: 0,
        particles: 20,
        threads: 1,
        seed: 1,
        epsilon: 0.0,
        exploration_hold: 1,
        switch_margin: 0.0,
        measurement_sigma_deg: None,
        filter: FilterOverrides::default(),
    }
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
    let context = TableContext {
        task_file: &path,
        task: &task,
        plan: &plan,
        condition: "test".to_string(),
    };
    let table = markdown(&context, &[result]);
    assert!(
        table.contains("script `probe +y edge:3,insert:2`"),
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
