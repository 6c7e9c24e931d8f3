//! The task file: a TOML description of the scene, the robot, the noise and the prior.
//!
//! [`Task::load`] reads, parses and validates a file. Every error names the file, the field and
//! what was expected.

mod schema;
mod validate;

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Vector3};

pub use schema::{
    BodySpec, ControllersSpec, EncoderSpec, EpisodeSpec, GoalSpec, ObjectDimension,
    ObjectNoiseSpec, ObjectPartSpec, ObjectSpec, PhysicsSpec, PoseSpec, PriorModeSpec, PriorSpec,
    RobotSpec, SearchSpec, ShapeSpec, TASK_FORMAT_VERSION, TargetSpec, Task, ToolPartSpec,
    ToolSpec, TransitSpec,
};

use crate::geometry::{Inertial, Shape, pose_from_xyz_rpy};
use crate::robot::{ModelError, RobotModel, ToolAttachment};
use crate::urdf::UrdfCollision;

/// Why a task file was refused.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    /// The file could not be read.
    #[error("{}: cannot read the task file: {source}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not valid TOML, or does not match the schema (the message names the line,
    /// the key and the expected type).
    #[error("{}: {source}", file.display())]
    Parse {
        /// The file.
        file: PathBuf,
        /// The parser's error.
        source: toml::de::Error,
    },
    /// A field has a value outside its valid range.
    #[error("{}: field `{field}`: expected {expected}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// Dotted path of the field, e.g. `object.mass_kg`.
        field: String,
        /// What was expected.
        expected: String,
    },
    /// The robot's URDF could not be loaded.
    #[error("{}: field `robot.urdf`: {source}", file.display())]
    Robot {
        /// The task file.
        file: PathBuf,
        /// The model error, which names the URDF.
        source: ModelError,
    },
}

impl Task {
    /// Reads, parses and validates a task file.
    pub fn load(path: &Path) -> Result<Self, TaskError> {
        let text = std::fs::read_to_string(path).map_err(|source| TaskError::Read {
            file: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses and validates task text; `path` names it in errors and anchors relative paths.
    pub fn parse(text: &str, path: &Path) -> Result<Self, TaskError> {
        let mut task: Task = toml::from_str(text).map_err(|source| TaskError::Parse {
            file: path.to_path_buf(),
            source,
        })?;
        task.source = path.to_path_buf();
        task.validate()?;
        Ok(task)
    }

    /// A [`TaskError::Invalid`] for this file.
    pub fn invalid(&self, field: impl Into<String>, expected: impl Into<String>) -> TaskError {
        TaskError::Invalid {
            file: self.source.clone(),
            field: field.into(),
            expected: expected.into(),
        }
    }

    /// The URDF path, resolved against the task file's folder.
    pub fn urdf_path(&self) -> PathBuf {
        let folder = self.source.parent().unwrap_or_else(|| Path::new("."));
        folder.join(&self.robot.urdf)
    }

    /// Loads the robot model and configures it from the task: base pose, gravity, acceleration
    /// limits, armature and tool. Also checks the initial configuration against the limits.
    pub fn robot_model(&self) -> Result<RobotModel, TaskError> {
        let mut robot = RobotModel::from_urdf_file(&self.urdf_path(), &self.robot.tool_link)
            .map_err(|source| TaskError::Robot {
                file: self.source.clone(),
                source,
            })?;
        robot.set_pose_world_base(self.robot.base.isometry());
        robot.set_gravity_world_m_s2(Vector3::from(self.physics.gravity_m_s2));
        robot
            .set_acceleration_limits(&self.robot.acceleration_limits_rad_s2)
            .map_err(|e| self.invalid("robot.acceleration_limits_rad_s2", e))?;
        if let Some(armature) = &self.robot.armature_kgm2 {
            robot
                .set_armature(armature)
                .map_err(|e| self.invalid("robot.armature_kgm2", e))?;
        }
        if let Some(tool) = &self.robot.tool {
            robot.attach_tool(&tool.attachment());
        }
        self.check_against_robot(&robot)?;
        Ok(robot)
    }
}

impl EpisodeSpec {
    /// Physics steps per policy choice.
    pub fn steps_per_action(&self, dt_s: f64) -> u64 {
        (self.action_period_s / dt_s).round() as u64
    }
}

impl PoseSpec {
    /// The pose as an isometry.
    pub fn isometry(&self) -> Isometry3<f64> {
        pose_from_xyz_rpy(self.xyz_m, self.rpy_rad)
    }
}

impl ShapeSpec {
    /// The primitive it describes.
    pub fn shape(&self) -> Shape {
        match *self {
            Self::Box { half_extents_m } => Shape::Box {
                half_extents_m: Vector3::from(half_extents_m),
            },
            Self::Cylinder {
                radius_m,
                half_length_m,
            } => Shape::Cylinder {
                radius_m,
                half_length_m,
            },
            Self::Capsule {
                radius_m,
                half_length_m,
            } => Shape::Capsule {
                radius_m,
                half_length_m,
            },
            Self::Sphere { radius_m } => Shape::Sphere { radius_m },
        }
    }
}

impl ToolSpec {
    /// The TCP and the payload's inertial and collisions, in the tool link frame.
    pub fn attachment(&self) -> ToolAttachment {
        let mut inertial = Inertial::zero();
        let mut collisions = Vec::new();
        for part in &self.parts {
            let shape = part.shape.shape();
            let pose = part.pose.isometry();
            let solid = Inertial {
                mass_kg: part.mass_kg,
                com_m: Vector3::zeros(),
                inertia_kgm2: shape.solid_inertia(part.mass_kg),
            };
            inertial = inertial.combined(&solid.transformed(&pose));
            collisions.push(UrdfCollision {
                shape,
                pose_link_shape: pose,
            });
        }
        ToolAttachment {
            pose_flange_tcp: self.tcp.isometry(),
            inertial,
            collisions,
        }
    }
}

impl ObjectSpec {
    /// The object's inertial in its own frame, with the mass spread over the parts by volume.
    pub fn inertial(&self) -> Inertial {
        let total_volume: f64 = self.parts.iter().map(|p| p.shape.shape().volume_m3()).sum();
        self.parts.iter().fold(Inertial::zero(), |acc, part| {
            let shape = part.shape.shape();
            let mass_kg = self.mass_kg * shape.volume_m3() / total_volume;
            let solid = Inertial {
                mass_kg,
                com_m: Vector3::zeros(),
                inertia_kgm2: shape.solid_inertia(mass_kg),
            };
            acc.combined(&solid.transformed(&part.pose.isometry()))
        })
    }
}

impl EncoderSpec {
    /// The noise standard deviation in radians.
    pub fn sigma_rad(&self) -> f64 {
        self.sigma_deg.to_radians()
    }
}
