//! Episodes handed out as they end (what `proprio-eval --trace` writes from): every episode
//! once, the same episodes as the run returns, and a failing writer stops the run with its
//! error rather than losing it.

mod common;

use std::path::PathBuf;

use model::task::Task;
use policy_host::episode::EpisodeError;
use policy_host::eval::{Method, evaluate_with};

fn short_cube_task() -> Task {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/tasks/cube-on-table.toml");
    let mut task = Task::load(&path).expect("shipped task");
    task.episode.max_actions = 2;
    task
}

#[test]
fn each_episode_is_handed_out_once_as_the_run_returns_it() {
    let task = short_cube_task();
    let mut handed = Vec::new();
    let (result, episodes) = evaluate_with(
        &task,
        &Method::Random,
        &common::small_plan(4, 2),
        &mut |e| {
            handed.push((e.seed, e.outcome, e.actions.clone()));
            Ok(())
        },
    )
    .unwrap();
    assert_eq!(result.episodes, 4);
    handed.sort_by_key(|(seed, _, _)| *seed);
    let returned: Vec<_> = episodes
        .iter()
        .map(|e| (e.seed, e.outcome, e.actions.clone()))
        .collect();
    assert_eq!(handed, returned);
}

#[test]
fn a_failing_writer_stops_the_run_with_its_error() {
    let task = short_cube_task();
    let mut calls = 0;
    let error = evaluate_with(
        &task,
        &Method::Random,
        &common::small_plan(6, 1),
        &mut |_| {
            calls += 1;
            Err("disk full".to_string())
        },
    )
    .unwrap_err();
    assert!(matches!(error, EpisodeError::Output(_)), "{error}");
    assert!(error.to_string().contains("disk full"), "{error}");
    assert_eq!(calls, 1, "the writer is not called again after it failed");
}
