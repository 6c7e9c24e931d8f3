//! The simulated world and the simulator process.
//!
//! * [`World`]: rapier contact dynamics of the arm under the paper's joint impedance law, the
//!   task's fixtures and its object with Ornstein–Uhlenbeck force noise. Deterministic given a
//!   seed, with exact snapshots. The estimator's motion model uses the same world.
//! * [`prior`]: draws ground-truth object poses from the task's prior b₀.
//! * [`process`]: the simulator process, a drop-in replacement for the hardware process: it
//!   publishes `JointState` (with encoder noise) and `GroundTruth`, and applies `JointCommand`s.

pub mod convert;
pub mod impedance;
pub mod measure;
pub mod noise;
pub mod prior;
pub mod process;
pub mod scene;
pub mod world;

pub use impedance::{ImpedanceGains, ImpedanceTerms, Setpoint};
pub use noise::OuProcess;
pub use scene::Parts;

/// The parts of rapier the estimator's contact tests use, re-exported so that every crate uses
/// the one rapier build.
pub mod rapier3d_reexport {
    pub use rapier3d::math::Pose;
    pub use rapier3d::parry::query::contact as query_contact;
    pub use rapier3d::parry::query::distance as query_distance;
    pub use rapier3d::prelude::SharedShape;
}
pub use world::{World, WorldSnapshot, WorldState};
