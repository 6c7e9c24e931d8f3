//! What the robot's encoders report: the world's joint positions plus encoder noise, as a
//! `JointState`. Shared by the simulator process and every in-process (lockstep) runner.

use model::JointVector;
use rand::Rng;
use shm_types::{GroundTruth, JointState, JointStateFlags, MessageError, MessageKind, MsgHeader};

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

/// The ground truth of `world` for evaluation: object pose and velocity, true joint state. The
/// stamp is left 0 for the caller to set when it publishes.
pub fn ground_truth(world: &World, seq: u64, episode: u32) -> GroundTruth {
    let dof = world.robot().dof();
    let pose = world.object_pose();
    let (linvel, angvel) = world.object_velocity();
    let q = world.robot_q();
    let qd = world.robot_qd();
    let mut truth = GroundTruth::zeroed();
    truth.header = MsgHeader::new(MessageKind::GroundTruth, seq, 0);
    truth.episode = episode;
    truth.n_joints = dof as u32;
    truth
        .object_position_m
        .copy_from_slice(pose.translation.vector.as_slice());
    let quaternion = pose.rotation.quaternion();
    truth.object_orientation_wxyz = [quaternion.w, quaternion.i, quaternion.j, quaternion.k];
    truth.object_linvel_m_s.copy_from_slice(linvel.as_slice());
    truth.object_angvel_rad_s.copy_from_slice(angvel.as_slice());
    truth.q_true_rad[..dof].copy_from_slice(&q.as_slice()[..dof]);
    truth.qd_true_rad_s[..dof].copy_from_slice(&qd.as_slice()[..dof]);
    truth
}
