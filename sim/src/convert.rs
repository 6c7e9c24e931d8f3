//! Conversions between the model's f64 nalgebra types and rapier's f32 glam types.

use model::Shape;
use nalgebra::{Isometry3, Matrix3, UnitQuaternion, Vector3};
use rapier3d::math::{Matrix, Pose, Vector};
use rapier3d::prelude::SharedShape;

/// An f64 isometry as a rapier pose.
pub fn pose(iso: &Isometry3<f64>) -> Pose {
    Pose::from(iso.cast::<f32>())
}

/// A rapier pose as an f64 isometry.
pub fn isometry(pose: &Pose) -> Isometry3<f64> {
    Isometry3::<f32>::from(*pose).cast::<f64>()
}

/// An f64 vector as a rapier vector.
pub fn vector(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

/// A rapier vector as an f64 vector.
pub fn vector3(v: Vector) -> Vector3<f64> {
    Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

/// An f64 matrix as a rapier matrix.
pub fn matrix(m: &Matrix3<f64>) -> Matrix {
    let c = |j: usize| Vector::new(m[(0, j)] as f32, m[(1, j)] as f32, m[(2, j)] as f32);
    Matrix::from_cols(c(0), c(1), c(2))
}

/// A rapier pose's rotation as an f64 unit quaternion.
pub fn rotation(pose: &Pose) -> UnitQuaternion<f64> {
    isometry(pose).rotation
}

/// The rapier shape of a model primitive, and the pose of that shape in the primitive's frame
/// (parry's cylinder runs along y; ours, like URDF's, along z).
pub fn shape(shape: &Shape) -> (SharedShape, Isometry3<f64>) {
    let identity = Isometry3::identity();
    match *shape {
        Shape::Box { half_extents_m: h } => (
            SharedShape::cuboid(h.x as f32, h.y as f32, h.z as f32),
            identity,
        ),
        Shape::Cylinder {
            radius_m,
            half_length_m,
        } => (
            SharedShape::cylinder(half_length_m as f32, radius_m as f32),
            Isometry3::from_parts(
                nalgebra::Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
            ),
        ),
        Shape::Capsule {
            radius_m,
            half_length_m,
        } => (
            SharedShape::capsule_z(half_length_m as f32, radius_m as f32),
            identity,
        ),
        Shape::Sphere { radius_m } => (SharedShape::ball(radius_m as f32), identity),
    }
}
