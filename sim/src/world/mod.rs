//! The simulated world: the arm under joint impedance control, the scene and the object, as
//! rapier contact dynamics stepped at the task's time step (5 ms).
//!
//! One [`World::step`] applies the impedance law for a set-point (see [`crate::impedance`]),
//! advances the object's Ornstein–Uhlenbeck force noise, and steps the physics. Given the same
//! task, set-points and random number generator, two worlds evolve bit for bit alike.

use model::task::Task;
use model::{JointVector, RobotModel, TaskError};
use nalgebra::{Isometry3, Vector3};
use rand::Rng;
use rapier3d::prelude::*;

mod arm;
mod state;

pub use state::WorldState;

use crate::convert;
use crate::impedance::{ImpedanceGains, ImpedanceTerms, Setpoint};
use crate::noise::{OuProcess, Wrench};
use crate::scene::{self, Handles, Parts, Physics};

/// The state that is ours rather than rapier's.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Ours {
    /// Current OU wrench on the object [force; torque], world frame.
    object_wrench: Wrench,
    /// Steps taken since the world was built.
    steps: u64,
}

/// An exact copy of the world's state: stepping a restored snapshot reproduces the original
/// bit for bit.
#[derive(Clone)]
pub struct WorldSnapshot {
    physics: Physics,
    ours: Ours,
}

/// The simulated world of one task.
pub struct World {
    robot: RobotModel,
    gains: ImpedanceGains,
    object_noise: OuProcess,
    integration: IntegrationParameters,
    /// The step as the task gives it (rapier holds it in f32).
    dt_s: f64,
    gravity: rapier3d::math::Vector,
    pipeline: PhysicsPipeline,
    physics: Physics,
    handles: Handles,
    ours: Ours,
    initial: WorldSnapshot,
}

impl World {
    /// Builds the world of `task`, loading its robot.
    pub fn new(task: &Task) -> Result<Self, TaskError> {
        Ok(Self::with_robot(task, task.robot_model()?))
    }

    /// Builds the world of `task` around an already loaded and configured robot model.
    pub fn with_robot(task: &Task, robot: RobotModel) -> Self {
        Self::with_parts(task, robot, Parts::Everything)
    }

    /// The object and the fixtures of `task` without the arm: how the object moves when the arm
    /// cannot touch it. Every robot accessor of such a world reads zero and sets nothing.
    pub fn object_only(task: &Task, robot: RobotModel) -> Self {
        Self::with_parts(task, robot, Parts::ObjectAndScene)
    }

    /// Builds the parts `parts` of `task`'s world.
    pub fn with_parts(task: &Task, robot: RobotModel, parts: Parts) -> Self {
        let (physics, handles) = scene::build(task, &robot, parts);
        let r = &task.robot;
        let gains = ImpedanceGains::uniform(
            &robot,
            r.stiffness_revolute_nm_rad,
            r.stiffness_prismatic_n_m,
            r.damping_ratio,
        );
        let mut integration = IntegrationParameters {
            dt: task.physics.dt_s as f32,
            ..IntegrationParameters::default()
        };
        integration.num_solver_iterations = task.physics.solver_iterations as usize;
        integration.num_internal_pgs_iterations = task.physics.pgs_iterations as usize;
        // A step must depend on the state alone, not on contacts cached from an earlier pose.
        integration.contact_recycling = false;
        let ours = Ours {
            object_wrench: [0.0; 6],
            steps: 0,
        };
        let mut world = Self {
            gravity: convert::vector(robot.gravity_world_m_s2()),
            object_noise: OuProcess::new(&task.object_noise, task.physics.dt_s),
            initial: WorldSnapshot {
                physics: physics.clone(),
                ours,
            },
            robot,
            gains,
            integration,
            dt_s: task.physics.dt_s,
            pipeline: PhysicsPipeline::new(),
            physics,
            handles,
            ours,
        };
        let q0 = world.robot.joint_vector(&task.robot.q_initial_rad);
        world.set_robot_state(&q0, &JointVector::zeros());
        world.initial = world.snapshot();
        world
    }

    /// The robot model the world was built with.
    pub fn robot(&self) -> &RobotModel {
        &self.robot
    }

    /// The object's Ornstein–Uhlenbeck force noise.
    pub fn object_noise(&self) -> &OuProcess {
        &self.object_noise
    }

    /// The impedance gains of the simulated controller.
    pub fn gains(&self) -> &ImpedanceGains {
        &self.gains
    }

    /// The time step (s).
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Steps taken since the world was built or last reset.
    pub fn steps(&self) -> u64 {
        self.ours.steps
    }

    /// Advances the world by one step under `setpoint`, drawing the object noise from `rng`.
    /// Returns the impedance terms that were applied.
    pub fn step(&mut self, setpoint: &Setpoint, rng: &mut impl Rng) -> ImpedanceTerms {
        let terms = self.apply_impedance(setpoint);
        self.object_noise.step(&mut self.ours.object_wrench, rng);
        self.apply_object_wrench();
        let p = &mut self.physics;
        self.pipeline.step(
            self.gravity,
            &self.integration,
            &mut p.islands,
            &mut p.broad_phase,
            &mut p.narrow_phase,
            &mut p.bodies,
            &mut p.colliders,
            &mut p.impulse_joints,
            &mut p.multibodies,
            &mut p.soft_bodies,
            &mut p.ccd,
            &(),
            &(),
        );
        self.ours.steps += 1;
        terms
    }

    fn apply_object_wrench(&mut self) {
        let w = self.ours.object_wrench;
        let body = &mut self.physics.bodies[self.handles.object];
        body.reset_forces(false);
        body.reset_torques(false);
        body.add_force(convert::vector(&Vector3::new(w[0], w[1], w[2])), true);
        body.add_torque(convert::vector(&Vector3::new(w[3], w[4], w[5])), true);
    }

    /// Pose of the object in the world.
    pub fn object_pose(&self) -> Isometry3<f64> {
        convert::isometry(self.physics.bodies[self.handles.object].position())
    }

    /// Linear (m/s) and angular (rad/s) velocity of the object, world frame.
    pub fn object_velocity(&self) -> (Vector3<f64>, Vector3<f64>) {
        let body = &self.physics.bodies[self.handles.object];
        (
            convert::vector3(body.linvel()),
            convert::vector3(body.angvel()),
        )
    }

    /// Places the object at rest at `pose`.
    pub fn set_object_pose(&mut self, pose: &Isometry3<f64>) {
        let body = &mut self.physics.bodies[self.handles.object];
        body.set_position(convert::pose(pose), true);
        body.set_linvel(rapier3d::math::Vector::ZERO, true);
        body.set_angvel(rapier3d::math::Vector::ZERO, true);
    }

    /// The current OU wrench on the object [force (N); torque (N·m)], world frame.
    pub fn object_wrench(&self) -> Wrench {
        self.ours.object_wrench
    }

    /// An exact copy of the state.
    pub fn snapshot(&self) -> WorldSnapshot {
        WorldSnapshot {
            physics: self.physics.clone(),
            ours: self.ours,
        }
    }

    /// Returns to a snapshot taken from this world.
    pub fn restore(&mut self, snapshot: &WorldSnapshot) {
        self.physics.clone_from(&snapshot.physics);
        self.ours = snapshot.ours;
    }

    /// Starts a new episode: the initial state, the object at `object_pose`, and the object
    /// noise drawn from its stationary distribution.
    pub fn reset(&mut self, object_pose: &Isometry3<f64>, rng: &mut impl Rng) {
        let initial = self.initial.clone();
        self.restore(&initial);
        self.set_object_pose(object_pose);
        self.ours.object_wrench = self.object_noise.stationary_sample(rng);
    }
}
