//! The scene: the object on the table, pushing, determinism and snapshots.

mod common;

use common::*;
use sim::{Setpoint, World};

/// Bit patterns of everything that evolves: joint positions and the object's pose.
fn fingerprint(world: &World) -> Vec<u64> {
    let pose = world.object_pose();
    world
        .robot_q()
        .iter()
        .chain(pose.translation.vector.iter())
        .chain(pose.rotation.coords.iter())
        .map(|v| v.to_bits())
        .collect()
}

#[test]
fn the_object_rests_on_the_table() {
    let mut world = cube_world();
    let start = world.object_pose();
    let hold = Setpoint::hold(&world.robot_q());
    let mut rng = rng(4);
    for _ in 0..400 {
        world.step(&hold, &mut rng);
    }
    let end = world.object_pose();
    let moved = (end.translation.vector - start.translation.vector).norm();
    let turned = (end.rotation * start.rotation.inverse()).angle();
    let (linvel, angvel) = world.object_velocity();
    println!(
        "rest: moved {moved:.2e} m, turned {turned:.2e} rad, height {:.5} m, speed {:.2e} m/s",
        end.translation.z,
        linvel.norm()
    );
    assert!(moved < 1e-3, "the cube slid or sank by {moved} m");
    assert!(turned < 1e-2, "the cube turned by {turned} rad");
    assert!(
        (end.translation.z - 0.04).abs() < 2e-3,
        "the cube is not on the table"
    );
    assert!(
        linvel.norm() < 1e-2 && angvel.norm() < 1e-1,
        "the cube is not at rest"
    );
}

#[test]
fn pushing_the_object_moves_it() {
    let mut world = cube_world();
    let script = PushScript::new(&world);
    let start = world.object_pose();
    let mut rng = rng(5);
    for k in 1..=PushScript::steps(world.dt_s()) {
        world.step(&script.at(k as f64 * world.dt_s()), &mut rng);
    }
    let end = world.object_pose();
    let dy = end.translation.y - start.translation.y;
    println!(
        "push: the cube moved {dy:.3} m along y, now at {:?}",
        end.translation.vector
    );
    assert!(
        dy < -0.05,
        "the sweep along -y should push the cube along -y, moved {dy}"
    );
    assert!(end.translation.z > 0.03, "the cube stays on the table");
}

fn run_push(seed: u64) -> Vec<Vec<u64>> {
    let mut world = cube_world();
    let script = PushScript::new(&world);
    let mut rng = rng(seed);
    (1..=PushScript::steps(world.dt_s()))
        .map(|k| {
            world.step(&script.at(k as f64 * world.dt_s()), &mut rng);
            fingerprint(&world)
        })
        .collect()
}

#[test]
fn two_runs_with_one_seed_are_bit_identical() {
    let first = run_push(7);
    let second = run_push(7);
    assert_eq!(first, second);
    let other_seed = run_push(8);
    assert_ne!(
        first.last(),
        other_seed.last(),
        "the seed drives the object noise"
    );
}

#[test]
fn a_restored_snapshot_steps_like_the_original() {
    let mut original = cube_world();
    let script = PushScript::new(&original);
    let dt = original.dt_s();
    let mut rng = rng(9);
    // Snapshot mid-sweep, while the tool is in contact with the cube.
    let split = ((PushScript::APPROACH_S + 0.8) / dt) as usize;
    for k in 1..=split {
        original.step(&script.at(k as f64 * dt), &mut rng);
    }
    assert!(
        original.object_velocity().0.norm() > 1e-3,
        "the split must fall while the cube is being pushed"
    );
    let snapshot = original.snapshot();
    let rng_at_split = rng.clone();
    let continued: Vec<Vec<u64>> = (split + 1..split + 200)
        .map(|k| {
            original.step(&script.at(k as f64 * dt), &mut rng);
            fingerprint(&original)
        })
        .collect();

    let mut fresh = cube_world();
    fresh.restore(&snapshot);
    let mut rng = rng_at_split;
    let replayed: Vec<Vec<u64>> = (split + 1..split + 200)
        .map(|k| {
            fresh.step(&script.at(k as f64 * dt), &mut rng);
            fingerprint(&fresh)
        })
        .collect();
    assert_eq!(continued, replayed);
}

#[test]
fn reset_starts_an_episode_at_the_given_pose() {
    let task = cube_task();
    let mut world = World::new(&task).unwrap();
    let q0 = world.robot_q();
    let mut rng = rng(10);
    for _ in 0..50 {
        world.step(&Setpoint::hold(&q0), &mut rng);
    }
    let pose = sim::prior::sample_object_pose(&task.prior, &mut rng);
    world.reset(&pose, &mut rng);
    assert_eq!(world.steps(), 0);
    assert_eq!(world.robot_q(), q0);
    assert!((world.object_pose().translation.vector - pose.translation.vector).norm() < 1e-6);
    assert!(
        world.object_wrench().iter().any(|w| *w != 0.0),
        "noise starts stationary"
    );
}
