//! The roughening kernel: the jitter a resampled copy's object gets once its arm is free and
//! the object at rest (`filter.rs`, `ParticleFilter::roughen`; decision 0007, "Roughening").
//!
//! The jitter covers the object's horizontal position and its yaw, the coordinates a touch
//! localises, in units of the standard deviations of the mixture component the copy belongs
//! to: a kernel of bandwidth h around each copy. Plain, it widens the component's spread by a
//! factor √(1 + h²) for the copies it moves. With shrinkage (Liu and West, 2001) each copy is
//! first pulled towards the component's mean by 1 − √(1 − h²) of its offset, so that the
//! copies keep the component's mean and spread: a = √(1 − h²), a² σ² + h² σ² = σ².

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rand::RngExt;
use rand_distr::StandardNormal;

use crate::gmm::Component;
use crate::gmm::quaternion::tangent;

/// The roughening of one copy's object, in units of its mixture component's spread.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RougheningKernel {
    /// The jitter's bandwidth h, in standard deviations of the component.
    bandwidth: f64,
    /// The fraction of the offset from the component's mean removed before the jitter.
    shrink: f64,
}

impl RougheningKernel {
    /// A kernel of `bandwidth` h, with Liu–West shrinkage if `shrinks` (then h above 1 pulls
    /// every copy onto the mean before the jitter).
    pub fn new(bandwidth: f64, shrinks: bool) -> Self {
        let shrink = if shrinks {
            1.0 - (1.0 - bandwidth * bandwidth).max(0.0).sqrt()
        } else {
            0.0
        };
        Self { bandwidth, shrink }
    }

    /// Moves the object `pose` of a copy that belongs to `component` (a mixture over `dof`
    /// joints and the object's position): its x, y and world-frame yaw.
    pub fn jitter<R: RngExt>(
        &self,
        pose: &mut Isometry3<f64>,
        component: &Component,
        dof: usize,
        rng: &mut R,
    ) {
        let h = self.bandwidth;
        let sigma_x_m = h * component.var_linear[dof].sqrt();
        let sigma_y_m = h * component.var_linear[dof + 1].sqrt();
        let sigma_yaw_rad = h * component.var_orientation[2].sqrt();
        let offset_x_m = pose.translation.x - component.mean_linear[dof];
        let offset_y_m = pose.translation.y - component.mean_linear[dof + 1];
        // The world-frame yaw offset, as the mixture's tangent space at the mean measures it.
        let offset_yaw_rad = tangent(&pose.rotation, &component.mean_orientation).z;
        pose.translation.x +=
            sigma_x_m * rng.sample::<f64, _>(StandardNormal) - self.shrink * offset_x_m;
        pose.translation.y +=
            sigma_y_m * rng.sample::<f64, _>(StandardNormal) - self.shrink * offset_y_m;
        let yaw_rad =
            sigma_yaw_rad * rng.sample::<f64, _>(StandardNormal) - self.shrink * offset_yaw_rad;
        pose.rotation =
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_rad) * pose.rotation;
    }
}
