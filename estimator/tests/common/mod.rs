//! A scripted touch sequence against the simulated world, shared by the estimator's tests and
//! benchmarks: the robot presses on the cube from its +y side, backs off, and presses from its
//! −x side. The script knows where the cube really is (it is a test); the filter does not.

#![allow(dead_code)]

use std::path::PathBuf;

use model::{JointVector, Task};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use shm_types::{CommandMode, JointCommand, StepRecord};
use sim::measure::{self, StateStamp};
use sim::{Setpoint, World};

pub fn cube_task() -> Task {
    Task::load(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/tasks/cube-on-table.toml"),
    )
    .unwrap()
}

pub fn tool_down_at(xyz: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::PI),
    )
}

pub fn quintic(from: &JointVector, to: &JointVector, duration: f64, t: f64) -> Setpoint {
    let s = (t / duration).clamp(0.0, 1.0);
    let p = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
    let v = (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4)) / duration;
    let a = (60.0 * s - 180.0 * s.powi(2) + 120.0 * s.powi(3)) / (duration * duration);
    let d = to - from;
    let inside = t < duration;
    Setpoint {
        q_rad: from + d * p,
        qd_rad_s: if inside { d * v } else { JointVector::zeros() },
        qdd_rad_s2: if inside { d * a } else { JointVector::zeros() },
    }
}

/// The set-points of quintic moves `(from, to, duration_s, hold_s)` one after the other at
/// `dt` s, each held at its end for `hold_s`.
pub fn quintic_moves(moves: &[(JointVector, JointVector, f64, f64)], dt: f64) -> Vec<Setpoint> {
    let mut setpoints = Vec::new();
    for (from, to, duration_s, hold_s) in moves {
        let steps = ((duration_s + hold_s) / dt).round() as usize;
        setpoints.extend((1..=steps).map(|k| quintic(from, to, *duration_s, k as f64 * dt)));
    }
    setpoints
}

/// Tool waypoints (pointing down) relative to the cube, and the time to reach each.
fn waypoints(cube: &Isometry3<f64>) -> Vec<([f64; 3], f64)> {
    let (x, y) = (cube.translation.x, cube.translation.y);
    vec![
        ([x, y + 0.16, 0.15], 1.5),
        ([x, y + 0.16, 0.045], 1.0),
        ([x, y + 0.075, 0.045], 1.5),
        ([x, y + 0.16, 0.045], 1.0),
        ([x, y + 0.16, 0.15], 0.8),
        ([x - 0.16, y, 0.15], 1.5),
        ([x - 0.16, y, 0.045], 1.0),
        ([x - 0.075, y, 0.045], 1.5),
        ([x - 0.16, y, 0.045], 1.0),
    ]
}

/// The world with its cube drawn from the prior, and the script's set-points.
pub struct TouchRun {
    pub task: Task,
    pub world: World,
    pub setpoints: Vec<Setpoint>,
    rng: ChaCha8Rng,
    seq: u64,
}

impl TouchRun {
    pub fn new(seed: u64) -> Self {
        let task = cube_task();
        let mut world = World::new(&task).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let truth = sim::prior::sample_object_pose(&task.prior, &mut rng);
        world.reset(&truth, &mut rng);
        let robot = world.robot().clone();
        let mut joints = vec![(world.robot_q(), 0.0)];
        for (xyz, duration) in waypoints(&truth) {
            let seed_q = joints.last().unwrap().0;
            let q = robot
                .inverse_kinematics(&tool_down_at(xyz), &seed_q)
                .expect("reachable waypoint");
            joints.push((q, duration));
        }
        let moves: Vec<_> = joints
            .windows(2)
            .map(|pair| (pair[0].0, pair[1].0, pair[1].1, 0.0))
            .collect();
        let setpoints = quintic_moves(&moves, world.dt_s());
        Self {
            task,
            world,
            setpoints,
            rng,
            seq: 0,
        }
    }

    /// The record of the next step: the measured state and the command that will be applied.
    pub fn record(&mut self, setpoint: &Setpoint) -> StepRecord {
        self.seq += 1;
        record_of(&self.task, &self.world, self.seq, setpoint, &mut self.rng)
    }

    /// Applies `setpoint` to the true world.
    pub fn advance(&mut self, setpoint: &Setpoint) {
        self.world.step(setpoint, &mut self.rng);
    }
}

/// The record of step `seq` of `world` (measured with the task's encoder noise), with
/// `setpoint` as its command.
pub fn record_of(
    task: &Task,
    world: &World,
    seq: u64,
    setpoint: &Setpoint,
    rng: &mut ChaCha8Rng,
) -> StepRecord {
    let stamp = StateStamp {
        seq,
        stamp_ns: seq * 5_000_000,
        episode: 1,
    };
    let sigma = task.encoder.sigma_rad();
    let state = measure::joint_state(world, stamp, sigma, None, rng).unwrap();
    let dof = world.robot().dof();
    let command = JointCommand::new(
        seq,
        &state,
        CommandMode::Track,
        &setpoint.q_rad.as_slice()[..dof],
        &setpoint.qd_rad_s.as_slice()[..dof],
        &setpoint.qdd_rad_s2.as_slice()[..dof],
    )
    .unwrap();
    StepRecord::new(&state, &command).unwrap()
}

/// A histogram of step times in nanoseconds (1 ns to 60 s, 3 significant digits), for the
/// benchmarks.
pub fn step_histogram() -> hdrhistogram::Histogram<u64> {
    hdrhistogram::Histogram::new_with_bounds(1, 60_000_000_000, 3).unwrap()
}

/// Prints `h` (nanoseconds) as p50, p99 and max in µs, with its count, under `name`.
pub fn print_latency(name: &str, h: &hdrhistogram::Histogram<u64>) {
    println!(
        "{name:<44} p50 {:>8.1} µs  p99 {:>8.1} µs  max {:>8.1} µs  (n = {})",
        h.value_at_quantile(0.5) as f64 / 1e3,
        h.value_at_quantile(0.99) as f64 / 1e3,
        h.max() as f64 / 1e3,
        h.len()
    );
}
