//! The two noise sources of the simulated world: Ornstein–Uhlenbeck force noise on the object,
//! and Gaussian encoder noise on the measured joint positions.

use model::task::ObjectNoiseSpec;
use model::{JointVector, MAX_DOF};
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;

/// A six-component wrench [force (N); torque (N·m)] in the world frame.
pub type Wrench = [f64; 6];

/// An Ornstein–Uhlenbeck process per wrench component, dF = −F/τ dt + σ √(2/τ) dW, stepped with
/// its exact discretisation F⁺ = a F + σ √(1 − a²) ξ with a = exp(−dt/τ), ξ ~ N(0, 1). Its
/// stationary standard deviation is σ whatever the step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OuProcess {
    decay: f64,
    innovation_std: Wrench,
    stationary_std: Wrench,
}

impl OuProcess {
    /// The process of a task's object noise, for steps of `dt_s`.
    pub fn new(spec: &ObjectNoiseSpec, dt_s: f64) -> Self {
        let decay = (-dt_s / spec.tau_s).exp();
        let (f, t) = (spec.force_sigma_n, spec.torque_sigma_nm);
        let stationary_std = [f, f, f, t, t, t];
        let gain = (1.0 - decay * decay).sqrt();
        Self {
            decay,
            innovation_std: stationary_std.map(|s| s * gain),
            stationary_std,
        }
    }

    /// A draw from the stationary distribution, to start an episode.
    pub fn stationary_sample(&self, rng: &mut impl Rng) -> Wrench {
        let mut wrench = [0.0; 6];
        for (w, s) in wrench.iter_mut().zip(&self.stationary_std) {
            *w = s * rng.sample::<f64, _>(StandardNormal);
        }
        wrench
    }

    /// Advances `wrench` by one step.
    pub fn step(&self, wrench: &mut Wrench, rng: &mut impl Rng) {
        for (w, s) in wrench.iter_mut().zip(&self.innovation_std) {
            *w = self.decay * *w + s * rng.sample::<f64, _>(StandardNormal);
        }
    }

    /// The per-step decay factor a = exp(−dt/τ).
    pub fn decay(&self) -> f64 {
        self.decay
    }
}

/// Adds N(0, σ²) to the first `dof` joint positions.
pub fn add_encoder_noise(
    q: &JointVector,
    dof: usize,
    sigma_rad: f64,
    rng: &mut impl Rng,
) -> JointVector {
    let mut noisy = *q;
    for value in noisy.iter_mut().take(dof.min(MAX_DOF)) {
        *value += sigma_rad * rng.sample::<f64, _>(StandardNormal);
    }
    noisy
}
