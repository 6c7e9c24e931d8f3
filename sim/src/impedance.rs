//! The robot's joint impedance controller with gravity compensation (paper, V-A):
//! τ = M(q) q̈_d + K (q_d − q) + D (q̇_d − q̇) + g(q).
//!
//! In the simulated world the stiffness and the damping act implicitly inside rapier's multibody
//! solver (joint springs and joint damping), which keeps the stiff, light wrist joints stable at
//! 5 ms. What remains explicit is the feed-forward M(q) q̈_d + D q̇_d + g(q), applied as joint
//! torques. The damping is D = diag(2 ζ √(Kᵢ Mᵢᵢ(q))): critical damping of each joint for ζ = 1,
//! per joint as on the robot's own controller (see docs/decisions/0003-world-model.md).

use model::{ChainPoses, JointKind, JointVector, RobotModel};

/// Gains of the joint impedance law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpedanceGains {
    /// K per joint (N·m/rad or N/m).
    pub stiffness: JointVector,
    /// Damping ratio ζ; 1 is critical.
    pub damping_ratio: f64,
}

impl ImpedanceGains {
    /// The same stiffness for every revolute and for every prismatic joint.
    pub fn uniform(
        robot: &RobotModel,
        revolute_nm_rad: f64,
        prismatic_n_m: f64,
        damping_ratio: f64,
    ) -> Self {
        let mut stiffness = JointVector::zeros();
        for (k, joint) in stiffness.iter_mut().zip(robot.joints()) {
            *k = match joint.kind {
                JointKind::Revolute => revolute_nm_rad,
                JointKind::Prismatic => prismatic_n_m,
            };
        }
        Self {
            stiffness,
            damping_ratio,
        }
    }
}

/// The desired joint trajectory point the controller tracks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    /// q_d (rad or m).
    pub q_rad: JointVector,
    /// q̇_d (rad/s or m/s).
    pub qd_rad_s: JointVector,
    /// q̈_d (rad/s² or m/s²).
    pub qdd_rad_s2: JointVector,
}

impl Setpoint {
    /// Rest at `q`.
    pub fn hold(q: &JointVector) -> Self {
        Self {
            q_rad: *q,
            qd_rad_s: JointVector::zeros(),
            qdd_rad_s2: JointVector::zeros(),
        }
    }
}

/// The terms of the impedance law at one configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpedanceTerms {
    /// K (N·m/rad or N/m).
    pub stiffness: JointVector,
    /// D (N·m·s/rad or N·s/m).
    pub damping: JointVector,
    /// M(q) q̈_d + D q̇_d + g(q) (N·m or N).
    pub feedforward_nm: JointVector,
}

/// Evaluates the impedance law at the configuration of `poses` for `setpoint`.
pub fn impedance_terms(
    robot: &RobotModel,
    poses: &ChainPoses,
    gains: &ImpedanceGains,
    setpoint: &Setpoint,
) -> ImpedanceTerms {
    let mass = robot.mass_matrix(poses);
    let mut damping = JointVector::zeros();
    for i in 0..robot.dof() {
        damping[i] = 2.0 * gains.damping_ratio * (gains.stiffness[i] * mass[(i, i)]).sqrt();
    }
    let feedforward_nm = mass * setpoint.qdd_rad_s2
        + damping.component_mul(&setpoint.qd_rad_s)
        + robot.gravity_torques(poses);
    ImpedanceTerms {
        stiffness: gains.stiffness,
        damping,
        feedforward_nm,
    }
}
