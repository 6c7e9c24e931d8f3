//! Many episodes, in parallel: each worker thread owns a runner; episode i runs on worker
//! i mod threads, and everything an episode draws comes from its own seed, so the results are
//! the same whatever the number of threads or their timing.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use model::task::Task;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::episode::chooser::{Exploration, GreedyChooser, PolicyChooser, RandomChooser};
use crate::episode::script::{Handover, ResolvedScript, ScriptedChooser};
use crate::episode::{Chooser, Episode, EpisodeError, EpisodeRunner, Outcome, RunnerSettings};
use crate::network::QNetwork;
use crate::policy::Policy;
use crate::progress::Progress;

/// Who chooses in the episodes.
#[derive(Clone, Copy)]
pub enum ChooserSpec<'a> {
    /// Uniformly random; `seed` mixes into each episode's stream.
    Random {
        /// Seed of the choices.
        seed: u64,
        /// Each random controller is kept for up to this many decisions (1: switch at each).
        hold_max: u32,
    },
    /// Greedy in a network, with exploration ε.
    Greedy {
        /// The network.
        network: &'a QNetwork,
        /// ε.
        epsilon: f64,
        /// Each exploring controller is kept for up to this many decisions.
        hold_max: u32,
        /// The greedy choice's hysteresis (Q-value units, 0: the plain argmax).
        switch_margin: f32,
        /// Seed of the exploration.
        seed: u64,
    },
    /// A deployed policy file under tract, loaded once per worker.
    Policy {
        /// The ONNX file.
        path: &'a std::path::Path,
        /// What the policy must match.
        metadata: &'a crate::onnx::PolicyMetadata,
        /// Its exploration ε (0: greedy).
        epsilon: f64,
        /// Each exploring controller is kept for up to this many decisions.
        hold_max: u32,
        /// The greedy choice's hysteresis (Q-value units, 0: the plain argmax).
        switch_margin: f32,
        /// Seed of the exploration; `seed` mixes into each episode's stream.
        seed: u64,
        /// A script that takes over after this many decisions (`Handover`), if any.
        handover: Option<(&'a ResolvedScript, u32)>,
    },
    /// A hand-written sequence, from its first step in every episode.
    Scripted {
        /// The sequence, resolved against the task.
        script: &'a ResolvedScript,
    },
}

/// Runs the episodes of `seeds` with `threads` workers, showing progress as `label`.
pub fn run_episodes(
    task: &Task,
    settings: &RunnerSettings,
    seeds: &[u64],
    chooser: ChooserSpec,
    threads: usize,
    label: &str,
) -> Result<Vec<Episode>, EpisodeError> {
    run_episodes_with(task, settings, seeds, chooser, threads, label, &mut |_| {
        Ok(())
    })
}

/// [`run_episodes`], handing each episode to `on_episode` as soon as it ends (in the order the
/// workers finish them, not the seeds'), so that a long run can write what it has done before
/// it is over. An error from `on_episode` stops the workers after their current episodes.
pub fn run_episodes_with(
    task: &Task,
    settings: &RunnerSettings,
    seeds: &[u64],
    chooser: ChooserSpec,
    threads: usize,
    label: &str,
    on_episode: &mut dyn FnMut(&Episode) -> Result<(), String>,
) -> Result<Vec<Episode>, EpisodeError> {
    refuse_unloadable_policy(chooser)?;
    if seeds.is_empty() {
        // No progress line either: "0/1" of a stage that has no episodes reads as a stall.
        return Ok(Vec::new());
    }
    let threads = threads.clamp(1, seeds.len().max(1));
    let stop = AtomicBool::new(false);
    let (sender, receiver) = mpsc::channel::<(usize, Episode)>();
    let mut all: Vec<(usize, Episode)> = Vec::with_capacity(seeds.len());
    let mut sink_error = None;
    let started = Instant::now();
    let results = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|worker| {
                let mine: Vec<(usize, u64)> = seeds
                    .iter()
                    .copied()
                    .enumerate()
                    .filter(|(i, _)| i % threads == worker)
                    .collect();
                let (sender, stop) = (sender.clone(), &stop);
                scope.spawn(move || work(task, settings, &mine, chooser, &sender, stop))
            })
            .collect();
        drop(sender);
        let mut progress = Progress::new(label, seeds.len());
        let mut successes = 0;
        loop {
            match receiver.recv_timeout(Duration::from_millis(200)) {
                Ok((index, episode)) => {
                    successes += usize::from(episode.outcome == Outcome::Success);
                    if sink_error.is_none()
                        && let Err(e) = on_episode(&episode)
                    {
                        sink_error = Some(e);
                        stop.store(true, Ordering::Relaxed);
                    }
                    all.push((index, episode));
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
            progress.show(all.len(), &format!("{successes} successes"));
        }
        progress.finish(
            all.len(),
            &format!(
                "{successes} successes in {:.0} s",
                started.elapsed().as_secs_f64()
            ),
        );
        workers
            .into_iter()
            .map(|w| w.join().expect("a rollout worker panicked"))
            .collect::<Vec<_>>()
    });
    for result in results {
        result?;
    }
    if let Some(e) = sink_error {
        return Err(EpisodeError::Output(e));
    }
    all.sort_by_key(|(i, _)| *i);
    Ok(all.into_iter().map(|(_, e)| e).collect())
}

/// Loads a policy chooser's file once before any worker starts, so that a missing, corrupt or
/// mismatched model is the run's only output, not an error after an empty progress bar. Each
/// worker loads its own copy afterwards.
fn refuse_unloadable_policy(chooser: ChooserSpec) -> Result<(), EpisodeError> {
    if let ChooserSpec::Policy { path, metadata, .. } = chooser {
        Policy::load(path, metadata)?;
    }
    Ok(())
}

fn work(
    task: &Task,
    settings: &RunnerSettings,
    mine: &[(usize, u64)],
    spec: ChooserSpec,
    finished: &mpsc::Sender<(usize, Episode)>,
    stop: &AtomicBool,
) -> Result<(), EpisodeError> {
    let mut runner = EpisodeRunner::new(task, settings.clone())?;
    let mut policy = match spec {
        ChooserSpec::Policy {
            path,
            metadata,
            epsilon,
            hold_max,
            switch_margin,
            seed,
            ..
        } => Some(PolicyChooser::with_exploration(
            Policy::load(path, metadata)?,
            Exploration::new(epsilon, hold_max).with_switch_margin(switch_margin),
            ChaCha8Rng::seed_from_u64(seed),
        )),
        _ => None,
    };
    for (index, seed) in mine {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let stream = |base: u64| ChaCha8Rng::seed_from_u64(estimator::motion::mix(base, *seed));
        let episode = match (spec, policy.as_mut()) {
            (
                ChooserSpec::Policy {
                    seed: base,
                    handover,
                    ..
                },
                Some(chooser),
            ) => {
                chooser.reseed(stream(base));
                match handover {
                    None => runner.run(*seed, chooser as &mut dyn Chooser)?,
                    Some((script, after)) => {
                        runner.run(*seed, &mut Handover::new(chooser, script, after))?
                    }
                }
            }
            (
                ChooserSpec::Random {
                    seed: base,
                    hold_max,
                },
                None,
            ) => runner.run(*seed, &mut RandomChooser::with_hold(stream(base), hold_max))?,
            (
                ChooserSpec::Greedy {
                    network,
                    epsilon,
                    hold_max,
                    switch_margin,
                    seed: base,
                },
                None,
            ) => runner.run(
                *seed,
                &mut GreedyChooser::new(network, epsilon, hold_max, stream(base))
                    .with_switch_margin(switch_margin),
            )?,
            (ChooserSpec::Scripted { script }, None) => {
                runner.run(*seed, &mut ScriptedChooser::new(script))?
            }
            (ChooserSpec::Policy { .. }, None) | (_, Some(_)) => {
                return Err(EpisodeError::Internal("the policy was not loaded".into()));
            }
        };
        if finished.send((*index, episode)).is_err() {
            break;
        }
    }
    Ok(())
}
