//! Builds the rapier scene of a task: the arm as a multibody, the fixtures, the object.
//! Setup only: everything here allocates.

use model::task::{ObjectSpec, Task};
use model::{Inertial, JointKind, JointVector, Link, MAX_DOF, RobotModel};
use rapier3d::prelude::*;

use crate::convert;

/// Every state set of the rapier world. Cloning it is a full, exact snapshot.
#[derive(Clone)]
pub struct Physics {
    pub(crate) bodies: RigidBodySet,
    pub(crate) colliders: ColliderSet,
    pub(crate) multibodies: MultibodyJointSet,
    pub(crate) impulse_joints: ImpulseJointSet,
    pub(crate) soft_bodies: SoftBodySet,
    pub(crate) islands: IslandManager,
    pub(crate) broad_phase: DefaultBroadPhase,
    pub(crate) narrow_phase: NarrowPhase,
    pub(crate) ccd: CCDSolver,
}

/// Which parts of the task a world holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Parts {
    /// The arm, the fixtures and the object.
    Everything,
    /// The fixtures and the object: the object's motion when the arm cannot touch it.
    ObjectAndScene,
    /// The arm and the fixtures, with the object disabled: the arm's motion when it cannot touch
    /// the object.
    ArmAndScene,
}

/// Where the robot and the object live in the rapier sets.
#[derive(Clone, Copy, Debug)]
pub struct Handles {
    /// The arm, unless the world holds only the object and the scene.
    pub arm: Option<ArmHandles>,
    /// The manipulated object.
    pub object: RigidBodyHandle,
}

/// Where the arm lives in the rapier sets.
#[derive(Clone, Copy, Debug)]
pub struct ArmHandles {
    /// The fixed base body.
    pub base: RigidBodyHandle,
    /// One body per moving link (first `dof` entries valid).
    pub links: [RigidBodyHandle; MAX_DOF],
    /// The multibody holding the arm.
    pub multibody: MultibodyIndex,
    /// Multibody link id of each moving link.
    pub link_ids: [usize; MAX_DOF],
    /// Index of each joint's DoF in the multibody's generalized coordinates.
    pub dof_index: [usize; MAX_DOF],
    /// Axis (in rapier's 6-D spatial layout) of each joint's coordinate.
    pub spatial_axis: [usize; MAX_DOF],
}

/// Collision group of everything that is not part of the arm.
const SCENE_GROUP: Group = Group::GROUP_32;

/// Builds the scene with the robot at the task's initial configuration and the object at the
/// first prior mode's mean.
pub fn build(task: &Task, robot: &RobotModel, parts: Parts) -> (Physics, Handles) {
    let mut physics = Physics {
        bodies: RigidBodySet::new(),
        colliders: ColliderSet::new(),
        multibodies: MultibodyJointSet::new(),
        impulse_joints: ImpulseJointSet::new(),
        soft_bodies: SoftBodySet::new(),
        islands: IslandManager::new(),
        broad_phase: DefaultBroadPhase::default(),
        narrow_phase: NarrowPhase::new(),
        ccd: CCDSolver::new(),
    };
    let arm = match parts {
        Parts::Everything | Parts::ArmAndScene => Some(physics.add_arm(task, robot)),
        Parts::ObjectAndScene => None,
    };
    for fixture in &task.fixtures {
        physics.add_fixture(fixture);
    }
    let object = physics.add_object(&task.object, task);
    if parts == Parts::ArmAndScene {
        physics.bodies[object].set_enabled(false);
    }
    (physics, Handles { arm, object })
}

/// Collision groups of the base (entry 0) and of each moving link (entry i + 1): neighbours and
/// the task's ignored pairs do not collide; everything else does.
fn arm_groups(task: &Task, robot: &RobotModel) -> Vec<InteractionGroups> {
    let names: Vec<&str> = std::iter::once(robot.base().name.as_str())
        .chain(robot.links().iter().map(|l| l.name.as_str()))
        .collect();
    let bit = |i: usize| Group::from_bits_truncate(1 << i);
    (0..names.len())
        .map(|i| {
            let mut filter = Group::ALL;
            for j in [i.wrapping_sub(1), i + 1] {
                if j < names.len() {
                    filter.remove(bit(j));
                }
            }
            for [a, b] in &task.robot.collision_ignore {
                let other = if a == names[i] {
                    b
                } else if b == names[i] {
                    a
                } else {
                    continue;
                };
                if let Some(j) = names.iter().position(|n| n == other) {
                    filter.remove(bit(j));
                }
            }
            InteractionGroups::new(bit(i), filter, InteractionTestMode::And)
        })
        .collect()
}

impl Physics {
    fn add_arm(&mut self, task: &Task, robot: &RobotModel) -> ArmHandles {
        let groups = arm_groups(task, robot);
        let base = self.bodies.insert(
            RigidBodyBuilder::fixed()
                .pose(convert::pose(robot.pose_world_base()))
                .build(),
        );
        self.attach_link_colliders(base, robot.base(), groups[0], task.robot.friction);
        self.build_arm(task, robot, base, &groups)
    }

    fn build_arm(
        &mut self,
        task: &Task,
        robot: &RobotModel,
        base: RigidBodyHandle,
        groups: &[InteractionGroups],
    ) -> ArmHandles {
        let poses = robot.forward(&JointVector::zeros());
        let mut links = [base; MAX_DOF];
        let mut parent = base;
        for (i, (joint, link)) in robot.joints().iter().zip(robot.links()).enumerate() {
            let body = RigidBodyBuilder::dynamic()
                .pose(convert::pose(&poses.pose_world_link[i]))
                .additional_mass_properties(mass_properties(&link.inertial))
                .can_sleep(false)
                .build();
            let handle = self.bodies.insert(body);
            self.attach_link_colliders(handle, link, groups[i + 1], task.robot.friction);
            let joint_data = multibody_joint(joint.kind, joint);
            self.multibodies
                .insert(parent, handle, joint_data, true)
                .expect("a chain link always joins its multibody");
            links[i] = handle;
            parent = handle;
        }
        let link_id = |h: RigidBodyHandle| self.multibodies.rigid_body_link(h).copied();
        let root = link_id(links[0]).expect("the first link belongs to the multibody");
        // Forward kinematics settles the root type (fixed: no DoF), which fixes the assembly ids.
        let multibody = self
            .multibodies
            .get_multibody_mut(root.multibody)
            .expect("the multibody was just built");
        multibody.forward_kinematics(&self.bodies, true);
        multibody.update_rigid_bodies(&mut self.bodies, true);
        let multibody = &self.multibodies[root.multibody];
        let mut link_ids = [0; MAX_DOF];
        let mut dof_index = [0; MAX_DOF];
        let mut spatial_axis = [0; MAX_DOF];
        for (i, joint) in robot.joints().iter().enumerate() {
            let id = self
                .multibodies
                .rigid_body_link(links[i])
                .expect("every link belongs to the multibody")
                .id;
            link_ids[i] = id;
            dof_index[i] = multibody.link(id).expect("link exists").assembly_id();
            spatial_axis[i] = match joint.kind {
                JointKind::Revolute => 3,
                JointKind::Prismatic => 0,
            };
        }
        ArmHandles {
            base,
            links,
            multibody: root.multibody,
            link_ids,
            dof_index,
            spatial_axis,
        }
    }

    fn attach_link_colliders(
        &mut self,
        body: RigidBodyHandle,
        link: &Link,
        groups: InteractionGroups,
        friction: f64,
    ) {
        for collision in &link.collisions {
            let (shape, pose_primitive_shape) = convert::shape(&collision.shape);
            let collider = ColliderBuilder::new(shape)
                .position(convert::pose(
                    &(collision.pose_link_shape * pose_primitive_shape),
                ))
                .density(0.0)
                .friction(friction as f32)
                .collision_groups(groups)
                .build();
            self.colliders
                .insert_with_parent(collider, body, &mut self.bodies);
        }
    }

    fn add_fixture(&mut self, fixture: &model::task::BodySpec) {
        let body = self.bodies.insert(
            RigidBodyBuilder::fixed()
                .pose(convert::pose(&fixture.pose.isometry()))
                .build(),
        );
        let (shape, pose_primitive_shape) = convert::shape(&fixture.shape.shape());
        let collider = ColliderBuilder::new(shape)
            .position(convert::pose(&pose_primitive_shape))
            .friction(fixture.friction as f32)
            .collision_groups(InteractionGroups::new(
                SCENE_GROUP,
                Group::ALL,
                InteractionTestMode::And,
            ))
            .build();
        self.colliders
            .insert_with_parent(collider, body, &mut self.bodies);
    }

    fn add_object(&mut self, object: &ObjectSpec, task: &Task) -> RigidBodyHandle {
        let body = RigidBodyBuilder::dynamic()
            .pose(convert::pose(&task.prior.modes[0].mean.isometry()))
            .additional_mass_properties(mass_properties(&object.inertial()))
            .build();
        let handle = self.bodies.insert(body);
        for part in &object.parts {
            let (shape, pose_primitive_shape) = convert::shape(&part.shape.shape());
            let collider = ColliderBuilder::new(shape)
                .position(convert::pose(
                    &(part.pose.isometry() * pose_primitive_shape),
                ))
                .density(0.0)
                .friction(object.friction as f32)
                .restitution(object.restitution as f32)
                .collision_groups(InteractionGroups::new(
                    SCENE_GROUP,
                    Group::ALL,
                    InteractionTestMode::And,
                ))
                .build();
            self.colliders
                .insert_with_parent(collider, handle, &mut self.bodies);
        }
        handle
    }
}

/// rapier mass properties of a model inertial.
fn mass_properties(inertial: &Inertial) -> MassProperties {
    MassProperties::with_inertia_matrix(
        convert::vector(&inertial.com_m),
        inertial.mass_kg as f32,
        convert::matrix(&inertial.inertia_kgm2),
    )
}

/// A revolute or prismatic multibody joint whose coordinate is the model's joint coordinate.
///
/// Frame 1 (in the parent body) is the model's joint frame turned so that its x axis is the joint
/// axis; frame 2 (in the child body, whose frame is the joint frame at q = 0) is the same turn.
/// The child's pose relative to the parent is then `pose_parent_joint · motion(axis, q)`.
fn multibody_joint(kind: JointKind, joint: &model::Joint) -> GenericJoint {
    let axis = convert::vector(&joint.axis.into_inner());
    let x_to_axis = rapier3d::math::Rotation::from_rotation_arc(rapier3d::math::Vector::X, axis);
    let pose_parent_joint = convert::pose(&joint.pose_parent_joint);
    let frame1 = Pose::from_parts(
        pose_parent_joint.translation,
        pose_parent_joint.rotation * x_to_axis,
    );
    let frame2 = Pose::from_rotation(x_to_axis);
    let locked = match kind {
        JointKind::Revolute => JointAxesMask::LOCKED_REVOLUTE_AXES,
        JointKind::Prismatic => JointAxesMask::LOCKED_PRISMATIC_AXES,
    };
    GenericJointBuilder::new(locked)
        .local_frame1(frame1)
        .local_frame2(frame2)
        .contacts_enabled(false)
        .build()
}
