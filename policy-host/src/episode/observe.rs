//! What the policy and the controllers see, for the three settings of the paper's evaluation:
//!
//! - **partial** (the proposed method, and random switching): the estimator's belief, its
//!   features, and controllers built on its modes;
//! - **full** (training DQN+MLE): the true state as a point, controllers built on the true
//!   object pose; no estimator runs;
//! - **mle** (evaluating DQN+MLE): the estimator runs, and its particles' Gaussian
//!   maximum-likelihood estimate (the weighted mean) stands in for the true state.

use estimator::gmm::quaternion::chordal_mean;
use estimator::{EstimatorConfig, ParticleFilter};
use model::task::Task;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use shm_types::{Belief, MessageKind, MsgHeader, StepRecord};
use sim::World;

use super::EpisodeError;
use super::trace::{ParticleTrace, PlanarPose};
use crate::features::FeatureLayout;

/// What the policy and the controllers see.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Observability {
    /// The compressed belief.
    Partial,
    /// The true state.
    Full,
    /// The Gaussian maximum-likelihood estimate of the particles.
    Mle,
}

impl Observability {
    /// Belief components the controllers are built on.
    pub fn components(&self, estimator_components: usize) -> usize {
        match self {
            Self::Partial => estimator_components,
            Self::Full | Self::Mle => 1,
        }
    }

    /// Length of the features.
    pub fn feature_len(&self, layout: &FeatureLayout) -> usize {
        match self {
            Self::Partial => layout.belief_len(),
            Self::Full | Self::Mle => layout.point_len(),
        }
    }
}

/// The variance given to a point belief's dimensions.
const POINT_VARIANCE: f64 = 1e-6;

/// Turns each step record into what is seen.
pub(super) struct Observer {
    observability: Observability,
    filter: Option<ParticleFilter>,
    layout: FeatureLayout,
    /// The point of the full and MLE settings: joints and object pose.
    point: (Vec<f64>, Isometry3<f64>),
    /// How well the particles explained the measurements since the last `take_fit`.
    fit: FitSums,
}

/// How well the filter's particles explained the measurements over some steps: the mean of the
/// best particle's χ² over the joints (NaN without a filter, or over no steps) and the
/// particles drawn anew from the prior.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FilterFit {
    /// The mean best χ².
    pub best_chi2_mean: f64,
    /// Particles re-seeded.
    pub reseeded: usize,
}

#[derive(Clone, Copy, Debug, Default)]
struct FitSums {
    best_chi2: f64,
    steps: u32,
    reseeded: usize,
}

impl Observer {
    pub(super) fn new(
        task: &Task,
        observability: Observability,
        config: EstimatorConfig,
        layout: FeatureLayout,
    ) -> Result<Self, EpisodeError> {
        let filter = match observability {
            Observability::Full => None,
            Observability::Partial | Observability::Mle => Some(ParticleFilter::new(task, config)?),
        };
        Ok(Self {
            observability,
            filter,
            layout,
            point: (vec![0.0; layout.n_joints], Isometry3::identity()),
            fit: FitSums::default(),
        })
    }

    /// Processes one record; returns the belief of this step (a point belief in the full
    /// setting).
    pub(super) fn observe(
        &mut self,
        record: &StepRecord,
        world: &World,
    ) -> Result<Belief, EpisodeError> {
        let Some(filter) = self.filter.as_mut() else {
            let n = self.layout.n_joints;
            self.point = (
                world.robot_q().as_slice()[..n].to_vec(),
                world.object_pose(),
            );
            return point_belief(record, &self.point);
        };
        let report = filter.step(record).map_err(|e| {
            EpisodeError::Internal(format!("the estimator refused a record: {e:?}"))
        })?;
        if self.observability == Observability::Mle {
            self.point = maximum_likelihood(filter);
        }
        self.fit.best_chi2 += report.best_chi2;
        self.fit.steps += 1;
        self.fit.reseeded += report.reseeded;
        Ok(report.belief)
    }

    /// How well the particles explained the measurements since the last call.
    pub(super) fn take_fit(&mut self) -> FilterFit {
        let sums = std::mem::take(&mut self.fit);
        FilterFit {
            best_chi2_mean: if sums.steps == 0 {
                f64::NAN
            } else {
                sums.best_chi2 / f64::from(sums.steps)
            },
            reseeded: sums.reseeded,
        }
    }

    /// Every particle of the filter now, its weight normalised; empty without a filter.
    pub(super) fn particles(&self) -> Vec<ParticleTrace> {
        let Some(filter) = &self.filter else {
            return Vec::new();
        };
        let particles = filter.particles();
        let (weights, total) = relative_weights(particles);
        particles
            .iter()
            .zip(weights)
            .map(|(p, w)| ParticleTrace {
                object: PlanarPose::of(&p.state.pose_world_object),
                weight: w / total,
                tcp_z_m: filter
                    .robot()
                    .forward(&p.state.q_rad)
                    .pose_world_tcp
                    .translation
                    .z,
                shared_arm: p.shared_arm,
            })
            .collect()
    }

    /// The belief the controllers are built on.
    pub(super) fn controller_belief(&self, belief: &Belief) -> Belief {
        match self.observability {
            Observability::Partial | Observability::Full => *belief,
            Observability::Mle => {
                let mut point = *belief;
                fill_point(&mut point, &self.point);
                point
            }
        }
    }

    /// The policy's features.
    pub(super) fn features(&self, belief: &Belief) -> Result<Vec<f32>, EpisodeError> {
        let mut out = vec![0.0; self.observability.feature_len(&self.layout)];
        match self.observability {
            Observability::Partial => self
                .layout
                .write_belief(belief, &mut out)
                .map_err(|e| EpisodeError::Internal(format!("features: {e}")))?,
            Observability::Full | Observability::Mle => {
                self.layout
                    .write_point(&self.point.0, &self.point.1, &mut out)
            }
        }
        Ok(out)
    }
}

/// A one-component belief at `point`, stamped like `record`.
fn point_belief(
    record: &StepRecord,
    point: &(Vec<f64>, Isometry3<f64>),
) -> Result<Belief, EpisodeError> {
    let mut belief = Belief::zeroed();
    belief.header = MsgHeader::new(
        MessageKind::Belief,
        record.header.seq,
        record.state.header.stamp_ns,
    );
    belief.source_state_seq = record.header.seq;
    belief.n_joints = point.0.len() as u32;
    belief.n_particles = 1;
    belief.effective_sample_size = 1.0;
    fill_point(&mut belief, point);
    belief
        .validate()
        .map(|_| belief)
        .map_err(|e| EpisodeError::Internal(format!("point belief: {e}")))
}

/// Makes `belief` a single component at `point` with small variances.
fn fill_point(belief: &mut Belief, point: &(Vec<f64>, Isometry3<f64>)) {
    let (q, pose) = point;
    let n = q.len();
    belief.n_components = 1;
    for c in belief.components.iter_mut() {
        *c = shm_types::GmmComponent::zeroed();
    }
    let c = &mut belief.components[0];
    c.heft = 1.0;
    c.q_robot_rad[..n].copy_from_slice(q);
    c.position_m
        .copy_from_slice(pose.translation.vector.as_slice());
    let r = pose.rotation.quaternion();
    c.orientation_wxyz = [r.w, r.i, r.j, r.k];
    c.var_q_robot_rad2[..n].fill(POINT_VARIANCE);
    c.var_position_m2 = [POINT_VARIANCE; 3];
    c.var_orientation_rad2 = [POINT_VARIANCE; 3];
    let d = (n + 6) as f64;
    belief.entropy_upper_bound_nat = 0.5 * d * (2.837877066409345 + POINT_VARIANCE.ln());
}

/// The particles' weights relative to the likeliest one's, and their sum.
fn relative_weights(particles: &[estimator::particle::Particle]) -> (Vec<f64>, f64) {
    let max = particles
        .iter()
        .map(|p| p.log_weight)
        .fold(f64::NEG_INFINITY, f64::max);
    let weights: Vec<f64> = particles
        .iter()
        .map(|p| (p.log_weight - max).exp())
        .collect();
    let total = weights.iter().sum();
    (weights, total)
}

/// The weighted mean of the particles: joints, position, and the chordal mean orientation.
fn maximum_likelihood(filter: &ParticleFilter) -> (Vec<f64>, Isometry3<f64>) {
    let particles = filter.particles();
    let dof = filter.robot().dof();
    let (weights, total) = relative_weights(particles);
    let mut q = vec![0.0; dof];
    let mut position = Vector3::zeros();
    for (p, w) in particles.iter().zip(&weights) {
        let w = w / total;
        for (qi, pi) in q.iter_mut().zip(p.state.q_rad.iter()) {
            *qi += w * pi;
        }
        position += p.state.pose_world_object.translation.vector * w;
    }
    let reference = particles.first().map_or(UnitQuaternion::identity(), |p| {
        p.state.pose_world_object.rotation
    });
    let rotations = particles
        .iter()
        .zip(&weights)
        .map(|(p, w)| (p.state.pose_world_object.rotation, *w));
    let rotation = chordal_mean(rotations, &reference);
    (
        q,
        Isometry3::from_parts(Translation3::from(position), rotation),
    )
}
