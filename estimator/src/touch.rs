//! Can the arm touch a particle's object within the next step? A conservative test: bounding
//! spheres first, then parry's exact distance between the primitives.

use model::task::Task;
use model::{ChainPoses, RobotModel, Shape};
use nalgebra::{Isometry3, Point3};
use sim::convert;
use sim::rapier3d_reexport::{Pose, SharedShape, query_contact, query_distance};

/// One primitive with its pose in its body's frame and its bounding radius.
struct Primitive {
    shape: SharedShape,
    pose_body_shape: Isometry3<f64>,
    radius_m: f64,
}

impl Primitive {
    fn new(shape: &Shape, pose_body_primitive: &Isometry3<f64>) -> Self {
        let (shared, correction) = convert::shape(shape);
        Self {
            shape: shared,
            pose_body_shape: pose_body_primitive * correction,
            radius_m: bounding_radius(shape),
        }
    }

    fn centre(&self, pose_world_body: &Isometry3<f64>) -> Point3<f64> {
        pose_world_body * Point3::from(self.pose_body_shape.translation.vector)
    }
}

fn bounding_radius(shape: &Shape) -> f64 {
    match *shape {
        Shape::Box { half_extents_m } => half_extents_m.norm(),
        Shape::Cylinder {
            radius_m,
            half_length_m,
        } => radius_m.hypot(half_length_m),
        Shape::Capsule {
            radius_m,
            half_length_m,
        } => radius_m + half_length_m,
        Shape::Sphere { radius_m } => radius_m,
    }
}

/// The arm's and the object's primitives, built once.
pub struct TouchTest {
    links: Vec<Vec<Primitive>>,
    object: Vec<Primitive>,
}

impl TouchTest {
    /// The primitives of `robot`'s moving links and of `task`'s object.
    pub fn new(task: &Task, robot: &RobotModel) -> Self {
        let links = robot
            .links()
            .iter()
            .map(|link| {
                link.collisions
                    .iter()
                    .map(|c| Primitive::new(&c.shape, &c.pose_link_shape))
                    .collect()
            })
            .collect();
        let object = task
            .object
            .parts
            .iter()
            .map(|part| Primitive::new(&part.shape.shape(), &part.pose.isometry()))
            .collect();
        Self { links, object }
    }

    /// Whether any moving link at `poses` comes within `margin_m` of the object at
    /// `pose_world_object`.
    pub fn may_touch(
        &self,
        poses: &ChainPoses,
        pose_world_object: &Isometry3<f64>,
        margin_m: f64,
    ) -> bool {
        self.links.iter().enumerate().any(|(i, link)| {
            let pose_world_link = &poses.pose_world_link[i];
            link.iter().any(|l| {
                self.object
                    .iter()
                    .any(|o| self.within(l, pose_world_link, o, pose_world_object, margin_m))
            })
        })
    }

    /// How deep the moving links at `poses` reach into the object at `pose_world_object` (m):
    /// the deepest overlap of any pair of primitives, 0 if none overlaps. A pair parry cannot
    /// measure counts as infinitely deep, so that a move checked with it is refused.
    pub fn deepest_overlap_m(&self, poses: &ChainPoses, pose_world_object: &Isometry3<f64>) -> f64 {
        let mut deepest_m = 0.0_f64;
        for (link, pose_world_link) in self.links.iter().zip(&poses.pose_world_link) {
            for l in link {
                for o in &self.object {
                    let overlap_m = Self::overlap_m(l, pose_world_link, o, pose_world_object);
                    deepest_m = deepest_m.max(overlap_m);
                }
            }
        }
        deepest_m
    }

    fn overlap_m(
        link: &Primitive,
        pose_world_link: &Isometry3<f64>,
        object: &Primitive,
        pose_world_object: &Isometry3<f64>,
    ) -> f64 {
        if sphere_gap_m(link, pose_world_link, object, pose_world_object) > 0.0 {
            return 0.0;
        }
        let (a, b) = parry_poses(link, pose_world_link, object, pose_world_object);
        match query_contact(&a, link.shape.as_ref(), &b, object.shape.as_ref(), 0.0) {
            Ok(Some(contact)) => f64::from(-contact.dist).max(0.0),
            Ok(None) => 0.0,
            Err(_) => f64::INFINITY,
        }
    }

    fn within(
        &self,
        link: &Primitive,
        pose_world_link: &Isometry3<f64>,
        object: &Primitive,
        pose_world_object: &Isometry3<f64>,
        margin_m: f64,
    ) -> bool {
        if sphere_gap_m(link, pose_world_link, object, pose_world_object) > margin_m {
            return false;
        }
        let (a, b) = parry_poses(link, pose_world_link, object, pose_world_object);
        match query_distance(&a, link.shape.as_ref(), &b, object.shape.as_ref()) {
            Ok(found) => f64::from(found.distance) <= margin_m,
            // A pair parry cannot measure: assume it may touch.
            Err(_) => true,
        }
    }
}

/// The gap between the bounding spheres of `link` and `object` at their bodies' poses (m):
/// negative where they overlap, a lower bound on the primitives' distance.
fn sphere_gap_m(
    link: &Primitive,
    pose_world_link: &Isometry3<f64>,
    object: &Primitive,
    pose_world_object: &Isometry3<f64>,
) -> f64 {
    (link.centre(pose_world_link) - object.centre(pose_world_object)).norm()
        - link.radius_m
        - object.radius_m
}

/// The world poses of the two primitives' shapes, as parry takes them.
fn parry_poses(
    link: &Primitive,
    pose_world_link: &Isometry3<f64>,
    object: &Primitive,
    pose_world_object: &Isometry3<f64>,
) -> (Pose, Pose) {
    (
        convert::pose(&(pose_world_link * link.pose_body_shape)),
        convert::pose(&(pose_world_object * object.pose_body_shape)),
    )
}
