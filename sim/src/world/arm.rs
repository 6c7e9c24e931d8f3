//! The arm inside the world: reading and setting its joints, and applying the impedance law.
//! In a world without the arm ([`World::object_only`]) these read zero and do nothing.

use model::{ChainPoses, JointKind, JointVector, MAX_DOF};
use nalgebra::Isometry3;
use rapier3d::prelude::*;

use super::World;
use crate::convert;
use crate::impedance::{ImpedanceTerms, Setpoint, impedance_terms};
use crate::scene::ArmHandles;

impl World {
    /// Evaluates the impedance law at the current configuration and applies it: springs and
    /// damping inside the multibody, the feed-forward as torque pairs on the links.
    pub(super) fn apply_impedance(&mut self, setpoint: &Setpoint) -> ImpedanceTerms {
        let Some(arm) = self.handles.arm else {
            return ImpedanceTerms {
                stiffness: JointVector::zeros(),
                damping: JointVector::zeros(),
                feedforward_nm: JointVector::zeros(),
            };
        };
        let poses = self.robot.forward(&self.robot_q());
        let terms = impedance_terms(&self.robot, &poses, &self.gains, setpoint);
        self.set_springs_and_damping(&arm, &terms, setpoint);
        self.apply_feedforward(&arm, &terms, &poses);
        terms
    }

    fn set_springs_and_damping(
        &mut self,
        arm: &ArmHandles,
        terms: &ImpedanceTerms,
        setpoint: &Setpoint,
    ) {
        let multibody = self
            .physics
            .multibodies
            .get_multibody_mut(arm.multibody)
            .expect("the arm's multibody exists for the world's lifetime");
        for i in 0..self.robot.dof() {
            let link = multibody
                .link_mut(arm.link_ids[i])
                .expect("arm link exists");
            link.joint.set_spring(
                arm.spatial_axis[i],
                terms.stiffness[i] as f32,
                setpoint.q_rad[i] as f32,
            );
            multibody.damping_mut()[arm.dof_index[i]] = terms.damping[i] as f32;
        }
    }

    fn apply_feedforward(&mut self, arm: &ArmHandles, terms: &ImpedanceTerms, poses: &ChainPoses) {
        let dof = self.robot.dof();
        for handle in std::iter::once(arm.base).chain(arm.links[..dof].iter().copied()) {
            let body = &mut self.physics.bodies[handle];
            body.reset_forces(false);
            body.reset_torques(false);
        }
        for (i, joint) in self.robot.joints().iter().enumerate() {
            let parent = if i == 0 { arm.base } else { arm.links[i - 1] };
            let generalized = convert::vector(&(poses.axis_world[i] * terms.feedforward_nm[i]));
            match joint.kind {
                JointKind::Revolute => {
                    self.physics.bodies[arm.links[i]].add_torque(generalized, true);
                    self.physics.bodies[parent].add_torque(-generalized, true);
                }
                JointKind::Prismatic => {
                    let at = convert::vector(&poses.origin_world_m[i].coords);
                    self.physics.bodies[arm.links[i]].add_force_at_point(generalized, at, true);
                    self.physics.bodies[parent].add_force_at_point(-generalized, at, true);
                }
            }
        }
    }

    fn multibody(&self, arm: &ArmHandles) -> &Multibody {
        &self.physics.multibodies[arm.multibody]
    }

    /// True joint positions (rad or m).
    pub fn robot_q(&self) -> JointVector {
        let mut q = JointVector::zeros();
        if let Some(arm) = &self.handles.arm {
            let multibody = self.multibody(arm);
            for i in 0..self.robot.dof() {
                let link = multibody.link(arm.link_ids[i]).expect("arm link exists");
                q[i] = f64::from(link.joint.coords()[arm.spatial_axis[i]]);
            }
        }
        q
    }

    /// True joint velocities (rad/s or m/s).
    pub fn robot_qd(&self) -> JointVector {
        let mut qd = JointVector::zeros();
        if let Some(arm) = &self.handles.arm {
            let velocities = self.multibody(arm).generalized_velocity();
            for i in 0..self.robot.dof() {
                qd[i] = f64::from(velocities[arm.dof_index[i]]);
            }
        }
        qd
    }

    /// Puts the arm at `q` with velocity `qd`, leaving everything else as it is.
    pub fn set_robot_state(&mut self, q: &JointVector, qd: &JointVector) {
        let Some(arm) = self.handles.arm else {
            return;
        };
        let current = self.robot_q();
        let dof = self.robot.dof();
        let physics = &mut self.physics;
        let multibody = physics
            .multibodies
            .get_multibody_mut(arm.multibody)
            .expect("the arm's multibody exists for the world's lifetime");
        // The fixed base has no DoF, so the multibody has exactly `dof` coordinates.
        let mut displacement = [0.0f32; MAX_DOF];
        for i in 0..dof {
            displacement[arm.dof_index[i]] = (q[i] - current[i]) as f32;
        }
        multibody.apply_displacements(&displacement[..multibody.ndofs()]);
        let mut velocity = multibody.generalized_velocity_mut();
        for i in 0..dof {
            velocity[arm.dof_index[i]] = qd[i] as f32;
        }
        multibody.forward_kinematics(&physics.bodies, false);
        multibody.update_rigid_bodies(&mut physics.bodies, true);
    }

    /// World pose of moving link `i`'s body, as rapier holds it (the identity without an arm).
    pub fn link_pose(&self, i: usize) -> Isometry3<f64> {
        match &self.handles.arm {
            Some(arm) => convert::isometry(self.physics.bodies[arm.links[i]].position()),
            None => Isometry3::identity(),
        }
    }
}
