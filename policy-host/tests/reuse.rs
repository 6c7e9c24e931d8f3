//! `proprio-train --reuse`: a run started from saved rollouts trains its first network on the
//! reused greedy episodes as well as the random ones, and exports a model that loads; several
//! folders join their rollouts, and an episode two of them hold is refused.

use std::path::{Path, PathBuf};

use policy_host::dataset::Rollouts;
use policy_host::episode::{Episode, Outcome};
use policy_host::train::train;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod common;

/// PEG-IN-HOLE's belief features and controllers.
const FEATURES: usize = 54;
const CONTROLLERS: usize = 20;
/// The loss curve has a point every 250 steps; these are multiples of it.
const INITIAL_STEPS: u32 = 250;
const FINAL_STEPS: u32 = 250;

fn task_file() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/tasks/peg-in-hole.toml")
}

/// Short episodes of small random features and actions.
fn episodes(count: usize, seed: u64) -> Vec<Episode> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|i| {
            let n = rng.random_range(1..6usize);
            Episode {
                seed: seed * 1000 + i as u64,
                outcome: [Outcome::Success, Outcome::Timeout, Outcome::ObjectLost][i % 3],
                observations: (0..=n)
                    .map(|_| {
                        (0..FEATURES)
                            .map(|_| rng.random_range(-1.0..1.0f32))
                            .collect()
                    })
                    .collect(),
                actions: (0..n)
                    .map(|_| rng.random_range(0..CONTROLLERS as u32))
                    .collect(),
                steps: 100 * n as u64,
                starved_steps: 0,
                fallback_cycles: 0,
                trace: Vec::new(),
                truth_distance_sigma: Vec::new(),
            }
        })
        .collect()
}

fn save(dir: &Path, stage: &str, seed: u64) {
    let rollouts = Rollouts {
        feature_len: FEATURES,
        n_controllers: CONTROLLERS,
        episodes: episodes(12, seed),
    };
    rollouts
        .save(&dir.join(format!("{stage}.episodes")))
        .unwrap();
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("proprio-reuse-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Retrains (no new episodes) from the folders `reuse`; returns the gradient steps taken and
/// the report.
fn retrain(reuse: &[&Path], out: &Path) -> (f64, String) {
    let (task_path, task, plan) = retraining(reuse, out);
    let (_, report) = train(&task, &plan, out).unwrap();
    assert!(report.model.exists(), "{}", report.model.display());
    let text = policy_host::train::report_markdown(&task_path, &task, &plan, &report);
    (report.curve.last().expect("a curve").0, text)
}

/// The task and the plan of a retraining from `reuse` into `out`, as the command line gives
/// them.
fn retraining(
    reuse: &[&Path],
    out: &Path,
) -> (PathBuf, model::Task, policy_host::train::TrainingPlan) {
    retraining_with(reuse, out, &[])
}

/// [`retraining`] with more command-line options.
fn retraining_with(
    reuse: &[&Path],
    out: &Path,
    extra: &[&str],
) -> (PathBuf, model::Task, policy_host::train::TrainingPlan) {
    let initial = INITIAL_STEPS.to_string();
    let final_steps = FINAL_STEPS.to_string();
    let task = task_file();
    let mut args = vec![
        "--task",
        task.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    for dir in reuse {
        args.extend(["--reuse", dir.to_str().unwrap()]);
    }
    args.extend([
        "--greedy-episodes",
        "0",
        "--initial-steps",
        &initial,
        "--final-steps",
        &final_steps,
    ]);
    args.extend(extra);
    let (task_path, plan) = common::training_plan(&args, "reused");
    let task = model::Task::load(&task_path).unwrap();
    (task_path, task, plan)
}

#[test]
fn the_first_network_learns_from_reused_greedy_episodes_too() {
    let only_random = temp_dir("random");
    save(&only_random, "random", 1);
    let both = temp_dir("both");
    save(&both, "random", 1);
    save(&both, "greedy", 2);

    let (steps_random, report_random) = retrain(&[&only_random], &temp_dir("out-random"));
    let (steps_both, report_both) = retrain(&[&both], &temp_dir("out-both"));
    assert_eq!(steps_random, f64::from(INITIAL_STEPS + FINAL_STEPS));
    assert_eq!(steps_both, f64::from(2 * INITIAL_STEPS + FINAL_STEPS));
    // The report names the encoder noise trained with.
    assert!(
        report_random.contains(", encoder sigma 1.0 deg."),
        "{report_random}"
    );
    // The report says what the first network learned from.
    assert!(
        report_random.contains("| greedy episodes (ε = 0.1) | 0 in 0 round(s) |"),
        "{report_random}"
    );
    assert!(report_random.contains("| gradient steps (first, final) | 250, 250 |"));
    assert!(
        report_both.contains("| greedy episodes (ε = 0.1) | 12 reused + 0 in 0 round(s) |"),
        "{report_both}"
    );
    assert!(report_both.contains("| gradient steps (first, final) | 500, 250 |"));
    // Only retraining plays no round, and the report says so rather than an empty list.
    for report in [&report_random, &report_both] {
        assert!(report.contains("| no rounds played"), "{report}");
        assert!(!report.contains("success by round"), "{report}");
    }
    for dir in ["random", "both", "out-random", "out-both"] {
        let _ = std::fs::remove_dir_all(temp_dir(dir));
    }
}

#[test]
fn several_folders_join_their_rollouts_in_order_and_refuse_an_episode_held_twice() {
    let first = temp_dir("join-first");
    save(&first, "random", 3);
    save(&first, "greedy", 4);
    let second = temp_dir("join-second");
    save(&second, "random", 5);
    let out = temp_dir("join-out");

    let (steps, report) = retrain(&[&first, &second], &out);
    // The first folder's greedy episodes are reused, so the first network trains twice.
    assert_eq!(steps, f64::from(2 * INITIAL_STEPS + FINAL_STEPS));
    assert!(
        report.contains(&format!(
            "Reused from `{}`, `{}`: 24 random and 12 greedy episodes",
            first.display(),
            second.display()
        )),
        "{report}"
    );
    // The run saves what it trained on: the first folder's random episodes, then the second's.
    let saved = Rollouts::load(&out.join("random.episodes")).unwrap();
    let seeds: Vec<u64> = saved.episodes.iter().map(|e| e.seed).collect();
    let expected: Vec<u64> = episodes(12, 3)
        .iter()
        .chain(&episodes(12, 5))
        .map(|e| e.seed)
        .collect();
    assert_eq!(seeds, expected);

    // The same folder twice would count every episode twice.
    let (_, task, plan) = retraining(&[&first, &first], &temp_dir("join-twice"));
    let message = match train(&task, &plan, &temp_dir("join-twice")) {
        Ok(_) => panic!("a folder reused twice was accepted"),
        Err(e) => e.to_string(),
    };
    // It names the episode, the stage and the folder.
    assert!(
        message.contains("episode seed 3000 is in the random episodes of both")
            && message.contains(&first.display().to_string()),
        "{message}"
    );
    for dir in ["join-first", "join-second", "join-out", "join-twice"] {
        let _ = std::fs::remove_dir_all(temp_dir(dir));
    }
}

#[test]
fn a_lost_truth_penalty_is_refused_on_episodes_that_keep_no_truth_distance() {
    let unknown = temp_dir("lost-unknown");
    save(&unknown, "random", 6);
    let out = temp_dir("lost-out");
    let refusal = |reuse: &[&Path]| {
        let (_, task, plan) = retraining_with(reuse, &out, &["--lost-penalty", "1"]);
        match train(&task, &plan, &out) {
            Ok(_) => panic!("a lost-truth penalty trained on episodes without the distance"),
            Err(e) => e.to_string(),
        }
    };
    let message = refusal(&[&unknown]);
    assert!(
        message.contains("12 of the reused random episodes keep no truth distances"),
        "{message}"
    );
    // With the distances the same retraining runs, and its report gives the penalty.
    let known = temp_dir("lost-known");
    let mut rollouts = Rollouts::load(&unknown.join("random.episodes")).unwrap();
    for e in &mut rollouts.episodes {
        e.truth_distance_sigma = vec![4.0; e.observations.len()];
    }
    rollouts.save(&known.join("random.episodes")).unwrap();
    let (task_path, task, plan) = retraining_with(&[&known], &out, &["--lost-penalty", "1"]);
    let (_, report) = train(&task, &plan, &out).unwrap();
    let text = policy_host::train::report_markdown(&task_path, &task, &plan, &report);
    assert!(
        text.contains("| penalty for a decision after which the truth is lost | 1 (beyond 3 σ of every mode) |"),
        "{text}"
    );
    // Joined with a folder of episodes without them, some would train on the paper's costs:
    // refused, with their count.
    let other = temp_dir("lost-other");
    save(&other, "random", 7);
    let message = refusal(&[&known, &other]);
    assert!(
        message.contains("12 of the reused random episodes keep no truth distances"),
        "{message}"
    );
    for dir in ["lost-unknown", "lost-out", "lost-known", "lost-other"] {
        let _ = std::fs::remove_dir_all(temp_dir(dir));
    }
}
