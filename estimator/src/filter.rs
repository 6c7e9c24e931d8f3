//! The particle filter (paper, IV-A): propagate with the commanded set-point through contact
//! dynamics, weight by the encoder likelihood, resample, compress.
//!
//! Processing record k (state k and the command that answered it): the particles, which stand
//! for time k − 1, are propagated with command k − 1 and weighted with the joint positions of
//! state k; command k is kept for the next record.
//!
//! Particle starvation (the paper's main failure on the real robot) is detected two ways:
//! * ESS collapse: the effective sample size falls below `starvation_ess_fraction` · N_P;
//! * likelihood degeneracy: even the best particle's χ² over the joints exceeds
//!   `degenerate_chi2` (p ≈ 10⁻⁶ for 7 joints): no hypothesis explains the measurement.
//!
//! and countered three ways: resampling with roughening (each copy's object gets a horizontal
//! position and yaw jitter, scaled by its mixture component's spread, once its arm is free and
//! the object at rest), tempering (on degeneracy, the weights use χ²/T with T making the best χ²
//! equal the threshold, so the weights still rank the particles instead of all underflowing),
//! and re-seeding (on degeneracy, the `reseed_fraction` least likely particles are drawn anew
//! from the prior). Each is reported in the belief's flags.
//!
//! A belief with no particle near the truth need not be degenerate in any one step: the best χ²
//! may stay a few units above what it was, step after step. The same re-seeding answers such a
//! lasting inconsistency, which a fast and a slow mean of the best χ² tell (`consistency.rs`;
//! flagged `INCONSISTENT`).

use model::{JointVector, RobotModel, Task, TaskError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use shm_types::{Belief, BeliefFlags, MessageError, StepRecord};
use sim::{Setpoint, WorldState};

use crate::belief::{BeliefContext, to_belief};
use crate::config::EstimatorConfig;
use crate::consistency::ConsistencyMonitor;
use crate::gmm::em::{EmFitter, EmSettings};
use crate::gmm::{Linear, Sample};
use crate::motion::{MotionModel, StepCounts, mix};
use crate::particle::Particle;
use crate::resample;
use crate::roughening::RougheningKernel;
use crate::touch::TouchTest;

/// Why a record was refused. Refused records change nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rejection {
    /// The record itself is malformed or non-finite.
    Malformed(MessageError),
    /// It has another number of joints than the robot.
    JointCount {
        /// Joints in the record.
        found: u32,
    },
    /// It is not newer than the last record processed.
    OutOfOrder {
        /// Its sequence number.
        seq: u64,
        /// The last one processed.
        last: u64,
    },
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// The compressed belief.
    pub belief: Belief,
    /// How the particles were propagated.
    pub counts: StepCounts,
    /// Effective sample size before resampling.
    pub effective_sample_size: f64,
    /// The best particle's χ².
    pub best_chi2: f64,
    /// Whether the set was resampled.
    pub resampled: bool,
    /// Particles drawn anew from the prior.
    pub reseeded: usize,
}

/// What the filter counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FilterCounters {
    /// Records processed.
    pub steps: u64,
    /// Records refused.
    pub rejected: u64,
    /// Resamplings.
    pub resamplings: u64,
    /// Copies of a particle made by resampling.
    pub resampled_copies: u64,
    /// Copies whose object was roughened (once at rest, and its arm free or, with
    /// `roughening_contact_wait_s`, in contact for that long).
    pub roughened_copies: u64,
    /// Of those, copies whose arm was in contact (`roughening_contact_wait_s`).
    pub roughened_in_contact: u64,
    /// Jitters of copies in contact refused because they pushed the object into the arm.
    pub refused_contact_jitters: u64,
    /// Steps with an ESS collapse.
    pub starved_steps: u64,
    /// Steps with a degenerate likelihood.
    pub degenerate_steps: u64,
    /// Steps at which a lasting inconsistency was told (each re-seeded).
    pub inconsistent_steps: u64,
    /// Re-initialisations (episode starts, gaps in the records).
    pub reinitialisations: u64,
}

/// The filter.
pub struct ParticleFilter {
    config: EstimatorConfig,
    task: Task,
    robot: RobotModel,
    motion: MotionModel,
    particles: Vec<Particle>,
    resampled: Vec<Particle>,
    duplicate: Vec<bool>,
    samples: Vec<Sample>,
    fitter: EmFitter,
    sigma_rad: f64,
    rng: ChaCha8Rng,
    last_seq: Option<u64>,
    episode: Option<u32>,
    pending: Option<Setpoint>,
    belief_seq: u64,
    previous: Option<Belief>,
    previous_gmm: Option<crate::gmm::Gmm>,
    consistency: ConsistencyMonitor,
    touch: TouchTest,
    /// `roughening_contact_wait_s` in steps; `None`: a copy in contact waits for a free arm.
    contact_wait_steps: Option<u32>,
    counters: FilterCounters,
}

impl ParticleFilter {
    /// A filter for `task`. Setup only: builds the worlds. The particles are drawn from the
    /// prior at the first record.
    pub fn new(task: &Task, config: EstimatorConfig) -> Result<Self, TaskError> {
        let robot = task.robot_model()?;
        let q0 = robot.joint_vector(&task.robot.q_initial_rad);
        Ok(Self {
            motion: MotionModel::new(task, &robot, &config, &q0),
            sigma_rad: task.encoder.sigma_rad() * config.sigma_multiplier,
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            particles: Vec::with_capacity(config.particles),
            resampled: Vec::with_capacity(config.particles),
            duplicate: Vec::with_capacity(config.particles),
            samples: Vec::with_capacity(config.particles),
            fitter: EmFitter::default(),
            last_seq: None,
            episode: None,
            pending: None,
            belief_seq: 0,
            previous: None,
            previous_gmm: None,
            consistency: ConsistencyMonitor::default(),
            touch: TouchTest::new(task, &robot),
            contact_wait_steps: steps_of(config.roughening_contact_wait_s, task.physics.dt_s),
            counters: FilterCounters::default(),
            task: task.clone(),
            robot,
            config,
        })
    }

    /// The particles.
    pub fn particles(&self) -> &[Particle] {
        &self.particles
    }

    /// What the filter counted.
    pub fn counters(&self) -> &FilterCounters {
        &self.counters
    }

    /// The robot model.
    pub fn robot(&self) -> &RobotModel {
        &self.robot
    }

    /// Processes one record: the next belief, or why the record was refused.
    pub fn step(&mut self, record: &StepRecord) -> Result<StepReport, Rejection> {
        self.check(record)?;
        let mut flags = 0;
        let state = &record.state;
        let q_measured = self.robot.joint_vector(state.q());
        let restart = self.episode != Some(state.episode) || self.pending.is_none();
        let gap = self
            .last_seq
            .is_some_and(|last| record.header.seq > last + 1);
        let mut counts = StepCounts::default();
        if restart {
            self.initialise(&q_measured, state.episode);
            flags |= BeliefFlags::REINITIALISED;
        } else {
            if gap {
                self.reanchor_arms(&q_measured, &record.command);
                flags |= BeliefFlags::REINITIALISED | BeliefFlags::SKIPPED_INPUT;
            }
            let setpoint = self
                .pending
                .expect("a pending command exists after the first record");
            let seed = mix(self.config.seed, record.header.seq);
            counts = self.motion.propagate(&mut self.particles, &setpoint, seed);
        }
        let (best_chi2, degenerate) = self.weight(&q_measured);
        let mut reseeded = 0;
        let inconsistent = self
            .consistency
            .observe(best_chi2, &self.config.consistency());
        if degenerate {
            flags |= BeliefFlags::LIKELIHOOD_DEGENERATE;
            self.counters.degenerate_steps += 1;
        }
        if inconsistent {
            flags |= BeliefFlags::INCONSISTENT;
            self.counters.inconsistent_steps += 1;
        }
        if degenerate || inconsistent {
            reseeded = self.reseed();
        }
        let ess = resample::normalise(&mut self.particles);
        if ess < self.config.starvation_ess_fraction * self.particles.len() as f64 {
            flags |= BeliefFlags::STARVATION;
            self.counters.starved_steps += 1;
        }
        let belief = self.compress(record, ess, flags);
        let resampled = ess < self.config.resample_threshold * self.particles.len() as f64;
        if resampled {
            self.resample();
        }
        self.roughen();
        self.pending = Some(setpoint_of(&self.robot, &record.command));
        self.last_seq = Some(record.header.seq);
        self.counters.steps += 1;
        Ok(StepReport {
            belief,
            counts,
            effective_sample_size: ess,
            best_chi2,
            resampled,
            reseeded,
        })
    }

    /// Propagates the particles through a record without weighting or compressing, to catch up
    /// through records older than the one that will be processed.
    pub fn propagate_only(&mut self, record: &StepRecord) -> Result<StepCounts, Rejection> {
        self.check(record)?;
        let (Some(setpoint), Some(last)) = (self.pending, self.last_seq) else {
            return Ok(StepCounts::default());
        };
        if self.episode != Some(record.state.episode) || record.header.seq != last + 1 {
            return Ok(StepCounts::default());
        }
        let seed = mix(self.config.seed, record.header.seq);
        let counts = self.motion.propagate(&mut self.particles, &setpoint, seed);
        self.pending = Some(setpoint_of(&self.robot, &record.command));
        self.last_seq = Some(record.header.seq);
        Ok(counts)
    }

    fn check(&mut self, record: &StepRecord) -> Result<(), Rejection> {
        let rejection = if let Err(e) = record.validate() {
            Some(Rejection::Malformed(e))
        } else if record.state.n_joints as usize != self.robot.dof() {
            Some(Rejection::JointCount {
                found: record.state.n_joints,
            })
        } else {
            self.last_seq
                .filter(|last| {
                    record.header.seq <= *last && self.episode == Some(record.state.episode)
                })
                .map(|last| Rejection::OutOfOrder {
                    seq: record.header.seq,
                    last,
                })
        };
        match rejection {
            Some(r) => {
                self.counters.rejected += 1;
                Err(r)
            }
            None => Ok(()),
        }
    }

    /// Draws every particle from the prior, with the arm at rest at the measurement.
    fn initialise(&mut self, q_measured: &JointVector, episode: u32) {
        self.particles.clear();
        for _ in 0..self.config.particles {
            let state = self.prior_state(q_measured, &JointVector::zeros());
            self.particles.push(Particle::new(state));
        }
        self.motion
            .reset_shared_arm(q_measured, &JointVector::zeros());
        self.episode = Some(episode);
        self.previous = None;
        self.previous_gmm = None;
        self.consistency.reset();
        self.counters.reinitialisations += 1;
    }

    fn prior_state(&mut self, q: &JointVector, qd: &JointVector) -> WorldState {
        let pose = sim::prior::sample_object_pose(&self.task.prior, &mut self.rng);
        WorldState {
            q_rad: *q,
            qd_rad_s: *qd,
            pose_world_object: pose,
            object_linvel_m_s: nalgebra::Vector3::zeros(),
            object_angvel_rad_s: nalgebra::Vector3::zeros(),
            object_wrench: self.motion.object_noise().stationary_sample(&mut self.rng),
        }
    }

    /// After lost records: every arm back on the measurement, with the commanded velocity.
    /// A copy's contact time (`own_arm_steps`) is kept: if its arm is still in contact after
    /// the step, it has been all along, and its wait for roughening goes on; if it is free,
    /// the step sets it to 0. Restarted here, a record lost more often than the wait would
    /// keep every copy in contact from ever being roughened (decision 0019, "Lost records").
    fn reanchor_arms(&mut self, q_measured: &JointVector, command: &shm_types::JointCommand) {
        let qd = self
            .robot
            .joint_vector(&command.qd_d_rad_s[..self.robot.dof()]);
        for p in &mut self.particles {
            p.state.q_rad = *q_measured;
            p.state.qd_rad_s = qd;
            p.shared_arm = true;
        }
        self.motion.reset_shared_arm(q_measured, &qd);
        self.counters.reinitialisations += 1;
    }

    /// Adds the encoder log-likelihood to every weight; returns the best χ² and whether the
    /// likelihood is degenerate (then the weights are tempered).
    fn weight(&mut self, z: &JointVector) -> (f64, bool) {
        let dof = self.robot.dof();
        let inv_var = 1.0 / (self.sigma_rad * self.sigma_rad);
        let chi2 = |p: &Particle| {
            (0..dof)
                .map(|j| (z[j] - p.state.q_rad[j]).powi(2))
                .sum::<f64>()
                * inv_var
        };
        let best = self
            .particles
            .iter()
            .map(chi2)
            .fold(f64::INFINITY, f64::min);
        let degenerate = best > self.config.degenerate_chi2;
        let temperature = if degenerate {
            best / self.config.degenerate_chi2
        } else {
            1.0
        };
        for p in &mut self.particles {
            p.log_weight -= 0.5 * chi2(p) / temperature;
        }
        (best, degenerate)
    }

    /// Replaces the least likely particles by fresh prior draws on the shared arm; returns how
    /// many.
    fn reseed(&mut self) -> usize {
        let n = ((self.config.reseed_fraction * self.particles.len() as f64).round() as usize)
            .min(self.particles.len());
        self.particles
            .sort_by(|a, b| a.log_weight.total_cmp(&b.log_weight));
        let (q, qd) = *self.motion.shared_arm();
        // A fresh hypothesis has no history to weigh it by: it gets the median weight.
        let median = self.particles[self.particles.len() / 2].log_weight;
        for i in 0..n {
            let mut particle = Particle::new(self.prior_state(&q, &qd));
            particle.log_weight = median;
            self.particles[i] = particle;
        }
        n
    }

    fn compress(&mut self, record: &StepRecord, ess: f64, flags: u32) -> Belief {
        let dof = self.robot.dof();
        self.samples.clear();
        for p in &self.particles {
            self.samples.push(sample_of(p, dof));
        }
        merge_duplicates(&mut self.samples);
        let gmm = self.fit_mixture(dof);
        self.belief_seq += 1;
        let context = BeliefContext {
            seq: self.belief_seq,
            stamp_ns: record.state.header.stamp_ns,
            source_state_seq: record.header.seq,
            dof,
            n_particles: self.particles.len(),
            effective_sample_size: ess,
            flags,
        };
        let belief = to_belief(&gmm, &context, self.previous.as_ref());
        self.previous = Some(belief);
        belief
    }

    /// EM from the previous step's mixture; from a k-medoids seeding too every
    /// `reseed_gmm_every_steps`, keeping the likelier of the two.
    fn fit_mixture(&mut self, dof: usize) -> crate::gmm::Gmm {
        let settings = EmSettings {
            components: self.config.components,
            ..EmSettings::default()
        };
        let seeding_due = self
            .belief_seq
            .is_multiple_of(self.config.reseed_gmm_every_steps);
        let refined = match &self.previous_gmm {
            Some(previous) => Some(self.fitter.refine(&self.samples, previous, &settings)),
            None => None,
        };
        let gmm = match refined {
            Some(refined) if !seeding_due => refined,
            refined => {
                let seeded = self.fitter.fit(&self.samples, dof + 3, &settings);
                match refined {
                    Some(r) if r.log_likelihood > seeded.log_likelihood => r,
                    _ => seeded,
                }
            }
        };
        self.previous_gmm = Some(gmm.clone());
        gmm
    }

    /// Systematic resampling; the copies it makes await roughening.
    fn resample(&mut self) {
        resample::systematic(
            &self.particles,
            &mut self.resampled,
            &mut self.duplicate,
            &mut self.rng,
        );
        std::mem::swap(&mut self.particles, &mut self.resampled);
        self.counters.resamplings += 1;
        for (p, duplicate) in self.particles.iter_mut().zip(&self.duplicate) {
            if *duplicate {
                p.awaits_roughening = true;
                self.counters.resampled_copies += 1;
            }
        }
    }

    /// Jitters the horizontal position and yaw of every copy that awaits roughening and whose
    /// object is at rest, by `roughening` times the standard deviations of the mixture
    /// component the copy belongs to. A copy whose arm is in contact waits until its arm is
    /// free or, with `roughening_contact_wait_s`, until the contact has lasted that long; it is
    /// then jittered only if that does not push its object deeper into the arm. Jittered
    /// blindly its object could be put into the arm, and never jittered it stays an exact copy,
    /// so that the set would lose a hypothesis at every resampling during a long contact, such
    /// as a peg resting on a rim (decision 0019).
    ///
    /// With `roughening_shrinks`, each copy is first pulled towards its component's mean by
    /// 1 − √(1 − h²) of its offset (Liu and West's kernel shrinkage), so the jitter keeps the
    /// component's spread instead of widening the copies' variance by a factor 1 + h².
    fn roughen(&mut self) {
        let wait_steps = self.contact_wait_steps;
        let ready = |p: &Particle| {
            p.awaits_roughening
                && p.rest_steps > 0
                && (p.shared_arm || wait_steps.is_some_and(|w| p.own_arm_steps >= w))
        };
        let Some(gmm) = &self.previous_gmm else {
            return;
        };
        if self.config.roughening <= 0.0 || !self.particles.iter().any(ready) {
            return;
        }
        let dof = self.robot.dof();
        let kernel = RougheningKernel::new(self.config.roughening, self.config.roughening_shrinks);
        for p in self.particles.iter_mut().filter(|p| ready(p)) {
            let Some(component) = owning_component(gmm, &sample_of(p, dof)) else {
                continue;
            };
            let mut moved = p.state.pose_world_object;
            kernel.jitter(&mut moved, component, dof, &mut self.rng);
            if !p.shared_arm {
                let poses = self.robot.forward(&p.state.q_rad);
                let before_m = self
                    .touch
                    .deepest_overlap_m(&poses, &p.state.pose_world_object);
                let after_m = self.touch.deepest_overlap_m(&poses, &moved);
                if after_m > before_m + CONTACT_JITTER_SLACK_M {
                    self.counters.refused_contact_jitters += 1;
                    continue;
                }
                self.counters.roughened_in_contact += 1;
            }
            p.state.pose_world_object = moved;
            p.awaits_roughening = false;
            self.counters.roughened_copies += 1;
        }
    }
}

/// `duration_s` in whole steps of `dt_s` (at least one), or `None` if it is not finite.
fn steps_of(duration_s: f64, dt_s: f64) -> Option<u32> {
    duration_s
        .is_finite()
        .then(|| (duration_s / dt_s).round().clamp(1.0, f64::from(u32::MAX)) as u32)
}

/// How much deeper than before a jitter may put the object into an arm in contact (m): about
/// what the contact solver leaves between bodies at rest, so that sliding a resting contact
/// along its surface is not refused for rounding.
const CONTACT_JITTER_SLACK_M: f64 = 5e-4;

/// A particle as a sample of the mixture's space: [joints; object position], orientation.
pub fn sample_of(p: &Particle, dof: usize) -> Sample {
    let mut linear = Linear::zeros();
    linear.as_mut_slice()[..dof].copy_from_slice(&p.state.q_rad.as_slice()[..dof]);
    linear.as_mut_slice()[dof..dof + 3]
        .copy_from_slice(p.state.pose_world_object.translation.vector.as_slice());
    Sample {
        linear,
        orientation: p.state.pose_world_object.rotation,
        weight: p.log_weight.exp(),
    }
}

/// The component most responsible for `sample` (none only in a mixture without components).
fn owning_component<'g>(
    gmm: &'g crate::gmm::Gmm,
    sample: &Sample,
) -> Option<&'g crate::gmm::Component> {
    let score = |c: &crate::gmm::Component| c.heft.ln() + c.log_density(sample, gmm.n_linear);
    gmm.components
        .iter()
        .max_by(|a, b| score(a).total_cmp(&score(b)))
}

/// Merges samples that are the same configuration (copies left by resampling) into one of
/// their summed weight: the mixture fitted is the same, and the fit is cheaper.
fn merge_duplicates(samples: &mut Vec<Sample>) {
    let key = |s: &Sample| {
        let mut bits = [0u64; crate::gmm::MAX_LINEAR + 4];
        for (b, v) in bits
            .iter_mut()
            .zip(s.linear.iter().chain(s.orientation.coords.iter()))
        {
            *b = v.to_bits();
        }
        bits
    };
    samples.sort_by_cached_key(key);
    samples.dedup_by(|later, kept| {
        let same = key(later) == key(kept);
        if same {
            kept.weight += later.weight;
        }
        same
    });
}

/// The set-point a command carries.
fn setpoint_of(robot: &RobotModel, command: &shm_types::JointCommand) -> Setpoint {
    let dof = robot.dof();
    Setpoint {
        q_rad: robot.joint_vector(&command.q_d_rad[..dof]),
        qd_rad_s: robot.joint_vector(&command.qd_d_rad_s[..dof]),
        qdd_rad_s2: robot.joint_vector(&command.qdd_d_rad_s2[..dof]),
    }
}
