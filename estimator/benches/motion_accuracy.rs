//! What the motion model's approximations cost in accuracy. A particle starts at the true state
//! and is propagated by the motion model with the commands of the scripted touch sequence; the
//! truth is the simulated world (the task's 4 solver substeps). Object noise is off in both, so
//! the difference is the model's alone. Each approximation is also measured on its own by
//! turning the others off.

#[path = "../tests/common/mod.rs"]
mod common;

use common::TouchRun;
use estimator::EstimatorConfig;
use estimator::motion::MotionModel;
use estimator::particle::Particle;

struct Errors {
    q_rad: f64,
    position_m: f64,
    angle_rad: f64,
}

fn run(config: &EstimatorConfig) -> Errors {
    let mut run = TouchRun::new(21);
    run.task.object_noise.force_sigma_n = 0.0;
    run.task.object_noise.torque_sigma_nm = 0.0;
    let truth_task = run.task.clone();
    let robot = truth_task.robot_model().unwrap();
    let mut truth = sim::World::new(&truth_task).unwrap();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(5);
    truth.reset(&run.world.object_pose(), &mut rng);
    let mut model = MotionModel::new(&truth_task, &robot, config, &truth.robot_q());
    let mut particles = vec![Particle::new(truth.state())];
    let mut e = Errors {
        q_rad: 0.0,
        position_m: 0.0,
        angle_rad: 0.0,
    };
    for (k, setpoint) in run.setpoints.clone().iter().enumerate() {
        model.propagate(&mut particles, setpoint, k as u64);
        truth.step(setpoint, &mut rng);
        let (p, t) = (&particles[0].state, truth.state());
        e.q_rad = e.q_rad.max((p.q_rad - t.q_rad).amax());
        e.position_m = e.position_m.max(
            (p.pose_world_object.translation.vector - t.pose_world_object.translation.vector)
                .norm(),
        );
        e.angle_rad = e.angle_rad.max(
            p.pose_world_object
                .rotation
                .angle_to(&t.pose_world_object.rotation),
        );
    }
    e
}

fn main() {
    let default = EstimatorConfig::default();
    let exact = EstimatorConfig {
        solver_iterations: None,
        rest_friction_fraction: 0.0,
        rejoin_tolerance_rad: 1e-9,
        ..default.clone()
    };
    let cases = [
        ("the default motion model", default.clone()),
        (
            "exact: 4 substeps, no freezing, strict rejoin",
            exact.clone(),
        ),
        (
            "1 substep only",
            EstimatorConfig {
                solver_iterations: Some(1),
                ..exact.clone()
            },
        ),
        (
            "2 substeps only",
            EstimatorConfig {
                solver_iterations: Some(2),
                ..exact.clone()
            },
        ),
        (
            "freezing objects at rest only",
            EstimatorConfig {
                rest_friction_fraction: default.rest_friction_fraction,
                ..exact.clone()
            },
        ),
        (
            "rejoin at 5e-4 rad only",
            EstimatorConfig {
                rejoin_tolerance_rad: default.rejoin_tolerance_rad,
                ..exact.clone()
            },
        ),
    ];
    println!(
        "largest deviation from the truth over the scripted touch sequence (2160 steps, no object noise)"
    );
    for (name, config) in cases {
        let e = run(&config);
        println!(
            "{name:<48} joints {:.2e} rad ({:.3}°)  object {:.2} mm, {:.2e} rad",
            e.q_rad,
            e.q_rad.to_degrees(),
            e.position_m * 1e3,
            e.angle_rad
        );
    }
    println!("for scale: the encoder noise is 1° = 1.75e-2 rad");
}
