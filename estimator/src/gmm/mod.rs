//! Belief compression: a Gaussian mixture fitted by EM to the particle set (paper, V-A).
//!
//! Each sample is a configuration [robot joints, object position, object orientation]. The
//! linear part is up to 12 numbers (9 joints + 3 positions); the orientation is a unit
//! quaternion handled as in QGMM ([`quaternion`]). Covariances are diagonal. EM is seeded by an
//! exact k-medoids ([`kmedoids`]); [`entropy`] bounds the mixture's entropy from above.

pub mod em;
pub mod entropy;
pub mod kmedoids;
pub mod quaternion;

use nalgebra::{SVector, UnitQuaternion, Vector3};

/// Capacity of the linear part: 9 joints and 3 position coordinates.
pub const MAX_LINEAR: usize = shm_types::MAX_JOINTS + 3;

/// The linear part of a configuration; entries past the used dimension are zero.
pub type Linear = SVector<f64, MAX_LINEAR>;

/// One weighted configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// [robot joints; object position].
    pub linear: Linear,
    /// Object orientation.
    pub orientation: UnitQuaternion<f64>,
    /// Weight (need not be normalised).
    pub weight: f64,
}

/// One Gaussian component: diagonal covariance in the linear part and in the orientation's
/// tangent space at its mean.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Component {
    /// Mixture weight.
    pub heft: f64,
    /// Mean of the linear part.
    pub mean_linear: Linear,
    /// Variances of the linear part.
    pub var_linear: Linear,
    /// Mean orientation.
    pub mean_orientation: UnitQuaternion<f64>,
    /// Variances in the tangent space at the mean orientation (rad²).
    pub var_orientation: Vector3<f64>,
}

/// A fitted mixture.
#[derive(Clone, Debug, PartialEq)]
pub struct Gmm {
    /// Used linear dimensions (joints + 3).
    pub n_linear: usize,
    /// The components.
    pub components: Vec<Component>,
    /// Final average log-likelihood per unit weight.
    pub log_likelihood: f64,
    /// EM iterations run.
    pub iterations: usize,
}

/// Added to every variance (as scikit-learn's `reg_covar`), so a dimension in which every
/// particle agrees (the robot joints in free space, the roll and pitch of a cube lying on a
/// table) does not make the density singular. It sets the resolution of the entropy bound:
/// a dimension known exactly contributes ½ ln(2πe · 10⁻⁶) ≈ −5.5 nat.
pub const VARIANCE_FLOOR: f64 = 1e-6;

impl Component {
    /// log N(sample | component), without the heft.
    pub fn log_density(&self, sample: &Sample, n_linear: usize) -> f64 {
        Prepared::of(self, n_linear).log_density(sample)
    }
}

/// A component with its inverse variances and normalising constant computed once, for the many
/// densities of an E-step.
pub struct Prepared<'a> {
    component: &'a Component,
    n_linear: usize,
    inv_linear: Linear,
    inv_orientation: Vector3<f64>,
    log_norm: f64,
}

impl<'a> Prepared<'a> {
    /// Prepares `component`.
    pub fn of(component: &'a Component, n_linear: usize) -> Self {
        let tau = std::f64::consts::TAU;
        let mut log_norm: f64 = (0..n_linear)
            .map(|d| (tau * component.var_linear[d]).ln())
            .sum();
        log_norm += component
            .var_orientation
            .iter()
            .map(|v| (tau * v).ln())
            .sum::<f64>();
        Self {
            component,
            n_linear,
            inv_linear: component.var_linear.map(|v| 1.0 / v),
            inv_orientation: component.var_orientation.map(|v| 1.0 / v),
            log_norm,
        }
    }

    /// The component's mean orientation.
    pub fn mean_orientation(&self) -> UnitQuaternion<f64> {
        self.component.mean_orientation
    }

    /// log N(sample | component).
    pub fn log_density(&self, sample: &Sample) -> f64 {
        let v = quaternion::tangent(&sample.orientation, &self.component.mean_orientation);
        self.log_density_at(sample, &v)
    }

    /// log N(sample | component), with the sample's orientation already in the component's
    /// tangent space (`v`).
    pub fn log_density_at(&self, sample: &Sample, v: &Vector3<f64>) -> f64 {
        let c = self.component;
        let mut sum = self.log_norm;
        for d in 0..self.n_linear {
            let diff = sample.linear[d] - c.mean_linear[d];
            sum += diff * diff * self.inv_linear[d];
        }
        sum += v.component_mul(v).dot(&self.inv_orientation);
        -0.5 * sum
    }
}

impl Gmm {
    /// Total dimension D of the configuration.
    pub fn dimension(&self) -> usize {
        self.n_linear + 3
    }

    /// log p(sample) under the whole mixture.
    pub fn log_density(&self, sample: &Sample) -> f64 {
        let terms = self
            .components
            .iter()
            .map(|c| c.heft.ln() + c.log_density(sample, self.n_linear));
        log_sum_exp(terms)
    }
}

/// log Σ exp(xᵢ), stably.
pub fn log_sum_exp(values: impl Iterator<Item = f64> + Clone) -> f64 {
    let max = values.clone().fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY {
        return max;
    }
    max + values.map(|v| (v - max).exp()).sum::<f64>().ln()
}
