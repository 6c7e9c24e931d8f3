//! A strict reader for the URDF subset a manipulator model needs.
//!
//! Read: `<link>` with `<inertial>` and `<collision>` (box, cylinder, sphere, capsule), and
//! `<joint>` of type revolute, continuous, prismatic or fixed with `<origin>`, `<axis>`, `<limit>`
//! and `<dynamics>`. Visuals, transmissions and Gazebo tags are ignored. Anything malformed is an
//! error naming the file, the line and the element.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Unit, Vector3};
use roxmltree::Node;

use crate::geometry::{Inertial, Shape, pose_from_xyz_rpy};

/// Why a URDF file was refused.
#[derive(Debug, thiserror::Error)]
pub enum UrdfError {
    /// The file could not be read.
    #[error("{}: cannot read the URDF: {source}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not well-formed XML.
    #[error("{}: not well-formed XML: {source}", file.display())]
    Xml {
        /// The file.
        file: PathBuf,
        /// The parser's error, with its position.
        source: roxmltree::Error,
    },
    /// An element is missing, malformed or inconsistent.
    #[error("{}:{line}: <{element}>: {message}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// 1-based line of the element.
        line: u32,
        /// The element's tag (and name attribute, if any).
        element: String,
        /// What is wrong and what was expected.
        message: String,
    },
}

/// Kind of a URDF joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UrdfJointKind {
    /// Revolute with position limits.
    Revolute,
    /// Revolute without position limits.
    Continuous,
    /// Prismatic.
    Prismatic,
    /// Rigid connection.
    Fixed,
}

/// `<limit>` of a joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UrdfLimit {
    /// Lower position limit (rad or m).
    pub lower: f64,
    /// Upper position limit (rad or m).
    pub upper: f64,
    /// Effort limit (N·m or N).
    pub effort: f64,
    /// Velocity limit (rad/s or m/s).
    pub velocity: f64,
}

/// One collision primitive of a link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UrdfCollision {
    /// The primitive.
    pub shape: Shape,
    /// Pose of the primitive in the link frame.
    pub pose_link_shape: Isometry3<f64>,
}

/// A `<link>`.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfLink {
    /// Link name.
    pub name: String,
    /// Inertial in the link frame, if the link has one.
    pub inertial: Option<Inertial>,
    /// Collision primitives.
    pub collisions: Vec<UrdfCollision>,
    /// 1-based line in the file.
    pub line: u32,
}

/// A `<joint>`.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfJoint {
    /// Joint name.
    pub name: String,
    /// Joint kind.
    pub kind: UrdfJointKind,
    /// Parent link name.
    pub parent: String,
    /// Child link name.
    pub child: String,
    /// Pose of the child link frame in the parent link frame at q = 0.
    pub origin: Isometry3<f64>,
    /// Unit axis in the child (joint) frame.
    pub axis: Unit<Vector3<f64>>,
    /// Limits, required for revolute and prismatic joints.
    pub limit: Option<UrdfLimit>,
    /// Viscous damping from `<dynamics>` (N·m·s/rad), 0 if absent.
    pub damping: f64,
    /// Coulomb friction from `<dynamics>` (N·m), 0 if absent.
    pub friction: f64,
    /// 1-based line in the file.
    pub line: u32,
}

/// A parsed URDF robot.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfRobot {
    /// `<robot name>`.
    pub name: String,
    /// Links in file order.
    pub links: Vec<UrdfLink>,
    /// Joints in file order.
    pub joints: Vec<UrdfJoint>,
    /// The file it came from (or a label for text input).
    pub file: PathBuf,
}

impl UrdfRobot {
    /// Reads and parses a URDF file.
    pub fn from_file(path: &Path) -> Result<Self, UrdfError> {
        let text = std::fs::read_to_string(path).map_err(|source| UrdfError::Read {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_str(&text, path)
    }

    /// Parses URDF text; `file` names the source in errors.
    pub fn from_str(text: &str, file: &Path) -> Result<Self, UrdfError> {
        let doc = roxmltree::Document::parse(text).map_err(|source| UrdfError::Xml {
            file: file.to_path_buf(),
            source,
        })?;
        let reader = Reader { doc: &doc, file };
        let root = doc.root_element();
        if root.tag_name().name() != "robot" {
            return Err(reader.invalid(root, "the root element must be <robot>"));
        }
        let mut robot = UrdfRobot {
            name: root.attribute("name").unwrap_or("").to_string(),
            links: Vec::new(),
            joints: Vec::new(),
            file: file.to_path_buf(),
        };
        for node in root.children().filter(Node::is_element) {
            match node.tag_name().name() {
                "link" => robot.links.push(reader.link(node)?),
                "joint" => robot.joints.push(reader.joint(node)?),
                _ => {}
            }
        }
        Ok(robot)
    }

    /// The link called `name`.
    pub fn link(&self, name: &str) -> Option<&UrdfLink> {
        self.links.iter().find(|link| link.name == name)
    }

    /// The joint whose child is `link`.
    pub fn parent_joint(&self, link: &str) -> Option<&UrdfJoint> {
        self.joints.iter().find(|joint| joint.child == link)
    }
}

struct Reader<'a, 'input> {
    doc: &'a roxmltree::Document<'input>,
    file: &'a Path,
}

impl Reader<'_, '_> {
    fn invalid(&self, node: Node, message: impl Into<String>) -> UrdfError {
        let line = self.doc.text_pos_at(node.range().start).row;
        let element = match node.attribute("name") {
            Some(name) => format!("{} name=\"{name}\"", node.tag_name().name()),
            None => node.tag_name().name().to_string(),
        };
        UrdfError::Invalid {
            file: self.file.to_path_buf(),
            line,
            element,
            message: message.into(),
        }
    }

    fn line(&self, node: Node) -> u32 {
        self.doc.text_pos_at(node.range().start).row
    }

    fn name(&self, node: Node) -> Result<String, UrdfError> {
        match node.attribute("name") {
            Some(name) if !name.is_empty() => Ok(name.to_string()),
            _ => Err(self.invalid(node, "a non-empty `name` attribute is required")),
        }
    }

    fn child<'n, 'i>(&self, node: Node<'n, 'i>, tag: &str) -> Option<Node<'n, 'i>> {
        node.children()
            .find(|child| child.is_element() && child.tag_name().name() == tag)
    }

    fn required_child<'n, 'i>(
        &self,
        node: Node<'n, 'i>,
        tag: &str,
    ) -> Result<Node<'n, 'i>, UrdfError> {
        self.child(node, tag)
            .ok_or_else(|| self.invalid(node, format!("a <{tag}> element is required")))
    }

    fn number(&self, node: Node, attr: &str) -> Result<f64, UrdfError> {
        let text = node
            .attribute(attr)
            .ok_or_else(|| self.invalid(node, format!("attribute `{attr}` is required")))?;
        match text.trim().parse::<f64>() {
            Ok(value) if value.is_finite() => Ok(value),
            _ => Err(self.invalid(
                node,
                format!("attribute `{attr}` = \"{text}\" is not a finite number"),
            )),
        }
    }

    fn optional_number(&self, node: Node, attr: &str, default: f64) -> Result<f64, UrdfError> {
        match node.attribute(attr) {
            None => Ok(default),
            Some(_) => self.number(node, attr),
        }
    }

    fn triple(&self, node: Node, attr: &str, default: [f64; 3]) -> Result<[f64; 3], UrdfError> {
        let Some(text) = node.attribute(attr) else {
            return Ok(default);
        };
        let values: Vec<f64> = text
            .split_whitespace()
            .map(str::parse::<f64>)
            .collect::<Result<_, _>>()
            .map_err(|_| {
                self.invalid(
                    node,
                    format!("attribute `{attr}` = \"{text}\" is not three numbers"),
                )
            })?;
        match values.as_slice() {
            [x, y, z] if values.iter().all(|v| v.is_finite()) => Ok([*x, *y, *z]),
            _ => Err(self.invalid(
                node,
                format!("attribute `{attr}` = \"{text}\" must be three finite numbers"),
            )),
        }
    }

    fn origin(&self, parent: Node) -> Result<Isometry3<f64>, UrdfError> {
        match self.child(parent, "origin") {
            None => Ok(Isometry3::identity()),
            Some(origin) => Ok(pose_from_xyz_rpy(
                self.triple(origin, "xyz", [0.0; 3])?,
                self.triple(origin, "rpy", [0.0; 3])?,
            )),
        }
    }

    fn link(&self, node: Node) -> Result<UrdfLink, UrdfError> {
        let inertial = match self.child(node, "inertial") {
            Some(inertial) => Some(self.inertial(inertial)?),
            None => None,
        };
        let mut collisions = Vec::new();
        for collision in node
            .children()
            .filter(|c| c.is_element() && c.tag_name().name() == "collision")
        {
            collisions.push(UrdfCollision {
                shape: self.geometry(self.required_child(collision, "geometry")?)?,
                pose_link_shape: self.origin(collision)?,
            });
        }
        Ok(UrdfLink {
            name: self.name(node)?,
            inertial,
            collisions,
            line: self.line(node),
        })
    }

    fn inertial(&self, node: Node) -> Result<Inertial, UrdfError> {
        let mass = self.required_child(node, "mass")?;
        let mass_kg = self.number(mass, "value")?;
        if mass_kg < 0.0 {
            return Err(self.invalid(mass, "mass must not be negative"));
        }
        let inertia = self.required_child(node, "inertia")?;
        let get = |attr| self.number(inertia, attr);
        let (ixx, ixy, ixz) = (get("ixx")?, get("ixy")?, get("ixz")?);
        let (iyy, iyz, izz) = (get("iyy")?, get("iyz")?, get("izz")?);
        let tensor = Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
        if mass_kg > 0.0 && !is_physical_inertia(&tensor) {
            return Err(self.invalid(
                inertia,
                "the inertia tensor must be positive definite and satisfy the triangle inequality",
            ));
        }
        let in_inertial_frame = Inertial {
            mass_kg,
            com_m: Vector3::zeros(),
            inertia_kgm2: tensor,
        };
        Ok(in_inertial_frame.transformed(&self.origin(node)?))
    }

    fn geometry(&self, node: Node) -> Result<Shape, UrdfError> {
        let Some(shape) = node.children().find(Node::is_element) else {
            return Err(self.invalid(node, "a shape element is required"));
        };
        let parsed = match shape.tag_name().name() {
            "box" => {
                let size = self.triple(shape, "size", [f64::NAN; 3])?;
                Shape::Box {
                    half_extents_m: Vector3::from(size) * 0.5,
                }
            }
            "cylinder" => Shape::Cylinder {
                radius_m: self.number(shape, "radius")?,
                half_length_m: 0.5 * self.number(shape, "length")?,
            },
            "capsule" => Shape::Capsule {
                radius_m: self.number(shape, "radius")?,
                half_length_m: 0.5 * self.number(shape, "length")?,
            },
            "sphere" => Shape::Sphere {
                radius_m: self.number(shape, "radius")?,
            },
            "mesh" => {
                return Err(self.invalid(
                    shape,
                    "mesh collision geometry is not supported: approximate it with box, cylinder, sphere or capsule primitives",
                ));
            }
            other => return Err(self.invalid(shape, format!("unknown geometry <{other}>"))),
        };
        if !parsed.is_valid() {
            return Err(self.invalid(shape, "dimensions must be finite and positive"));
        }
        Ok(parsed)
    }

    fn joint(&self, node: Node) -> Result<UrdfJoint, UrdfError> {
        let kind = match node.attribute("type") {
            Some("revolute") => UrdfJointKind::Revolute,
            Some("continuous") => UrdfJointKind::Continuous,
            Some("prismatic") => UrdfJointKind::Prismatic,
            Some("fixed") => UrdfJointKind::Fixed,
            other => {
                return Err(self.invalid(
                    node,
                    format!(
                        "type {other:?} is not supported: expected revolute, continuous, prismatic or fixed"
                    ),
                ));
            }
        };
        let link_ref = |tag| -> Result<String, UrdfError> {
            let element = self.required_child(node, tag)?;
            match element.attribute("link") {
                Some(link) if !link.is_empty() => Ok(link.to_string()),
                _ => Err(self.invalid(element, "attribute `link` is required")),
            }
        };
        let axis_xyz = match self.child(node, "axis") {
            Some(axis) => self.triple(axis, "xyz", [1.0, 0.0, 0.0])?,
            None => [1.0, 0.0, 0.0],
        };
        let axis = Unit::try_new(Vector3::from(axis_xyz), 1e-9)
            .ok_or_else(|| self.invalid(node, "the joint axis must not be zero"))?;
        let (damping, friction) = match self.child(node, "dynamics") {
            Some(d) => (
                self.optional_number(d, "damping", 0.0)?,
                self.optional_number(d, "friction", 0.0)?,
            ),
            None => (0.0, 0.0),
        };
        Ok(UrdfJoint {
            name: self.name(node)?,
            kind,
            parent: link_ref("parent")?,
            child: link_ref("child")?,
            origin: self.origin(node)?,
            axis,
            limit: self.limit(node, kind)?,
            damping,
            friction,
            line: self.line(node),
        })
    }

    fn limit(&self, joint: Node, kind: UrdfJointKind) -> Result<Option<UrdfLimit>, UrdfError> {
        let needs_position = matches!(kind, UrdfJointKind::Revolute | UrdfJointKind::Prismatic);
        let Some(node) = self.child(joint, "limit") else {
            return if needs_position {
                Err(self.invalid(joint, "a <limit> element is required for this joint type"))
            } else {
                Ok(None)
            };
        };
        let (lower, upper) = if needs_position {
            (self.number(node, "lower")?, self.number(node, "upper")?)
        } else {
            (f64::NEG_INFINITY, f64::INFINITY)
        };
        let limit = UrdfLimit {
            lower,
            upper,
            effort: self.number(node, "effort")?,
            velocity: self.number(node, "velocity")?,
        };
        if lower >= upper {
            return Err(self.invalid(node, "`lower` must be below `upper`"));
        }
        if limit.effort <= 0.0 || limit.velocity <= 0.0 {
            return Err(self.invalid(node, "`effort` and `velocity` must be positive"));
        }
        Ok(Some(limit))
    }
}

/// Positive definite, and each principal moment at most the sum of the other two.
fn is_physical_inertia(tensor: &Matrix3<f64>) -> bool {
    let eigen = tensor.symmetric_eigen();
    let m = eigen.eigenvalues;
    let tolerance = 1e-9 * m.amax().max(1e-12);
    m.iter().all(|v| *v > 0.0)
        && m[0] <= m[1] + m[2] + tolerance
        && m[1] <= m[0] + m[2] + tolerance
        && m[2] <= m[0] + m[1] + tolerance
}
