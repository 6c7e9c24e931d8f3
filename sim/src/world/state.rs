//! The compact state of a world: what a particle of the estimator holds.

use model::JointVector;
use nalgebra::{Isometry3, Vector3};

use super::World;
use crate::convert;
use crate::noise::Wrench;

/// The physical state of one world, without rapier's caches: the arm's joints, the object's
/// pose and twist, and the object's OU force noise. `Copy` and about 330 bytes.
///
/// Restoring it sets every body where it says; contact caches (warm-start impulses) stay what
/// they were, so a restored world steps like the original only up to the solver's tolerance,
/// unlike a [`super::WorldSnapshot`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldState {
    /// Joint positions (rad or m).
    pub q_rad: JointVector,
    /// Joint velocities (rad/s or m/s).
    pub qd_rad_s: JointVector,
    /// Object pose in the world.
    pub pose_world_object: Isometry3<f64>,
    /// Object linear velocity, world frame (m/s).
    pub object_linvel_m_s: Vector3<f64>,
    /// Object angular velocity, world frame (rad/s).
    pub object_angvel_rad_s: Vector3<f64>,
    /// Current OU wrench on the object [force (N); torque (N·m)], world frame.
    pub object_wrench: Wrench,
}

impl World {
    /// The compact state.
    pub fn state(&self) -> WorldState {
        let (object_linvel_m_s, object_angvel_rad_s) = self.object_velocity();
        WorldState {
            q_rad: self.robot_q(),
            qd_rad_s: self.robot_qd(),
            pose_world_object: self.object_pose(),
            object_linvel_m_s,
            object_angvel_rad_s,
            object_wrench: self.ours.object_wrench,
        }
    }

    /// Sets every body to `state`, and wakes the object.
    pub fn set_state(&mut self, state: &WorldState) {
        self.set_robot_state(&state.q_rad, &state.qd_rad_s);
        let body = &mut self.physics.bodies[self.handles.object];
        body.set_position(convert::pose(&state.pose_world_object), true);
        body.set_linvel(convert::vector(&state.object_linvel_m_s), true);
        body.set_angvel(convert::vector(&state.object_angvel_rad_s), true);
        self.ours.object_wrench = state.object_wrench;
    }
}
