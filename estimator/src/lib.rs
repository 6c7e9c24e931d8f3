//! The estimator: a particle filter over contact dynamics, and the compression of its belief
//! into a Gaussian mixture.
//!
//! * [`filter`]: the particle filter (propagate, weight, resample; starvation detection and
//!   countermeasures).
//! * [`motion`]: the motion model, which shares the arm's free-space motion and skips objects at
//!   rest so that most particles cost almost nothing.
//! * [`consistency`]: the fast and slow means of the best χ² that tell a lasting
//!   inconsistency (no particle near the truth) when no single step does.
//! * [`roughening`]: the jitter of resampled copies, optionally with Liu–West shrinkage.
//! * [`gmm`]: EM for the QGMM, k-medoids seeding, the entropy bound.
//! * [`belief`]: the mixture as the wire contract's `Belief`.

pub mod belief;
pub mod cli;
pub mod config;
pub mod consistency;
pub mod filter;
pub mod gmm;
pub mod motion;
pub mod particle;
pub mod process;
pub mod resample;
pub mod roughening;
pub mod touch;

pub use config::{EstimatorConfig, InvalidField};
pub use filter::{ParticleFilter, Rejection, StepReport};
