//! The policy's input: the compressed belief as a vector, exactly as the paper feeds it (V-A,
//! "High-Level Controller"): for each component the heft, the mean, and the element-wise log of
//! the covariance diagonal. Training and inference both call this module, so the layout cannot
//! drift between them.
//!
//! # Layout
//!
//! For a robot with n joints, each of the N_G components contributes 2n + 13 values, in belief
//! order (the estimator keeps that order stable from step to step):
//!
//! | offset | count | value | normalisation |
//! |---|---|---|---|
//! | 0 | 1 | heft h | none, in [0, 1] |
//! | 1 | n | mean joint positions | rad, none |
//! | 1 + n | 3 | mean object position p | (p − p_ref) / 0.1 m |
//! | 4 + n | 3 | mean object orientation R | rotation vector of R · R_ref⁻¹, rad |
//! | 7 + n | n | joint variances | (ln max(σ², 10⁻¹²) − ln 10⁻⁴) / 4 |
//! | 7 + 2n | 3 | position variances | as the joints' |
//! | 10 + 2n | 3 | orientation variances (tangent space) | as the joints' |
//!
//! p_ref and R_ref are the pose of the task prior's first mode, so that positions are a few
//! units at most and the orientation chart is centred where the object is expected; the log
//! variances are centred on a 1 cm / 0.01 rad spread and a unit is a factor of e⁴ ≈ 55. All
//! values are f32, the type of the network.
//!
//! Every value is finally clamped to ±[`FEATURE_LIMIT`] (±1 m of position). A mode can leave
//! the scene: a pushed object's particles that fall off the table drift metres down (in
//! ACTIVE-LOCALIZATION rollouts at 100 particles a mean reached 28 m below the table, a feature
//! of −282), and one such input is enough to make Q-learning's targets run away. Within the
//! workspace nothing reaches the limit.
//!
//! The fully observable baseline (DQN+MLE) sees a point instead: the joints and the object
//! pose, with the same normalisation as a component's mean ([`FeatureLayout::write_point`]).

use model::task::Task;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use shm_types::{Belief, GmmComponent, MessageError};

/// Name of the belief layout, as the model metadata gives it.
pub const BELIEF_LAYOUT: &str = "belief-v1";
/// Name of the point layout (the fully observable baseline).
pub const POINT_LAYOUT: &str = "point-v1";

/// Length unit of the position features (m).
pub const POSITION_SCALE_M: f64 = 0.1;
/// The log variance that maps to 0.
pub const LOG_VARIANCE_CENTRE: f64 = -9.210340371976182; // ln 1e-4
/// The log variance span that maps to 1.
pub const LOG_VARIANCE_SCALE: f64 = 4.0;
/// Variances are clamped from below at this before the log (feature −4.6).
pub const MIN_VARIANCE: f64 = 1e-12;
/// Every feature is clamped to ±this.
pub const FEATURE_LIMIT: f32 = 10.0;

/// Why a belief does not fit the layout.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum FeatureError {
    /// The belief itself is invalid.
    #[error("invalid belief: {0}")]
    Invalid(MessageError),
    /// It has another number of components than the policy was trained for.
    #[error("belief has {found} components, the policy expects {expected}")]
    Components {
        /// Components in the belief.
        found: u32,
        /// Components of the layout.
        expected: usize,
    },
    /// It has another number of joints than the task's robot.
    #[error("belief has {found} joints, the policy expects {expected}")]
    Joints {
        /// Joints in the belief.
        found: u32,
        /// Joints of the layout.
        expected: usize,
    },
}

/// The feature layout of one task.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeatureLayout {
    /// Robot joints n.
    pub n_joints: usize,
    /// Mixture components N_G.
    pub n_components: usize,
    /// The object pose the position and orientation features are relative to.
    pub pose_world_reference: Isometry3<f64>,
}

impl FeatureLayout {
    /// The layout for `task` with `n_components` mixture components.
    pub fn of(task: &Task, n_joints: usize, n_components: usize) -> Self {
        let reference = task
            .prior
            .modes
            .first()
            .map(|mode| mode.mean.isometry())
            .unwrap_or_else(Isometry3::identity);
        Self {
            n_joints,
            n_components,
            pose_world_reference: reference,
        }
    }

    /// Values per component: 2n + 13.
    pub fn per_component(&self) -> usize {
        2 * self.n_joints + 13
    }

    /// Length of a belief's feature vector.
    pub fn belief_len(&self) -> usize {
        self.n_components * self.per_component()
    }

    /// Length of a point's feature vector (the fully observable baseline): n + 6.
    pub fn point_len(&self) -> usize {
        self.n_joints + 6
    }

    /// Writes `belief`'s features into `out` (of length [`Self::belief_len`]).
    pub fn write_belief(&self, belief: &Belief, out: &mut [f32]) -> Result<(), FeatureError> {
        belief.validate().map_err(FeatureError::Invalid)?;
        if belief.n_components as usize != self.n_components {
            return Err(FeatureError::Components {
                found: belief.n_components,
                expected: self.n_components,
            });
        }
        if belief.n_joints as usize != self.n_joints {
            return Err(FeatureError::Joints {
                found: belief.n_joints,
                expected: self.n_joints,
            });
        }
        let chunks = out.chunks_exact_mut(self.per_component());
        for (component, chunk) in belief.components().iter().zip(chunks) {
            self.write_component(component, chunk);
        }
        clamp(out);
        Ok(())
    }

    /// Writes a point's features: joints `q_rad` and the object pose, normalised as a
    /// component's mean.
    pub fn write_point(&self, q_rad: &[f64], pose_world_object: &Isometry3<f64>, out: &mut [f32]) {
        let n = self.n_joints;
        write_f32(&mut out[..n], &q_rad[..n]);
        self.write_pose(pose_world_object, &mut out[n..n + 6]);
        clamp(&mut out[..n + 6]);
    }

    fn write_component(&self, c: &GmmComponent, out: &mut [f32]) {
        let n = self.n_joints;
        out[0] = c.heft as f32;
        write_f32(&mut out[1..1 + n], &c.q_robot_rad[..n]);
        let [w, x, y, z] = c.orientation_wxyz;
        let rotation = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(w, x, y, z));
        let pose = Isometry3::from_parts(Vector3::from(c.position_m).into(), rotation);
        self.write_pose(&pose, &mut out[1 + n..7 + n]);
        let variances = c.var_q_robot_rad2[..n]
            .iter()
            .chain(&c.var_position_m2)
            .chain(&c.var_orientation_rad2);
        for (slot, variance) in out[7 + n..].iter_mut().zip(variances) {
            *slot = log_variance(*variance) as f32;
        }
    }

    fn write_pose(&self, pose_world_object: &Isometry3<f64>, out: &mut [f32]) {
        let reference = &self.pose_world_reference;
        let position = (pose_world_object.translation.vector - reference.translation.vector)
            / POSITION_SCALE_M;
        let rotation = (pose_world_object.rotation * reference.rotation.inverse()).scaled_axis();
        write_f32(&mut out[..3], position.as_slice());
        write_f32(&mut out[3..6], rotation.as_slice());
    }
}

/// A variance as a feature. Variances below [`MIN_VARIANCE`] (a pinned dimension; the
/// estimator's own floor is 10⁻⁶) count as that, so every feature stays within a few units.
fn log_variance(variance: f64) -> f64 {
    (variance.max(MIN_VARIANCE).ln() - LOG_VARIANCE_CENTRE) / LOG_VARIANCE_SCALE
}

fn clamp(out: &mut [f32]) {
    for value in out {
        *value = value.clamp(-FEATURE_LIMIT, FEATURE_LIMIT);
    }
}

fn write_f32(out: &mut [f32], values: &[f64]) {
    for (slot, value) in out.iter_mut().zip(values) {
        *slot = *value as f32;
    }
}
