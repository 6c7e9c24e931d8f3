//! An upper bound on a Gaussian mixture's differential entropy (nat).
//!
//! Huber et al. (2008): H(p) ≤ Σᵢ hᵢ (−log hᵢ + ½ log((2πe)^D |Σᵢ|)), the entropy of the
//! components plus that of the discrete choice among them. A second bound: no density with
//! covariance Σ has more entropy than the Gaussian, so H(p) ≤ ½ log((2πe)^D |Σ_mm|) with Σ_mm the
//! covariance of the mixture (the moment-matched merge of all components). The bound reported
//! is the smaller of the two; the second is tighter when the components overlap.
//!
//! The orientation dimensions are those of the components' tangent spaces; for the merge, the
//! component means are expressed in the tangent space at the merged mean orientation.

use nalgebra::{DMatrix, DVector, UnitQuaternion};

use super::quaternion::{riemannian_mean, tangent};
use super::{Component, Gmm};

const LOG_2PI_E: f64 = 2.837877066409345; // ln(2πe)

/// The Huber et al. bound.
pub fn huber_bound(gmm: &Gmm) -> f64 {
    let d = gmm.dimension() as f64;
    gmm.components
        .iter()
        .filter(|c| c.heft > 0.0)
        .map(|c| c.heft * (-c.heft.ln() + 0.5 * (d * LOG_2PI_E + log_det(c, gmm.n_linear))))
        .sum()
}

/// The entropy of the moment-matched single Gaussian.
pub fn merged_bound(gmm: &Gmm) -> f64 {
    let covariance = merged_covariance(gmm);
    let d = covariance.nrows() as f64;
    match covariance.cholesky() {
        Some(c) => {
            let log_det: f64 = c.l().diagonal().iter().map(|v| 2.0 * v.ln()).sum();
            0.5 * (d * LOG_2PI_E + log_det)
        }
        None => f64::INFINITY,
    }
}

/// The bound reported: the smaller of the two.
pub fn entropy_upper_bound(gmm: &Gmm) -> f64 {
    huber_bound(gmm).min(merged_bound(gmm))
}

fn log_det(c: &Component, n_linear: usize) -> f64 {
    let linear: f64 = (0..n_linear).map(|d| c.var_linear[d].ln()).sum();
    linear + c.var_orientation.iter().map(|v| v.ln()).sum::<f64>()
}

/// Σ_mm = Σᵢ hᵢ (Σᵢ + (μᵢ − μ)(μᵢ − μ)ᵀ), in the tangent space at the merged mean orientation.
fn merged_covariance(gmm: &Gmm) -> DMatrix<f64> {
    let n = gmm.n_linear;
    let dim = n + 3;
    let start = gmm.components[0].mean_orientation;
    let mean_rotation: UnitQuaternion<f64> = riemannian_mean(
        gmm.components.iter().map(|c| (c.mean_orientation, c.heft)),
        &start,
    );
    let total: f64 = gmm.components.iter().map(|c| c.heft).sum();
    let stacked = |c: &Component| {
        let mut v = DVector::zeros(dim);
        for d in 0..n {
            v[d] = c.mean_linear[d];
        }
        let t = tangent(&c.mean_orientation, &mean_rotation);
        for d in 0..3 {
            v[n + d] = t[d];
        }
        v
    };
    let mut mean = DVector::zeros(dim);
    for c in &gmm.components {
        mean += stacked(c) * (c.heft / total);
    }
    let mut covariance = DMatrix::zeros(dim, dim);
    for c in &gmm.components {
        let h = c.heft / total;
        let diff = stacked(c) - &mean;
        covariance += &diff * diff.transpose() * h;
        for d in 0..n {
            covariance[(d, d)] += h * c.var_linear[d];
        }
        for d in 0..3 {
            covariance[(n + d, n + d)] += h * c.var_orientation[d];
        }
    }
    covariance
}
