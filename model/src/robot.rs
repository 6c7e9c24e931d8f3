//! The serial-chain robot model built from a URDF.
//!
//! Loading walks the chain from the URDF's root link to the tool link. Links attached by fixed
//! joints are lumped into the moving link they hang from (inertials by the parallel-axis theorem,
//! collision primitives by their pose), so the model has exactly one link per moving joint.
//! Everything is sized at load; the kinematics and dynamics in [`crate::kinematics`] and
//! [`crate::dynamics`] allocate nothing.

use std::path::Path;

use nalgebra::{Isometry3, SMatrix, SVector, Unit, Vector3};

use crate::geometry::Inertial;
use crate::urdf::{UrdfCollision, UrdfError, UrdfJoint, UrdfJointKind, UrdfRobot};

/// Capacity of the joint vectors: the wire contract's joint capacity.
pub const MAX_DOF: usize = shm_types::MAX_JOINTS;

/// Joint-space vector. Entries past [`RobotModel::dof`] are zero.
pub type JointVector = SVector<f64, MAX_DOF>;
/// Joint-space matrix. Rows and columns past [`RobotModel::dof`] are zero, except the diagonal of
/// a mass matrix, which is one there so the matrix stays invertible.
pub type JointMatrix = SMatrix<f64, MAX_DOF, MAX_DOF>;
/// Geometric Jacobian, rows [linear velocity; angular velocity] in the world frame.
pub type Jacobian = SMatrix<f64, 6, MAX_DOF>;

/// Kind of a moving joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis (rad).
    Revolute,
    /// Translation along the axis (m).
    Prismatic,
}

/// Limits of one joint. Position limits are infinite for continuous joints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit (rad or m).
    pub lower: f64,
    /// Upper position limit (rad or m).
    pub upper: f64,
    /// Velocity limit (rad/s or m/s).
    pub velocity: f64,
    /// Effort limit (N·m or N).
    pub effort: f64,
    /// Acceleration limit (rad/s² or m/s²); URDF has none, so it is infinite until configured.
    pub acceleration: f64,
}

/// A moving joint of the chain.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// URDF joint name.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Pose of the joint frame in the frame of the previous moving link (or the base) at q = 0.
    pub pose_parent_joint: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Limits.
    pub limits: JointLimits,
    /// Reflected rotor inertia added to the mass matrix diagonal (kg·m²); 0 unless configured.
    pub armature_kgm2: f64,
}

/// A link of the model with everything rigidly attached to it.
#[derive(Clone, Debug, PartialEq)]
pub struct Link {
    /// URDF name of the link whose frame this is.
    pub name: String,
    /// Lumped inertial in the link frame.
    pub inertial: Inertial,
    /// Lumped collision primitives in the link frame.
    pub collisions: Vec<UrdfCollision>,
}

/// A rigid tool or payload on the tool link (a held peg, a gripper), in the tool link frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ToolAttachment {
    /// Pose of the tool centre point in the tool link frame.
    pub pose_flange_tcp: Isometry3<f64>,
    /// Inertial of the payload in the tool link frame.
    pub inertial: Inertial,
    /// Collision primitives of the payload in the tool link frame.
    pub collisions: Vec<UrdfCollision>,
}

/// Why a robot model could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The URDF itself is invalid.
    #[error(transparent)]
    Urdf(#[from] UrdfError),
    /// The URDF does not describe a usable serial chain.
    #[error("{file}: {message}")]
    Structure {
        /// The URDF file.
        file: String,
        /// What is wrong.
        message: String,
    },
}

/// A serial-chain manipulator: fixed base, `dof` moving joints, and a tool frame.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotModel {
    /// `<robot name>` of the URDF.
    pub name: String,
    pub(crate) base: Link,
    pub(crate) links: Vec<Link>,
    pub(crate) joints: Vec<Joint>,
    /// Pose of the tool link frame in the last moving link's frame.
    pub(crate) pose_last_flange: Isometry3<f64>,
    /// Pose of the tool centre point in the tool link frame.
    pub(crate) pose_flange_tcp: Isometry3<f64>,
    pub(crate) pose_world_base: Isometry3<f64>,
    pub(crate) gravity_world_m_s2: Vector3<f64>,
}

/// Standard gravity along −z of the world frame.
pub const STANDARD_GRAVITY_M_S2: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

impl RobotModel {
    /// Loads the chain from the URDF's root link to `tool_link` (the flange, usually).
    pub fn from_urdf_file(path: &Path, tool_link: &str) -> Result<Self, ModelError> {
        Self::from_urdf(&UrdfRobot::from_file(path)?, tool_link)
    }

    /// Builds the chain from the root link of `urdf` to `tool_link`.
    pub fn from_urdf(urdf: &UrdfRobot, tool_link: &str) -> Result<Self, ModelError> {
        ChainBuilder::new(urdf)?.build(tool_link)
    }

    /// Number of moving joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The moving joints, base to tool.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The moving links, one per joint.
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// The fixed base link.
    pub fn base(&self) -> &Link {
        &self.base
    }

    /// Pose of the robot base in the world.
    pub fn pose_world_base(&self) -> &Isometry3<f64> {
        &self.pose_world_base
    }

    /// Places the robot base in the world.
    pub fn set_pose_world_base(&mut self, pose: Isometry3<f64>) {
        self.pose_world_base = pose;
    }

    /// Gravity in the world frame (m/s²).
    pub fn gravity_world_m_s2(&self) -> &Vector3<f64> {
        &self.gravity_world_m_s2
    }

    /// Sets gravity in the world frame (m/s²).
    pub fn set_gravity_world_m_s2(&mut self, gravity: Vector3<f64>) {
        self.gravity_world_m_s2 = gravity;
    }

    /// Pose of the tool centre point in the tool link frame.
    pub fn pose_flange_tcp(&self) -> &Isometry3<f64> {
        &self.pose_flange_tcp
    }

    /// Pose of the tool link (flange) frame in the last moving link's frame.
    pub fn pose_last_flange(&self) -> &Isometry3<f64> {
        &self.pose_last_flange
    }

    /// Attaches a tool: sets the TCP and lumps the payload into the last link.
    pub fn attach_tool(&mut self, tool: &ToolAttachment) {
        self.pose_flange_tcp = tool.pose_flange_tcp;
        let pose_last_flange = self.pose_last_flange;
        if let Some(last) = self.links.last_mut() {
            last.inertial = last
                .inertial
                .combined(&tool.inertial.transformed(&pose_last_flange));
            last.collisions
                .extend(tool.collisions.iter().map(|c| UrdfCollision {
                    shape: c.shape,
                    pose_link_shape: pose_last_flange * c.pose_link_shape,
                }));
        }
    }

    /// Sets the acceleration limit of every joint (rad/s² or m/s²).
    pub fn set_acceleration_limits(&mut self, limits: &[f64]) -> Result<(), String> {
        self.set_per_joint(limits, "acceleration limits", |joint, v| {
            joint.limits.acceleration = v
        })
    }

    /// Sets the armature (reflected rotor inertia) of every joint (kg·m²).
    pub fn set_armature(&mut self, armature_kgm2: &[f64]) -> Result<(), String> {
        self.set_per_joint(armature_kgm2, "armature", |joint, v| {
            joint.armature_kgm2 = v
        })
    }

    fn set_per_joint(
        &mut self,
        values: &[f64],
        what: &str,
        mut apply: impl FnMut(&mut Joint, f64),
    ) -> Result<(), String> {
        if values.len() != self.dof() {
            return Err(format!(
                "{what}: {} values given, the robot has {} joints",
                values.len(),
                self.dof()
            ));
        }
        if let Some(i) = values.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(format!("{what}: value {i} must be finite and not negative"));
        }
        for (joint, value) in self.joints.iter_mut().zip(values) {
            apply(joint, *value);
        }
        Ok(())
    }

    /// A joint vector from a slice of `dof` values, zero-padded.
    pub fn joint_vector(&self, values: &[f64]) -> JointVector {
        let mut v = JointVector::zeros();
        for (dst, src) in v.iter_mut().zip(values.iter().take(self.dof())) {
            *dst = *src;
        }
        v
    }
}

/// Walks a URDF from its root to a tool link.
struct ChainBuilder<'a> {
    urdf: &'a UrdfRobot,
    root: &'a str,
}

impl<'a> ChainBuilder<'a> {
    fn new(urdf: &'a UrdfRobot) -> Result<Self, ModelError> {
        let builder = Self { urdf, root: "" };
        builder.check_names()?;
        let roots: Vec<&str> = urdf
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|name| urdf.parent_joint(name).is_none())
            .collect();
        match roots.as_slice() {
            [root] => Ok(Self { urdf, root }),
            _ => Err(builder.error(format!(
                "expected exactly one root link, found {}: {roots:?}",
                roots.len()
            ))),
        }
    }

    fn error(&self, message: String) -> ModelError {
        ModelError::Structure {
            file: self.urdf.file.display().to_string(),
            message,
        }
    }

    fn check_names(&self) -> Result<(), ModelError> {
        for (i, link) in self.urdf.links.iter().enumerate() {
            if self.urdf.links[..i].iter().any(|l| l.name == link.name) {
                return Err(self.error(format!("link `{}` is defined twice", link.name)));
            }
        }
        for (i, joint) in self.urdf.joints.iter().enumerate() {
            if self.urdf.joints[..i].iter().any(|j| j.name == joint.name) {
                return Err(self.error(format!("joint `{}` is defined twice", joint.name)));
            }
            for link in [&joint.parent, &joint.child] {
                if self.urdf.link(link).is_none() {
                    return Err(self.error(format!(
                        "joint `{}` (line {}) names link `{link}`, which does not exist",
                        joint.name, joint.line
                    )));
                }
            }
            if self.urdf.joints[..i].iter().any(|j| j.child == joint.child) {
                return Err(self.error(format!("link `{}` has two parent joints", joint.child)));
            }
        }
        Ok(())
    }

    /// Joints from the root to `tool_link`, in order.
    fn path_to(&self, tool_link: &str) -> Result<Vec<&'a UrdfJoint>, ModelError> {
        if self.urdf.link(tool_link).is_none() {
            return Err(self.error(format!("tool link `{tool_link}` does not exist")));
        }
        let mut path = Vec::new();
        let mut link = tool_link;
        while let Some(joint) = self.urdf.parent_joint(link) {
            if path.len() > self.urdf.joints.len() {
                return Err(self.error("the joints form a cycle".to_string()));
            }
            path.push(joint);
            link = &joint.parent;
        }
        path.reverse();
        Ok(path)
    }

    fn build(&self, tool_link: &str) -> Result<RobotModel, ModelError> {
        let path = self.path_to(tool_link)?;
        let on_path = |link: &str| link == self.root || path.iter().any(|j| j.child == link);
        let mut chain = RobotModel {
            name: self.urdf.name.clone(),
            base: self.lump_start(self.root),
            links: Vec::new(),
            joints: Vec::new(),
            pose_last_flange: Isometry3::identity(),
            pose_flange_tcp: Isometry3::identity(),
            pose_world_base: Isometry3::identity(),
            gravity_world_m_s2: STANDARD_GRAVITY_M_S2,
        };
        let mut pending = Isometry3::identity();
        self.lump_branches(self.root, &pending, &on_path, current_link(&mut chain))?;
        for joint in &path {
            if joint.kind == UrdfJointKind::Fixed {
                pending *= joint.origin;
                self.lump_into(&joint.child, &pending, current_link(&mut chain));
            } else {
                chain
                    .joints
                    .push(self.moving_joint(joint, pending * joint.origin)?);
                chain.links.push(self.lump_start(&joint.child));
                pending = Isometry3::identity();
            }
            self.lump_branches(&joint.child, &pending, &on_path, current_link(&mut chain))?;
        }
        if chain.joints.is_empty() || chain.joints.len() > MAX_DOF {
            return Err(self.error(format!(
                "the chain to `{tool_link}` has {} moving joints; 1 to {MAX_DOF} are supported",
                chain.joints.len()
            )));
        }
        chain.pose_last_flange = pending;
        Ok(chain)
    }

    fn moving_joint(
        &self,
        joint: &UrdfJoint,
        pose_parent_joint: Isometry3<f64>,
    ) -> Result<Joint, ModelError> {
        let kind = match joint.kind {
            UrdfJointKind::Prismatic => JointKind::Prismatic,
            _ => JointKind::Revolute,
        };
        let limit = joint.limit.ok_or_else(|| {
            self.error(format!(
                "joint `{}` (line {}) needs a <limit> with effort and velocity",
                joint.name, joint.line
            ))
        })?;
        Ok(Joint {
            name: joint.name.clone(),
            kind,
            pose_parent_joint,
            axis: joint.axis,
            limits: JointLimits {
                lower: limit.lower,
                upper: limit.upper,
                velocity: limit.velocity,
                effort: limit.effort,
                acceleration: f64::INFINITY,
            },
            armature_kgm2: 0.0,
        })
    }

    /// A model link holding `name`'s own inertial and collisions.
    fn lump_start(&self, name: &str) -> Link {
        let mut link = Link {
            name: name.to_string(),
            inertial: Inertial::zero(),
            collisions: Vec::new(),
        };
        self.lump_into(name, &Isometry3::identity(), &mut link);
        link
    }

    /// Adds `name`'s inertial and collisions, placed at `pose`, to `target`.
    fn lump_into(&self, name: &str, pose: &Isometry3<f64>, target: &mut Link) {
        let Some(link) = self.urdf.link(name) else {
            return;
        };
        if let Some(inertial) = &link.inertial {
            target.inertial = target.inertial.combined(&inertial.transformed(pose));
        }
        target
            .collisions
            .extend(link.collisions.iter().map(|c| UrdfCollision {
                shape: c.shape,
                pose_link_shape: pose * c.pose_link_shape,
            }));
    }

    /// Lumps every fixed subtree hanging off `name` but not on the chain into `target`.
    fn lump_branches(
        &self,
        name: &str,
        pose: &Isometry3<f64>,
        on_path: &dyn Fn(&str) -> bool,
        target: &mut Link,
    ) -> Result<(), ModelError> {
        for joint in self.urdf.joints.iter().filter(|j| j.parent == name) {
            if on_path(&joint.child) {
                continue;
            }
            if joint.kind != UrdfJointKind::Fixed {
                return Err(self.error(format!(
                    "joint `{}` (line {}) moves but is off the chain from `{}` to the tool link; only serial chains are supported",
                    joint.name, joint.line, self.root
                )));
            }
            let child_pose = pose * joint.origin;
            self.lump_into(&joint.child, &child_pose, target);
            self.lump_branches(&joint.child, &child_pose, on_path, target)?;
        }
        Ok(())
    }
}

/// The link new fixed parts attach to: the last moving link, or the base.
fn current_link(chain: &mut RobotModel) -> &mut Link {
    match chain.links.last_mut() {
        Some(link) => link,
        None => &mut chain.base,
    }
}
