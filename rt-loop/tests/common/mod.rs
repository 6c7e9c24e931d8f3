//! Lockstep harness for rt-loop tests: the real cycle against the simulated world, in-process.

#![allow(dead_code)]

use std::path::PathBuf;

use model::Task;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rt_loop::config::RtConfig;
use rt_loop::{Cycle, TickOutput, setup};
use shm_types::{Belief, ControllerChoice, JointCommand, JointState, MessageKind, MsgHeader};
use sim::measure::{self, StateStamp};
use sim::{Setpoint, World};

pub fn cube_task() -> Task {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/tasks/cube-on-table.toml");
    Task::load(&path).expect("shipped task")
}

pub fn tool_down_at(xyz: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::PI),
    )
}

/// A belief whose components sit at `poses` with equal hefts.
pub fn belief(poses: &[Isometry3<f64>], seq: u64, stamp_ns: u64, dof: usize) -> Belief {
    let mut b = Belief::zeroed();
    b.header = MsgHeader::new(MessageKind::Belief, seq, stamp_ns);
    b.source_state_seq = seq;
    b.n_components = poses.len() as u32;
    b.n_joints = dof as u32;
    b.n_particles = 300;
    b.effective_sample_size = 150.0;
    for (c, pose) in b.components.iter_mut().zip(poses) {
        c.heft = 1.0 / poses.len() as f64;
        c.position_m
            .copy_from_slice(pose.translation.vector.as_slice());
        let q = pose.rotation.quaternion();
        c.orientation_wxyz = [q.w, q.i, q.j, q.k];
        c.var_position_m2 = [1e-4; 3];
        c.var_orientation_rad2 = [1e-3; 3];
    }
    b
}

pub fn choice(index: u32, n_controllers: u32, seq: u64, stamp_ns: u64) -> ControllerChoice {
    ControllerChoice::new(seq, stamp_ns, seq, index, n_controllers, None).expect("valid choice")
}

/// The cycle against the world, one state per step.
pub struct Lockstep {
    pub world: World,
    pub cycle: Cycle,
    rng: ChaCha8Rng,
    pub seq: u64,
    pub sigma_rad: f64,
    pub episode: u32,
}

impl Lockstep {
    pub fn new(config: &RtConfig) -> Self {
        let task = cube_task();
        Self {
            world: World::new(&task).unwrap(),
            cycle: setup::build_cycle(&task, config).unwrap(),
            rng: ChaCha8Rng::seed_from_u64(11),
            seq: 0,
            sigma_rad: task.encoder.sigma_rad(),
            episode: 1,
        }
    }

    pub fn with_cycle(cycle: Cycle) -> Self {
        let task = cube_task();
        Self {
            world: World::new(&task).unwrap(),
            cycle,
            rng: ChaCha8Rng::seed_from_u64(11),
            seq: 0,
            sigma_rad: task.encoder.sigma_rad(),
            episode: 1,
        }
    }

    pub fn dt_ns(&self) -> u64 {
        (self.world.dt_s() * 1e9).round() as u64
    }

    /// The stamp the next state will carry.
    pub fn next_stamp_ns(&self) -> u64 {
        (self.seq + 1) * self.dt_ns()
    }

    /// Measures the world as the next state.
    pub fn measure(&mut self) -> JointState {
        self.seq += 1;
        let stamp = StateStamp {
            seq: self.seq,
            stamp_ns: self.seq * self.dt_ns(),
            episode: self.episode,
        };
        measure::joint_state(&self.world, stamp, self.sigma_rad, None, &mut self.rng).unwrap()
    }

    /// Applies a command to the world for one step.
    pub fn apply(&mut self, command: &JointCommand) {
        let robot = self.world.robot();
        let dof = robot.dof();
        let setpoint = Setpoint {
            q_rad: robot.joint_vector(&command.q_d_rad[..dof]),
            qd_rad_s: robot.joint_vector(&command.qd_d_rad_s[..dof]),
            qdd_rad_s2: robot.joint_vector(&command.qdd_d_rad_s2[..dof]),
        };
        self.world.step(&setpoint, &mut self.rng);
    }

    /// One cycle: measure, tick, apply.
    pub fn step(&mut self) -> TickOutput {
        let state = self.measure();
        let output = self.cycle.tick(&state).expect("a valid state is answered");
        self.apply(&output.command);
        output
    }

    /// Offers a fresh belief with modes at `poses` and a fresh choice of `index`.
    pub fn steer(&mut self, poses: &[Isometry3<f64>], index: u32) {
        let stamp = self.seq * self.dt_ns();
        let dof = self.world.robot().dof();
        let n = self.cycle.grid().n_controllers(poses.len()) as u32;
        self.cycle
            .offer_belief(&belief(poses, self.seq + 1, stamp, dof));
        self.cycle
            .offer_choice(&choice(index, n, self.seq + 1, stamp));
    }
}
