//! Cost and accuracy of the motion model's options: restoring a particle's compact state into a
//! shared world and stepping it, with 4, 2 or 1 solver iterations; the object alone; against
//! the reference (a world stepped continuously with 4 iterations).

use std::path::PathBuf;
use std::time::Instant;

use model::{JointVector, Task};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim::{Setpoint, World, WorldState};

fn tool_down_at(xyz: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::PI),
    )
}

fn quintic(from: &JointVector, to: &JointVector, duration: f64, t: f64) -> Setpoint {
    let s = (t / duration).clamp(0.0, 1.0);
    let (p, v, a) = (
        10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5),
        (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4)) / duration,
        (60.0 * s - 180.0 * s.powi(2) + 120.0 * s.powi(3)) / (duration * duration),
    );
    let d = to - from;
    let inside = t < duration;
    Setpoint {
        q_rad: from + d * p,
        qd_rad_s: if inside { d * v } else { JointVector::zeros() },
        qdd_rad_s2: if inside { d * a } else { JointVector::zeros() },
    }
}

fn main() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/tasks/cube-on-table.toml");
    let mut task = Task::load(&path).unwrap();
    let mut reference = World::new(&task).unwrap();
    let robot = reference.robot().clone();
    let q0 = reference.robot_q();
    let q_start = robot
        .inverse_kinematics(&tool_down_at([0.6, 0.30, 0.05]), &q0)
        .unwrap();
    let q_end = robot
        .inverse_kinematics(&tool_down_at([0.6, -0.05, 0.05]), &q_start)
        .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    // Reference trajectory: approach, then push through the cube.
    let mut states: Vec<(WorldState, Setpoint, bool)> = Vec::new();
    for k in 1..=700 {
        let t = k as f64 * 0.005;
        let sp = if t < 1.5 {
            quintic(&q0, &q_start, 1.5, t)
        } else {
            quintic(&q_start, &q_end, 2.0, t - 1.5)
        };
        let before = reference.state();
        let contact = reference.object_velocity().0.norm() > 1e-3;
        reference.step(&sp, &mut rng);
        states.push((before, sp, contact));
        let _ = reference.state();
    }
    let next: Vec<WorldState> = states.iter().skip(1).map(|s| s.0).collect();
    for (iterations, pgs) in [(4u32, 1u32), (2, 1), (1, 1), (1, 2), (1, 4), (2, 2)] {
        task.physics.solver_iterations = iterations;
        task.physics.pgs_iterations = pgs;
        let mut world = World::new(&task).unwrap();
        let (mut free_ns, mut contact_ns, mut nf, mut nc) = (0u128, 0u128, 0u32, 0u32);
        let (mut err_q_free, mut err_q_contact, mut err_obj) = (0.0f64, 0.0f64, 0.0f64);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for (i, (state, sp, contact)) in states.iter().enumerate().take(states.len() - 1) {
            let start = Instant::now();
            world.set_state(state);
            world.step(sp, &mut rng);
            let elapsed = start.elapsed().as_nanos();
            let got = world.state();
            let want = next[i];
            let eq = (got.q_rad - want.q_rad).amax();
            let eo = (got.pose_world_object.translation.vector
                - want.pose_world_object.translation.vector)
                .norm();
            if *contact {
                contact_ns += elapsed;
                nc += 1;
                err_q_contact = err_q_contact.max(eq);
                err_obj = err_obj.max(eo);
            } else {
                free_ns += elapsed;
                nf += 1;
                err_q_free = err_q_free.max(eq);
            }
        }
        println!(
            "{iterations} substeps x {pgs} PGS: restore+step free {:.1} µs, contact {:.1} µs; one-step error: q free {:.2e} rad, q contact {:.2e} rad, object {:.2e} m",
            free_ns as f64 / nf as f64 / 1e3,
            contact_ns as f64 / nc.max(1) as f64 / 1e3,
            err_q_free,
            err_q_contact,
            err_obj
        );
    }
    task.physics.solver_iterations = 4;
    task.physics.pgs_iterations = 1;
    let mut object_world = World::object_only(&task, robot.clone());
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let start = Instant::now();
    let n = 2000;
    for i in 0..n {
        object_world.set_state(&states[i % 200].0);
        object_world.step(&states[0].1, &mut rng);
    }
    println!(
        "object only, restore+step: {:.1} µs",
        start.elapsed().as_nanos() as f64 / n as f64 / 1e3
    );
}
