//! Shapes, inertials and pose helpers shared by the robot model and the task file.

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

/// A primitive collision shape, centred at its frame's origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// Box with the given half extents along x, y, z (m).
    Box {
        /// Half extents (m).
        half_extents_m: Vector3<f64>,
    },
    /// Cylinder along the local z axis.
    Cylinder {
        /// Radius (m).
        radius_m: f64,
        /// Half of the length along z (m).
        half_length_m: f64,
    },
    /// Capsule along the local z axis: a cylinder of `2 · half_length_m` capped by hemispheres.
    Capsule {
        /// Radius (m).
        radius_m: f64,
        /// Half of the distance between the hemisphere centres (m).
        half_length_m: f64,
    },
    /// Sphere.
    Sphere {
        /// Radius (m).
        radius_m: f64,
    },
}

impl Shape {
    /// Volume of the shape (m³).
    pub fn volume_m3(&self) -> f64 {
        use std::f64::consts::PI;
        match *self {
            Self::Box { half_extents_m } => 8.0 * half_extents_m.product(),
            Self::Cylinder {
                radius_m,
                half_length_m,
            } => PI * radius_m * radius_m * 2.0 * half_length_m,
            Self::Capsule {
                radius_m,
                half_length_m,
            } => PI * radius_m * radius_m * (2.0 * half_length_m + 4.0 / 3.0 * radius_m),
            Self::Sphere { radius_m } => 4.0 / 3.0 * PI * radius_m.powi(3),
        }
    }

    /// Whether every dimension is finite and positive (lengths of capsules may be zero).
    pub fn is_valid(&self) -> bool {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        match *self {
            Self::Box { half_extents_m } => half_extents_m.iter().all(|v| positive(*v)),
            Self::Cylinder {
                radius_m,
                half_length_m,
            } => positive(radius_m) && positive(half_length_m),
            Self::Capsule {
                radius_m,
                half_length_m,
            } => positive(radius_m) && half_length_m.is_finite() && half_length_m >= 0.0,
            Self::Sphere { radius_m } => positive(radius_m),
        }
    }

    /// Rotational inertia about the centre, in the shape frame, of a solid of uniform density
    /// and mass `mass_kg`.
    pub fn solid_inertia(&self, mass_kg: f64) -> Matrix3<f64> {
        match *self {
            Self::Box { half_extents_m: h } => {
                let (x2, y2, z2) = (4.0 * h.x * h.x, 4.0 * h.y * h.y, 4.0 * h.z * h.z);
                Matrix3::from_diagonal(&Vector3::new(y2 + z2, x2 + z2, x2 + y2)) * (mass_kg / 12.0)
            }
            Self::Cylinder {
                radius_m: r,
                half_length_m: h,
            } => {
                let side = mass_kg * (3.0 * r * r + 4.0 * h * h) / 12.0;
                Matrix3::from_diagonal(&Vector3::new(side, side, 0.5 * mass_kg * r * r))
            }
            Self::Sphere { radius_m: r } => Matrix3::identity() * (0.4 * mass_kg * r * r),
            Self::Capsule {
                radius_m: r,
                half_length_m: h,
            } => capsule_inertia(mass_kg, r, h),
        }
    }
}

/// Inertia of a solid capsule along z: a cylinder plus two hemispheres, split by volume.
fn capsule_inertia(mass_kg: f64, r: f64, h: f64) -> Matrix3<f64> {
    let v_cyl = 2.0 * h;
    let v_caps = 4.0 / 3.0 * r;
    let m_cyl = mass_kg * v_cyl / (v_cyl + v_caps);
    let m_caps = mass_kg - m_cyl;
    let axial = 0.5 * m_cyl * r * r + 0.4 * m_caps * r * r;
    // Hemispheres: inertia about their own centre of mass, shifted to the capsule centre.
    let hemi_side_com = (0.4 - 9.0 / 64.0) * m_caps * r * r;
    let d = h + 3.0 / 8.0 * r;
    let side = m_cyl * (3.0 * r * r + 4.0 * h * h) / 12.0 + hemi_side_com + m_caps * d * d;
    Matrix3::from_diagonal(&Vector3::new(side, side, axial))
}

/// Mass, centre of mass and rotational inertia of a rigid body, in its own frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertial {
    /// Mass (kg).
    pub mass_kg: f64,
    /// Centre of mass in the body frame (m).
    pub com_m: Vector3<f64>,
    /// Rotational inertia about the centre of mass, in axes parallel to the body frame (kg·m²).
    pub inertia_kgm2: Matrix3<f64>,
}

impl Inertial {
    /// No mass at all.
    pub fn zero() -> Self {
        Self {
            mass_kg: 0.0,
            com_m: Vector3::zeros(),
            inertia_kgm2: Matrix3::zeros(),
        }
    }

    /// The same inertial expressed in a parent frame, where `pose_parent_body` places this body.
    pub fn transformed(&self, pose_parent_body: &Isometry3<f64>) -> Self {
        let rotation = pose_parent_body.rotation.to_rotation_matrix();
        Self {
            mass_kg: self.mass_kg,
            com_m: (pose_parent_body * nalgebra::Point3::from(self.com_m)).coords,
            inertia_kgm2: rotation.matrix() * self.inertia_kgm2 * rotation.matrix().transpose(),
        }
    }

    /// The inertial of two rigidly joined bodies given in the same frame (parallel-axis theorem).
    pub fn combined(&self, other: &Self) -> Self {
        let mass_kg = self.mass_kg + other.mass_kg;
        if mass_kg <= 0.0 {
            return Self::zero();
        }
        let com_m = (self.com_m * self.mass_kg + other.com_m * other.mass_kg) / mass_kg;
        let shifted = |part: &Self| {
            let d = part.com_m - com_m;
            part.inertia_kgm2
                + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * part.mass_kg
        };
        Self {
            mass_kg,
            com_m,
            inertia_kgm2: shifted(self) + shifted(other),
        }
    }
}

/// A pose from a translation and roll-pitch-yaw angles (URDF convention: extrinsic x, y, z).
pub fn pose_from_xyz_rpy(xyz_m: [f64; 3], rpy_rad: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz_m[0], xyz_m[1], xyz_m[2]),
        UnitQuaternion::from_euler_angles(rpy_rad[0], rpy_rad[1], rpy_rad[2]),
    )
}
