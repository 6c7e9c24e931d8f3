//! Joint-space mass matrix M(q) and gravity torques g(q). Nothing here allocates.
//!
//! Both are sums over links of the centre-of-mass Jacobians:
//! M(q) = Σᵢ mᵢ Jᵥᵢᵀ Jᵥᵢ + J_ωᵢᵀ Rᵢ Iᵢ Rᵢᵀ J_ωᵢ (+ armature on the diagonal), and
//! g(q) = −Σᵢ mᵢ Jᵥᵢᵀ g_world, the torque that holds the arm still against gravity.

use nalgebra::{Matrix3, Point3};

use crate::kinematics::ChainPoses;
use crate::robot::{Jacobian, JointMatrix, JointVector, RobotModel};

impl RobotModel {
    /// The joint-space mass matrix at the configuration of `poses`, including joint armature.
    /// Its diagonal is 1 past [`RobotModel::dof`] so that it stays invertible.
    pub fn mass_matrix(&self, poses: &ChainPoses) -> JointMatrix {
        let mut mass = JointMatrix::zeros();
        for (i, link) in self.links.iter().enumerate() {
            let (jacobian, rotation) = self.com_jacobian(poses, i);
            let jv = jacobian.fixed_rows::<3>(0);
            let jw = jacobian.fixed_rows::<3>(3);
            let inertia_world: Matrix3<f64> =
                rotation * link.inertial.inertia_kgm2 * rotation.transpose();
            mass += jv.transpose() * jv * link.inertial.mass_kg;
            mass += jw.transpose() * inertia_world * jw;
        }
        for (i, joint) in self.joints.iter().enumerate() {
            mass[(i, i)] += joint.armature_kgm2;
        }
        for i in self.dof()..mass.nrows() {
            mass[(i, i)] = 1.0;
        }
        mass
    }

    /// Gravity torques g(q) at the configuration of `poses` (N·m or N).
    pub fn gravity_torques(&self, poses: &ChainPoses) -> JointVector {
        let mut tau = JointVector::zeros();
        for (i, link) in self.links.iter().enumerate() {
            let (jacobian, _) = self.com_jacobian(poses, i);
            let weight = -self.gravity_world_m_s2 * link.inertial.mass_kg;
            tau += jacobian.fixed_rows::<3>(0).transpose() * weight;
        }
        tau
    }

    /// Jacobian of link `i`'s centre of mass, and the link's world rotation matrix.
    fn com_jacobian(&self, poses: &ChainPoses, i: usize) -> (Jacobian, Matrix3<f64>) {
        let pose = &poses.pose_world_link[i];
        let com_world = pose * Point3::from(self.links[i].inertial.com_m);
        let rotation = pose.rotation.to_rotation_matrix().into_inner();
        (self.point_jacobian(poses, i, &com_world), rotation)
    }
}
