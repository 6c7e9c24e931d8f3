//! What the robot's encoders report: the world's joint positions plus encoder noise, as a
//! `JointState`. Shared by the simulator process and every in-process (lockstep) runner.

use model::JointVector;
use rand::Rng;
use shm_types::{JointState, JointStateFlags, MessageError};

use crate::noise::add_encoder_noise;
use crate::world::World;

/// Identity of a state on its channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StateStamp {
    /// Sequence number.
    pub seq: u64,
    /// Hardware clock (ns).
    pub stamp_ns: u64,
    /// Episode number.
    pub episode: u32,
}

/// The measured joint state of `world`: positions with N(0, σ²) noise per joint, and the joint
/// torques if known.
pub fn joint_state(
    world: &World,
    stamp: StateStamp,
    sigma_rad: f64,
    tau_nm: Option<&JointVector>,
    rng: &mut impl Rng,
) -> Result<JointState, MessageError> {
    let dof = world.robot().dof();
    let q = add_encoder_noise(&world.robot_q(), dof, sigma_rad, rng);
    let tau = tau_nm.map(|t| &t.as_slice()[..dof]);
    let mut state = JointState::new(
        stamp.seq,
        stamp.stamp_ns,
        stamp.episode,
        &q.as_slice()[..dof],
        tau,
    )?;
    state.flags |= JointStateFlags::SIMULATED;
    Ok(state)
}
