//! The simulated world: the arm under joint impedance control, the scene and the object, as
//! rapier contact dynamics stepped at the task's time step (5 ms).
//!
//! One [`World::step`] applies the impedance law for a set-point (see [`crate::impedance`]),
//! advances the object's Ornstein–Uhlenbeck force noise, and steps the physics. Given the same
//! task, set-points and random number generator, two worlds evolve bit for bit alike.

use model::task::Task;
use model::{JointKind, JointVector, MAX_DOF, RobotModel, TaskError};
use nalgebra::{Isometry3, Vector3};
use rand::Rng;
use rapier3d::prelude::*;

use crate::convert;
use crate::impedance::{ImpedanceGains, ImpedanceTerms, Setpoint, impedance_terms};
use crate::noise::{OuProcess, Wrench};
use crate::scene::{self, Handles, Physics};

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
        let (physics, handles) = scene::build(task, &robot);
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
        let q = self.robot_q();
        let poses = self.robot.forward(&q);
        let terms = impedance_terms(&self.robot, &poses, &self.gains, setpoint);
        self.apply_impedance(&terms, setpoint, &poses);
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

    /// Springs and damping inside the multibody; feed-forward as torque pairs on the links.
    fn apply_impedance(
        &mut self,
        terms: &ImpedanceTerms,
        setpoint: &Setpoint,
        poses: &model::ChainPoses,
    ) {
        let h = self.handles;
        let multibody = self
            .physics
            .multibodies
            .get_multibody_mut(h.multibody)
            .expect("the arm's multibody exists for the world's lifetime");
        for i in 0..self.robot.dof() {
            let link = multibody.link_mut(h.link_ids[i]).expect("arm link exists");
            link.joint.set_spring(
                h.spatial_axis[i],
                terms.stiffness[i] as f32,
                setpoint.q_rad[i] as f32,
            );
            multibody.damping_mut()[h.dof_index[i]] = terms.damping[i] as f32;
        }
        for handle in std::iter::once(h.base).chain(h.links[..self.robot.dof()].iter().copied()) {
            let body = &mut self.physics.bodies[handle];
            body.reset_forces(false);
            body.reset_torques(false);
        }
        for (i, joint) in self.robot.joints().iter().enumerate() {
            let parent = if i == 0 { h.base } else { h.links[i - 1] };
            let along = poses.axis_world[i] * terms.feedforward_nm[i];
            let generalized = convert::vector(&along);
            match joint.kind {
                JointKind::Revolute => {
                    self.physics.bodies[h.links[i]].add_torque(generalized, true);
                    self.physics.bodies[parent].add_torque(-generalized, true);
                }
                JointKind::Prismatic => {
                    let at = convert::vector(&poses.origin_world_m[i].coords);
                    self.physics.bodies[h.links[i]].add_force_at_point(generalized, at, true);
                    self.physics.bodies[parent].add_force_at_point(-generalized, at, true);
                }
            }
        }
    }

    fn apply_object_wrench(&mut self) {
        let w = self.ours.object_wrench;
        let body = &mut self.physics.bodies[self.handles.object];
        body.reset_forces(false);
        body.reset_torques(false);
        body.add_force(convert::vector(&Vector3::new(w[0], w[1], w[2])), true);
        body.add_torque(convert::vector(&Vector3::new(w[3], w[4], w[5])), true);
    }

    fn multibody(&self) -> &Multibody {
        &self.physics.multibodies[self.handles.multibody]
    }

    /// True joint positions (rad or m).
    pub fn robot_q(&self) -> JointVector {
        let multibody = self.multibody();
        let mut q = JointVector::zeros();
        for i in 0..self.robot.dof() {
            let link = multibody
                .link(self.handles.link_ids[i])
                .expect("arm link exists");
            q[i] = f64::from(link.joint.coords()[self.handles.spatial_axis[i]]);
        }
        q
    }

    /// True joint velocities (rad/s or m/s).
    pub fn robot_qd(&self) -> JointVector {
        let velocities = self.multibody().generalized_velocity();
        let mut qd = JointVector::zeros();
        for i in 0..self.robot.dof() {
            qd[i] = f64::from(velocities[self.handles.dof_index[i]]);
        }
        qd
    }

    /// Puts the arm at `q` with velocity `qd`, leaving everything else as it is.
    pub fn set_robot_state(&mut self, q: &JointVector, qd: &JointVector) {
        let current = self.robot_q();
        let h = self.handles;
        let dof = self.robot.dof();
        let physics = &mut self.physics;
        let multibody = physics
            .multibodies
            .get_multibody_mut(h.multibody)
            .expect("the arm's multibody exists for the world's lifetime");
        // The fixed base has no DoF, so the multibody has exactly `dof` coordinates.
        let mut displacement = [0.0f32; MAX_DOF];
        for i in 0..dof {
            displacement[h.dof_index[i]] = (q[i] - current[i]) as f32;
        }
        multibody.apply_displacements(&displacement[..multibody.ndofs()]);
        let mut velocity = multibody.generalized_velocity_mut();
        for i in 0..dof {
            velocity[h.dof_index[i]] = qd[i] as f32;
        }
        multibody.forward_kinematics(&physics.bodies, false);
        multibody.update_rigid_bodies(&mut physics.bodies, true);
    }

    /// World pose of moving link `i`'s body, as rapier holds it.
    pub fn link_pose(&self, i: usize) -> Isometry3<f64> {
        convert::isometry(self.physics.bodies[self.handles.links[i]].position())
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
