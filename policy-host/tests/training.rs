//! The learner and the rollout files: a short training run lowers the TD loss, episodes survive
//! a round trip to disk, and a damaged file is refused with the place of the damage.

use policy_host::dataset::{Costs, DatasetError, Rollouts, Transition, transitions};
use policy_host::dqn::{DqnSettings, Trainer, sample};
use policy_host::episode::{Episode, Outcome};
use policy_host::network::Architecture;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const FEATURES: usize = 6;
const CONTROLLERS: usize = 3;
/// Gradient steps of the short run.
const STEPS: u32 = 2000;

/// Synthetic episodes: random walks whose outcome the observations tell (feature 0 is +1 in an
/// episode that fails, −1 otherwise) and whose progress they show (feature 1), so that a network
/// can learn the values; the other features are random, fixed within an episode.
fn episodes(count: usize, seed: u64) -> Vec<Episode> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|i| {
            let n = rng.random_range(1..8usize);
            let outcome = [Outcome::Success, Outcome::Timeout, Outcome::LoadLimit][i % 3];
            let tell = if outcome == Outcome::LoadLimit {
                1.0
            } else {
                -1.0
            };
            let context: Vec<f32> = (0..FEATURES)
                .map(|_| rng.random_range(-1.0..1.0f32))
                .collect();
            let observations = (0..=n)
                .map(|k| {
                    let mut o = context.clone();
                    o[0] = tell;
                    o[1] = k as f32 / n as f32;
                    o
                })
                .collect();
            let actions = (0..n)
                .map(|_| rng.random_range(0..CONTROLLERS as u32))
                .collect();
            Episode {
                seed: i as u64,
                outcome,
                observations,
                actions,
                steps: 100 * n as u64,
                starved_steps: 0,
                fallback_cycles: 0,
                trace: Vec::new(),
                truth_distance_sigma: Vec::new(),
            }
        })
        .collect()
}

#[test]
fn a_short_training_run_on_a_fixed_seed_lowers_the_td_loss() {
    let data = episodes(200, 1);
    // A penalty of 5 keeps the values within what a short run can reach.
    let set: Vec<Transition> = data
        .iter()
        .flat_map(|e| transitions(e, costs(5.0, false)))
        .collect();
    let mut settings = DqnSettings {
        // A fixed target: the loss measured before and after is against the same targets.
        target_update_steps: u32::MAX,
        ..DqnSettings::default()
    };
    // Ten times the paper's rate and no L2, so that the run can be short: with the paper's
    // coupled L2 of 0.01 the same run lowers the loss by only a third (docs/decisions/0008).
    settings.adam.learning_rate = 1e-3;
    settings.adam.l2 = 0.0;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut trainer = Trainer::new(
        Architecture::paper(FEATURES, CONTROLLERS),
        settings,
        &mut rng,
    );
    let before = trainer.td_loss(&set);
    for _ in 0..STEPS {
        let batch = sample(&set, trainer.batch(), &mut rng);
        trainer.step(&batch);
    }
    let after = trainer.td_loss(&set);
    assert!(before.is_finite() && after.is_finite());
    assert!(
        after < 0.5 * before,
        "TD loss {before:.4} -> {after:.4} after {STEPS} steps"
    );
}

#[test]
fn failures_cost_more_and_only_real_ends_are_terminal() {
    let data = episodes(3, 2);
    for episode in &data {
        let all: Vec<Transition> = transitions(episode, costs(50.0, false)).collect();
        assert_eq!(all.len(), episode.actions.len());
        let (last, rest) = all.split_last().unwrap();
        assert!(rest.iter().all(|t| t.reward == -1.0 && !t.terminal));
        match episode.outcome {
            Outcome::Success => assert!(last.terminal && last.reward == -1.0),
            Outcome::Timeout => assert!(!last.terminal && last.reward == -1.0),
            _ => assert!(last.terminal && last.reward == -51.0),
        }
        // Each return is its reward plus γ times the next one's; the last one's tail is 0 at a
        // real end and the value of never succeeding after a timeout.
        for pair in all.windows(2) {
            let expected = pair[0].reward + 0.98 * pair[1].return_to_go;
            assert!((pair[0].return_to_go - expected).abs() < 1e-4);
        }
        let tail = if last.terminal { 0.0 } else { -50.0 };
        assert!((last.return_to_go - (last.reward + 0.98 * tail)).abs() < 1e-3);
        let strict: Vec<Transition> = transitions(episode, costs(50.0, true)).collect();
        let last = strict.last().unwrap();
        match episode.outcome {
            Outcome::Success => assert!(last.terminal && last.reward == -1.0),
            _ => assert!(last.terminal && last.reward == -51.0),
        }
    }
}

fn costs(failure_penalty: f32, timeout_is_failure: bool) -> Costs {
    Costs::paper(failure_penalty, timeout_is_failure, 0.98)
}

fn saved(dir: &std::path::Path) -> (std::path::PathBuf, Rollouts) {
    let mut episodes = episodes(20, 3);
    // Every other episode knows how far the truth lay from the belief at each observation.
    for (i, e) in episodes.iter_mut().enumerate().filter(|(i, _)| i % 2 == 0) {
        e.truth_distance_sigma = (0..e.observations.len())
            .map(|k| 0.5 * (i + k) as f32)
            .collect();
    }
    let rollouts = Rollouts {
        feature_len: FEATURES,
        n_controllers: CONTROLLERS,
        episodes,
    };
    let path = dir.join("set.episodes");
    rollouts.save(&path).unwrap();
    (path, rollouts)
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("proprio-training-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn episodes_survive_a_round_trip_to_disk() {
    let dir = temp_dir("round-trip");
    let (path, written) = saved(&dir);
    let read = Rollouts::load(&path).unwrap();
    assert_eq!(read.feature_len, FEATURES);
    assert_eq!(read.n_controllers, CONTROLLERS);
    assert_eq!(read.episodes.len(), written.episodes.len());
    for (a, b) in written.episodes.iter().zip(&read.episodes) {
        assert_eq!(
            (a.seed, a.outcome, a.steps, &a.actions, &a.observations),
            (b.seed, b.outcome, b.steps, &b.actions, &b.observations)
        );
        assert_eq!(a.truth_distance_sigma, b.truth_distance_sigma);
    }
    assert!(read.episodes[0].truth_distance_sigma.len() > 1);
    assert!(read.episodes[1].truth_distance_sigma.is_empty());
    std::fs::remove_dir_all(dir).unwrap();
}

/// `rollouts` in the first version of the format, which kept no truth distances.
fn first_version_bytes(rollouts: &Rollouts) -> Vec<u8> {
    let mut out = b"PRPEPIS1".to_vec();
    out.extend_from_slice(&(rollouts.feature_len as u32).to_le_bytes());
    out.extend_from_slice(&(rollouts.n_controllers as u32).to_le_bytes());
    for e in &rollouts.episodes {
        out.extend_from_slice(&e.seed.to_le_bytes());
        out.push(match e.outcome {
            Outcome::Success => 0,
            Outcome::Timeout => 1,
            Outcome::LoadLimit => 2,
            Outcome::ObjectLost => 3,
        });
        out.extend_from_slice(&(e.actions.len() as u32).to_le_bytes());
        out.extend_from_slice(&e.steps.to_le_bytes());
        for v in e.observations.iter().flatten() {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for a in &e.actions {
            out.extend_from_slice(&a.to_le_bytes());
        }
    }
    out
}

#[test]
fn a_file_of_the_first_version_reads_without_truth_distances() {
    let dir = temp_dir("first-version");
    let (path, written) = saved(&dir);
    std::fs::write(&path, first_version_bytes(&written)).unwrap();
    let read = Rollouts::load(&path).unwrap();
    assert_eq!(read.episodes.len(), written.episodes.len());
    for (a, b) in written.episodes.iter().zip(&read.episodes) {
        assert_eq!((&a.actions, &a.observations), (&b.actions, &b.observations));
        assert!(b.truth_distance_sigma.is_empty());
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_negative_or_non_finite_truth_distance_is_refused() {
    let dir = temp_dir("bad-distance");
    for bad in [-1.0, f32::INFINITY] {
        let mut rollouts = saved(&dir).1;
        rollouts.episodes[0].truth_distance_sigma[1] = bad;
        let path = dir.join("bad.episodes");
        rollouts.save(&path).unwrap();
        let (_, reason) = format_error(&path);
        assert!(reason.contains("truth distance"), "{reason}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_decision_after_which_the_truth_is_lost_costs_the_lost_penalty() {
    let mut episode = episodes(1, 4).remove(0);
    episode.outcome = Outcome::Success;
    episode.actions = vec![0, 1, 2, 0];
    episode.observations = (0..=4).map(|k| vec![k as f32; FEATURES]).collect();
    // The truth is lost after the second and the third decision (4 σ and 3.5 σ), not after the
    // first (exactly 3 σ: not beyond) or the last.
    episode.truth_distance_sigma = vec![9.0, 3.0, 4.0, 3.5, 1.0];
    let lost = Costs {
        lost_penalty: 2.0,
        ..costs(50.0, false)
    };
    let rewards: Vec<f32> = transitions(&episode, lost).map(|t| t.reward).collect();
    assert_eq!(rewards, [-1.0, -3.0, -3.0, -1.0]);
    // The returns carry it too.
    let first = transitions(&episode, lost).next().unwrap();
    let g = 0.98f32;
    let expected = -1.0 - 3.0 * g - 3.0 * g * g - g * g * g;
    assert!((first.return_to_go - expected).abs() < 1e-4);
    // Without the distances, or with the paper's costs, no decision costs more than one.
    let paper: Vec<f32> = transitions(&episode, costs(50.0, false))
        .map(|t| t.reward)
        .collect();
    assert_eq!(paper, [-1.0; 4]);
    episode.truth_distance_sigma.clear();
    let unknown: Vec<f32> = transitions(&episode, lost).map(|t| t.reward).collect();
    assert_eq!(unknown, [-1.0; 4]);
}

fn format_error(path: &std::path::Path) -> (usize, String) {
    match Rollouts::load(path) {
        Err(DatasetError::Format { offset, reason, .. }) => (offset, reason),
        other => panic!("expected a format error, got {other:?}"),
    }
}

#[test]
fn damaged_episode_files_are_refused_with_the_place_of_the_damage() {
    let dir = temp_dir("damaged");
    let (path, _) = saved(&dir);
    let bytes = std::fs::read(&path).unwrap();

    let mut magic = bytes.clone();
    magic[0] = b'X';
    std::fs::write(&path, &magic).unwrap();
    assert!(format_error(&path).1.contains("magic"));

    std::fs::write(&path, &bytes[..bytes.len() - 3]).unwrap();
    let (offset, reason) = format_error(&path);
    assert!(reason.contains("ends inside"), "{reason}");
    assert!(offset > 16 && offset <= bytes.len());

    // The first episode's outcome code sits after the header (16 bytes) and its seed (8).
    let mut outcome = bytes.clone();
    outcome[24] = 9;
    std::fs::write(&path, &outcome).unwrap();
    assert_eq!(format_error(&path), (25, "unknown outcome 9".to_string()));

    // Its first feature follows the action count (4) and the step count (8).
    let mut feature = bytes.clone();
    feature[37..41].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(&path, &feature).unwrap();
    assert!(format_error(&path).1.contains("non-finite"));

    assert!(matches!(
        Rollouts::load(&dir.join("missing.episodes")),
        Err(DatasetError::Io { .. })
    ));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn bootstrapped_at_the_switch_a_run_of_one_controller_is_one_step() {
    let mut episode = episodes(1, 3).remove(0);
    episode.outcome = Outcome::LoadLimit;
    episode.actions = vec![2, 2, 2, 0, 1, 1];
    episode.observations = (0..=6).map(|k| vec![k as f32; FEATURES]).collect();
    let at_switch = Costs {
        bootstrap_at_switch: true,
        ..costs(50.0, false)
    };
    let all: Vec<Transition> = transitions(&episode, at_switch).collect();
    let g = 0.98f32;
    // (next observation's index, cost, discount, terminal) of each step.
    let expected = [
        (3, -(1.0 + g + g * g), g * g * g, false),
        (3, -(1.0 + g), g * g, false),
        (3, -1.0, g, false),
        (4, -1.0, g, false),
        (6, -1.0 - g * 51.0, g * g, true),
        (6, -51.0, g, true),
    ];
    assert_eq!(all.len(), expected.len());
    for (t, (next, cost, discount, terminal)) in all.iter().zip(expected) {
        assert_eq!(t.next[0], next as f32);
        assert!(
            (t.reward - cost).abs() < 1e-4,
            "{} against {cost}",
            t.reward
        );
        assert!((t.discount - discount).abs() < 1e-6);
        assert_eq!(t.terminal, terminal);
    }
    // One-step Q-learning is the same episode bootstrapped at every decision.
    let plain: Vec<Transition> = transitions(&episode, costs(50.0, false)).collect();
    for (k, t) in plain.iter().enumerate() {
        assert_eq!(t.next[0], (k + 1) as f32);
        assert_eq!(t.discount, g);
    }
    // The returns do not depend on where the value is bootstrapped.
    for (a, b) in all.iter().zip(&plain) {
        assert_eq!(a.return_to_go, b.return_to_go);
    }
}
