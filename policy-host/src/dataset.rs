//! Rollouts on disk, and the transitions Q-learning trains on.
//!
//! # File format (`.episodes`, little-endian)
//!
//! ```text
//! magic  b"PRPEPIS2"                      8 bytes
//! feature_len u32, n_controllers u32
//! then per episode:
//!   seed u64, outcome u8, n_actions u32, steps u64,
//!   observations: (n_actions + 1) × feature_len f32,
//!   actions: n_actions × u32,
//!   has_truth_distances u8 (0 or 1),
//!   if 1, truth distances: (n_actions + 1) × f32 (Episode::truth_distance_sigma)
//! ```
//!
//! Files of the first version (`PRPEPIS1`) end each episode after its actions; they read as
//! episodes whose truth distances are not known. A reader checks the magic, the sizes, the
//! outcome codes, the action range and the distances (finite, not negative), and refuses a
//! truncated or inconsistent file with the offset of the problem.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use crate::episode::{Episode, Outcome};

const MAGIC: &[u8; 8] = b"PRPEPIS2";
/// The first version's magic: no truth distances.
const MAGIC_V1: &[u8; 8] = b"PRPEPIS1";

/// Why a file of episodes cannot be read or written.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// Its content is not a valid episodes file.
    #[error("{path}: at byte {offset}: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// Where the problem starts.
        offset: usize,
        /// What is wrong.
        reason: String,
    },
}

/// Episodes of one task, with the shapes they share.
#[derive(Clone, Debug, Default)]
pub struct Rollouts {
    /// Length of every observation.
    pub feature_len: usize,
    /// Controllers the actions index.
    pub n_controllers: usize,
    /// The episodes.
    pub episodes: Vec<Episode>,
}

fn outcome_code(outcome: Outcome) -> u8 {
    match outcome {
        Outcome::Success => 0,
        Outcome::Timeout => 1,
        Outcome::LoadLimit => 2,
        Outcome::ObjectLost => 3,
    }
}

fn outcome_of(code: u8) -> Option<Outcome> {
    [
        Outcome::Success,
        Outcome::Timeout,
        Outcome::LoadLimit,
        Outcome::ObjectLost,
    ]
    .get(code as usize)
    .copied()
}

impl Rollouts {
    /// Writes every episode to `path`.
    pub fn save(&self, path: &Path) -> Result<(), DatasetError> {
        let io = |source| DatasetError::Io {
            path: path.into(),
            source,
        };
        let mut out = Vec::new();
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&(self.feature_len as u32).to_le_bytes());
        out.extend_from_slice(&(self.n_controllers as u32).to_le_bytes());
        for e in &self.episodes {
            out.extend_from_slice(&e.seed.to_le_bytes());
            out.push(outcome_code(e.outcome));
            out.extend_from_slice(&(e.actions.len() as u32).to_le_bytes());
            out.extend_from_slice(&e.steps.to_le_bytes());
            for value in e.observations.iter().flatten() {
                out.extend_from_slice(&value.to_le_bytes());
            }
            for a in &e.actions {
                out.extend_from_slice(&a.to_le_bytes());
            }
            let known = e.keeps_truth_distances();
            out.push(u8::from(known));
            if known {
                for d in &e.truth_distance_sigma {
                    out.extend_from_slice(&d.to_le_bytes());
                }
            }
        }
        let mut file = std::fs::File::create(path).map_err(io)?;
        file.write_all(&out).map_err(io)
    }

    /// Reads a file written by [`Rollouts::save`].
    pub fn load(path: &Path) -> Result<Self, DatasetError> {
        let mut bytes = Vec::new();
        std::fs::File::open(path)
            .and_then(|mut f| f.read_to_end(&mut bytes))
            .map_err(|source| DatasetError::Io {
                path: path.into(),
                source,
            })?;
        let mut reader = Reader {
            bytes: &bytes,
            at: 0,
            path,
        };
        let with_distances = reader.expect_magic()?;
        let feature_len = reader.u32()? as usize;
        let n_controllers = reader.u32()? as usize;
        let mut episodes = Vec::new();
        while reader.at < bytes.len() {
            let mut episode = reader.episode(feature_len, n_controllers)?;
            if with_distances {
                episode.truth_distance_sigma =
                    reader.truth_distances(episode.observations.len())?;
            }
            episodes.push(episode);
        }
        Ok(Self {
            feature_len,
            n_controllers,
            episodes,
        })
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
    path: &'a Path,
}

impl Reader<'_> {
    fn error(&self, reason: impl Into<String>) -> DatasetError {
        DatasetError::Format {
            path: self.path.into(),
            offset: self.at,
            reason: reason.into(),
        }
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], DatasetError> {
        let slice = self
            .bytes
            .get(self.at..self.at + N)
            .ok_or_else(|| self.error("the file ends inside a record"))?;
        self.at += N;
        Ok(slice.try_into().expect("length checked"))
    }

    fn u32(&mut self) -> Result<u32, DatasetError> {
        self.take::<4>().map(u32::from_le_bytes)
    }

    fn u64(&mut self) -> Result<u64, DatasetError> {
        self.take::<8>().map(u64::from_le_bytes)
    }

    /// Checks the magic; whether the file keeps truth distances (the second version).
    fn expect_magic(&mut self) -> Result<bool, DatasetError> {
        match &self.take::<8>()? {
            m if m == MAGIC => Ok(true),
            m if m == MAGIC_V1 => Ok(false),
            _ => {
                self.at = 0;
                Err(self.error("not a proprio episodes file (bad magic)"))
            }
        }
    }

    fn truth_distances(&mut self, observations: usize) -> Result<Vec<f32>, DatasetError> {
        match self.take::<1>()?[0] {
            0 => return Ok(Vec::new()),
            1 => {}
            flag => return Err(self.error(format!("truth-distance flag {flag}, not 0 or 1"))),
        }
        let mut distances = Vec::with_capacity(observations);
        for _ in 0..observations {
            let d = f32::from_le_bytes(self.take::<4>()?);
            if !(d.is_finite() && d >= 0.0) {
                return Err(self.error(format!("truth distance {d}, not finite and ≥ 0")));
            }
            distances.push(d);
        }
        Ok(distances)
    }

    fn episode(
        &mut self,
        feature_len: usize,
        n_controllers: usize,
    ) -> Result<Episode, DatasetError> {
        let seed = self.u64()?;
        let code = self.take::<1>()?[0];
        let outcome =
            outcome_of(code).ok_or_else(|| self.error(format!("unknown outcome {code}")))?;
        let n_actions = self.u32()? as usize;
        let steps = self.u64()?;
        let mut observations = Vec::with_capacity(n_actions + 1);
        for _ in 0..=n_actions {
            let mut o = Vec::with_capacity(feature_len);
            for _ in 0..feature_len {
                let v = f32::from_le_bytes(self.take::<4>()?);
                if !v.is_finite() {
                    return Err(self.error("non-finite feature"));
                }
                o.push(v);
            }
            observations.push(o);
        }
        let mut actions = Vec::with_capacity(n_actions);
        for _ in 0..n_actions {
            let a = self.u32()?;
            if a as usize >= n_controllers {
                return Err(self.error(format!("action {a} of {n_controllers} controllers")));
            }
            actions.push(a);
        }
        Ok(Episode {
            seed,
            outcome,
            observations,
            actions,
            steps,
            starved_steps: 0,
            fallback_cycles: 0,
            trace: Vec::new(),
            truth_distance_sigma: Vec::new(),
        })
    }
}

/// One step of experience: s, a, s′ and whether s′ ends the episode, with its cost.
#[derive(Clone, Copy, Debug)]
pub struct Transition<'a> {
    /// Features before the action.
    pub observation: &'a [f32],
    /// The controller chosen.
    pub action: u32,
    /// Features at the next decision.
    pub next: &'a [f32],
    /// The reward: −1 per action (paper, IV-C), and a failure's penalty on the last.
    pub reward: f32,
    /// The next state is terminal: no value beyond it.
    pub terminal: bool,
    /// The discounted return from this step to the episode's end, Σ γᵏ r, with the value of
    /// never succeeding, −1/(1−γ), after a timeout that is not a failure: the episode's own
    /// verdict on the step, for Monte-Carlo mixed targets.
    pub return_to_go: f32,
    /// The discount of the value at `next`: γ for one decision, γᵏ when `next` is k decisions
    /// on (see [`Costs::bootstrap_at_switch`]), and `reward` then sums those k decisions'
    /// discounted costs.
    pub discount: f32,
}

/// What the outcomes cost, beyond −1 per action.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Costs {
    /// Extra cost of a failure's last transition.
    pub failure_penalty: f32,
    /// Whether running out of actions is a failure (terminal, with the penalty) or just the
    /// end of the data (not terminal: the state's value is bootstrapped).
    pub timeout_is_failure: bool,
    /// The discount γ of the returns.
    pub gamma: f32,
    /// Bootstrap each step's value where the episode's choice next changes, not at the next
    /// decision: the choices of a run of the same controller are one temporally extended
    /// action (an option), whose worth shows only once it is carried through. A guarded probe
    /// takes about five decisions; bootstrapped at the next one, its value is that of whatever
    /// the network would switch to half-way. `false` is plain one-step Q-learning.
    pub bootstrap_at_switch: bool,
    /// Extra cost of a decision after which the filter has lost the truth: the true object
    /// position more than `lost_sigma` standard deviations from every mode
    /// (`Episode::truth_distance_sigma`). The paper proposes a penalty for starvation in
    /// training (VI); this one also counts the belief that is sure and wrong, which no
    /// starvation test sees. 0 is the paper's cost. Episodes without the distances take none.
    pub lost_penalty: f32,
    /// The distance (standard deviations) beyond which `lost_penalty` applies.
    pub lost_sigma: f32,
}

impl Costs {
    /// The paper's costs: −1 per action, a failure's `failure_penalty`, one-step targets, no
    /// penalty for a lost truth.
    pub fn paper(failure_penalty: f32, timeout_is_failure: bool, gamma: f32) -> Self {
        Self {
            failure_penalty,
            timeout_is_failure,
            gamma,
            bootstrap_at_switch: false,
            lost_penalty: 0.0,
            lost_sigma: LOST_SIGMA,
        }
    }
}

/// The default of [`Costs::lost_sigma`]: 3 standard deviations, which in two dimensions a
/// truth drawn from the mode passes in about 1% of draws.
pub const LOST_SIGMA: f32 = 3.0;

/// The transitions of `episode`. A success ends in a terminal state of value 0; a failure
/// (load limit, object lost, and a timeout if `costs` says so) in a terminal state that costs
/// `failure_penalty` more, so that ending the episode by failing is never cheaper than going
/// on. Otherwise a timeout is not terminal: its last state's value is bootstrapped.
pub fn transitions(episode: &Episode, costs: Costs) -> impl Iterator<Item = Transition<'_>> {
    let last = episode.actions.len().saturating_sub(1);
    let failed = match episode.outcome {
        Outcome::Success => false,
        Outcome::Timeout => costs.timeout_is_failure,
        Outcome::LoadLimit | Outcome::ObjectLost => true,
    };
    let terminal = failed || episode.outcome == Outcome::Success;
    let distances = &episode.truth_distance_sigma;
    let lost_after = move |k: usize| distances.get(k + 1).is_some_and(|d| *d > costs.lost_sigma);
    let reward = move |k: usize| {
        let lost = if lost_after(k) {
            costs.lost_penalty
        } else {
            0.0
        };
        let failure = if k == last && failed {
            costs.failure_penalty
        } else {
            0.0
        };
        -1.0 - failure - lost
    };
    // The returns, from the end backwards.
    let mut returns = vec![0.0f32; episode.actions.len()];
    let mut to_go = if terminal {
        0.0
    } else {
        -1.0 / (1.0 - costs.gamma)
    };
    for k in (0..returns.len()).rev() {
        to_go = reward(k) + costs.gamma * to_go;
        returns[k] = to_go;
    }
    let actions = &episode.actions;
    episode.actions.iter().enumerate().map(move |(k, a)| {
        let end = match costs.bootstrap_at_switch {
            true => run_end(actions, k),
            false => k + 1,
        };
        let (mut cost, mut discount) = (0.0, 1.0);
        for j in k..end {
            cost += discount * reward(j);
            discount *= costs.gamma;
        }
        Transition {
            observation: &episode.observations[k],
            action: *a,
            next: &episode.observations[end],
            reward: cost,
            terminal: end == last + 1 && terminal,
            return_to_go: returns[k],
            discount,
        }
    })
}

/// The first decision after `k` that chose another controller than `k` (or the end).
fn run_end(actions: &[u32], k: usize) -> usize {
    actions[k + 1..]
        .iter()
        .position(|a| *a != actions[k])
        .map_or(actions.len(), |offset| k + 1 + offset)
}
