//! Ground-truth object poses drawn from the task's prior b₀: a Gaussian mixture in position and
//! in the tangent space of the orientation.

use model::task::{PriorModeSpec, PriorSpec};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;

/// Draws one object pose from the prior.
pub fn sample_object_pose(prior: &PriorSpec, rng: &mut impl Rng) -> Isometry3<f64> {
    let mode = choose_mode(prior, rng.random::<f64>());
    sample_mode(mode, rng)
}

/// The mode a uniform draw `u` in [0, 1) selects, by normalised weight.
fn choose_mode(prior: &PriorSpec, u: f64) -> &PriorModeSpec {
    let total: f64 = prior.modes.iter().map(|m| m.weight).sum();
    let mut remaining = u * total;
    for mode in &prior.modes {
        if remaining < mode.weight {
            return mode;
        }
        remaining -= mode.weight;
    }
    prior
        .modes
        .last()
        .expect("a validated prior has at least one mode")
}

fn sample_mode(mode: &PriorModeSpec, rng: &mut impl Rng) -> Isometry3<f64> {
    let mut gaussian = |sigma: &[f64; 3]| {
        Vector3::new(
            sigma[0] * rng.sample::<f64, _>(StandardNormal),
            sigma[1] * rng.sample::<f64, _>(StandardNormal),
            sigma[2] * rng.sample::<f64, _>(StandardNormal),
        )
    };
    let mean = mode.mean.isometry();
    let position = mean.translation.vector + gaussian(&mode.xyz_sigma_m);
    let rotation =
        UnitQuaternion::from_scaled_axis(gaussian(&mode.rotvec_sigma_rad)) * mean.rotation;
    Isometry3::from_parts(Translation3::from(position), rotation)
}
