//! Forward kinematics, the geometric Jacobian and J̇q̇. Nothing here allocates.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3, Vector6};

use crate::robot::{Jacobian, JointKind, JointVector, MAX_DOF, RobotModel};

/// World poses of every moving link, and the joint axes, for one configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainPoses {
    /// Number of valid entries.
    pub dof: usize,
    /// World pose of each moving link frame.
    pub pose_world_link: [Isometry3<f64>; MAX_DOF],
    /// World unit axis of each joint.
    pub axis_world: [Vector3<f64>; MAX_DOF],
    /// World position of each joint frame's origin (a point on the axis).
    pub origin_world_m: [Point3<f64>; MAX_DOF],
    /// World pose of the tool centre point.
    pub pose_world_tcp: Isometry3<f64>,
    /// World pose of the tool link (flange) frame.
    pub pose_world_flange: Isometry3<f64>,
}

impl RobotModel {
    /// Forward kinematics of every link and of the tool at `q`.
    pub fn forward(&self, q: &JointVector) -> ChainPoses {
        let mut poses = ChainPoses {
            dof: self.dof(),
            pose_world_link: [Isometry3::identity(); MAX_DOF],
            axis_world: [Vector3::zeros(); MAX_DOF],
            origin_world_m: [Point3::origin(); MAX_DOF],
            pose_world_tcp: Isometry3::identity(),
            pose_world_flange: Isometry3::identity(),
        };
        let mut pose_world_parent = self.pose_world_base;
        for (i, joint) in self.joints.iter().enumerate() {
            let pose_world_joint = pose_world_parent * joint.pose_parent_joint;
            let axis = pose_world_joint.rotation * joint.axis.into_inner();
            poses.axis_world[i] = axis;
            poses.origin_world_m[i] = Point3::from(pose_world_joint.translation.vector);
            let motion = match joint.kind {
                JointKind::Revolute => Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(&joint.axis, q[i]),
                ),
                JointKind::Prismatic => Isometry3::from_parts(
                    Translation3::from(joint.axis.into_inner() * q[i]),
                    UnitQuaternion::identity(),
                ),
            };
            pose_world_parent = pose_world_joint * motion;
            poses.pose_world_link[i] = pose_world_parent;
        }
        poses.pose_world_flange = pose_world_parent * self.pose_last_flange;
        poses.pose_world_tcp = poses.pose_world_flange * self.pose_flange_tcp;
        poses
    }

    /// Geometric Jacobian of a point fixed to link `link` (0-based moving link index), at world
    /// position `point`: columns up to `link` are non-zero.
    pub fn point_jacobian(&self, poses: &ChainPoses, link: usize, point: &Point3<f64>) -> Jacobian {
        let mut jacobian = Jacobian::zeros();
        for (j, joint) in self.joints.iter().enumerate().take(link + 1) {
            let z = poses.axis_world[j];
            let (linear, angular) = match joint.kind {
                JointKind::Revolute => (z.cross(&(point - poses.origin_world_m[j])), z),
                JointKind::Prismatic => (z, Vector3::zeros()),
            };
            jacobian.fixed_view_mut::<3, 1>(0, j).copy_from(&linear);
            jacobian.fixed_view_mut::<3, 1>(3, j).copy_from(&angular);
        }
        jacobian
    }

    /// Geometric Jacobian of the tool centre point: [v; ω] = J q̇, world frame.
    pub fn tool_jacobian(&self, poses: &ChainPoses) -> Jacobian {
        let tcp = Point3::from(poses.pose_world_tcp.translation.vector);
        self.point_jacobian(poses, self.dof() - 1, &tcp)
    }

    /// J̇ q̇ of the tool centre point: the tool's spatial acceleration at q̈ = 0, world frame,
    /// rows [linear; angular].
    pub fn tool_jdot_qdot(&self, poses: &ChainPoses, qd: &JointVector) -> Vector6<f64> {
        let tcp = Point3::from(poses.pose_world_tcp.translation.vector);
        let tcp_velocity = self.tool_jacobian(poses) * qd;
        let v_tcp = tcp_velocity.fixed_rows::<3>(0).into_owned();
        let mut omega_parent = Vector3::zeros();
        let mut v_parent_origin = Vector3::zeros();
        let mut origin_parent = Point3::from(self.pose_world_base.translation.vector);
        let mut acc_linear = Vector3::zeros();
        let mut acc_angular = Vector3::zeros();
        for (j, joint) in self.joints.iter().enumerate() {
            let z = poses.axis_world[j];
            let o = poses.origin_world_m[j];
            // The axis and its origin are fixed in the parent link, which moves with ω_parent.
            let z_dot = omega_parent.cross(&z);
            let o_dot = v_parent_origin + omega_parent.cross(&(o - origin_parent));
            match joint.kind {
                JointKind::Revolute => {
                    acc_linear += (z_dot.cross(&(tcp - o)) + z.cross(&(v_tcp - o_dot))) * qd[j];
                    acc_angular += z_dot * qd[j];
                    omega_parent += z * qd[j];
                    v_parent_origin = o_dot;
                }
                JointKind::Prismatic => {
                    acc_linear += z_dot * qd[j];
                    v_parent_origin = o_dot + z * qd[j];
                }
            }
            origin_parent = o;
        }
        let mut out = Vector6::zeros();
        out.fixed_rows_mut::<3>(0).copy_from(&acc_linear);
        out.fixed_rows_mut::<3>(3).copy_from(&acc_angular);
        out
    }
}
