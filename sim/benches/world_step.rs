//! Cost of one world step and of one snapshot/restore, in the build profile it runs in
//! (`cargo bench` builds release).
//!
//! Prints p50, p99 and max of each, and the heap bytes one snapshot holds.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use hdrhistogram::Histogram;
use model::Task;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim::{Setpoint, World};

/// Counts the bytes allocated, to size a snapshot.
struct CountingAllocator;

static ALLOCATED_BYTES: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATED_BYTES.fetch_add(layout.size() as u64, Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, 1_000_000_000, 3).expect("valid bounds")
}

fn report(name: &str, h: &Histogram<u64>) {
    println!(
        "{name:<40} p50 {:>8.1} µs   p99 {:>8.1} µs   max {:>8.1} µs   (n = {})",
        h.value_at_quantile(0.5) as f64 / 1e3,
        h.value_at_quantile(0.99) as f64 / 1e3,
        h.max() as f64 / 1e3,
        h.len()
    );
}

fn timed(h: &mut Histogram<u64>, f: impl FnOnce()) {
    let start = Instant::now();
    f();
    h.record(start.elapsed().as_nanos().max(1) as u64)
        .expect("in range");
}

fn tool_down_at(xyz: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::PI),
    )
}

fn main() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/tasks/cube-on-table.toml");
    let task = Task::load(&path).expect("shipped task");
    let mut world = World::new(&task).expect("world");
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let q0 = world.robot_q();
    println!(
        "world step and snapshot cost, task `{}`, {} solver iterations",
        task.name, task.physics.solver_iterations
    );

    // Free space: the robot holds above the table, the cube rests.
    let mut free = histogram();
    let hold = Setpoint::hold(&q0);
    for i in 0..3000 {
        if i < 200 {
            world.step(&hold, &mut rng);
        } else {
            timed(&mut free, || {
                world.step(&hold, &mut rng);
            });
        }
    }
    report("step, robot free, cube resting", &free);

    // Contact: the tool pressed against the cube's side, pushing it along the table.
    let robot = world.robot().clone();
    let q_start = robot
        .inverse_kinematics(&tool_down_at([0.6, 0.30, 0.05]), &q0)
        .expect("ik");
    let q_end = robot
        .inverse_kinematics(&tool_down_at([0.6, -0.10, 0.05]), &q_start)
        .expect("ik");
    world.set_robot_state(&q_start, &model::JointVector::zeros());
    let mut contact = histogram();
    let steps = 800;
    for k in 0..steps {
        let s = k as f64 / steps as f64;
        let setpoint = Setpoint::hold(&(q_start + (q_end - q_start) * s));
        if world.object_velocity().0.norm() > 1e-3 {
            timed(&mut contact, || {
                world.step(&setpoint, &mut rng);
            });
        } else {
            world.step(&setpoint, &mut rng);
        }
    }
    report("step, tool pushing the cube", &contact);

    let before = ALLOCATED_BYTES.load(Ordering::Relaxed);
    let snapshot = world.snapshot();
    let bytes = ALLOCATED_BYTES.load(Ordering::Relaxed) - before;
    let (mut take, mut restore) = (histogram(), histogram());
    for _ in 0..2000 {
        timed(&mut take, || drop(std::hint::black_box(world.snapshot())));
        timed(&mut restore, || world.restore(&snapshot));
    }
    report("snapshot (clone of every state set)", &take);
    report("restore", &restore);
    println!("one snapshot allocates {:.1} KiB", bytes as f64 / 1024.0);
}
