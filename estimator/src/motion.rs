//! The motion model: every particle's world stepped with the commanded set-point, using the
//! structure of the problem to avoid most of the work.
//!
//! * Every particle receives the same command, so every arm no contact has deflected moves the
//!   same way: one step of an arm-only world gives the shared free-space arm.
//! * A particle whose object the arm cannot reach this step ([`TouchTest`]) takes that shared
//!   arm, and only its object moves: in an object-only world (4 µs), or not at all when it is at
//!   rest and its noise wrench is well inside the static friction (frozen; its OU noise still
//!   evolves).
//! * Only particles in (or near) contact, or with an arm of their own, step the full world. Such
//!   an arm rejoins the shared one when it comes within `rejoin_tolerance_rad` of it away from
//!   the object.
//! * The arm's worlds step with the configured `solver_iterations` (1 by default, against the
//!   task's 4 for the simulated truth); the object alone keeps the task's.
//!   `benches/motion_accuracy.rs` measures what that costs in accuracy.
//!
//! Every particle draws its noise from its own stream (filter seed, step, slot). With
//! `threads` > 1 the particles are dealt out to workers in turn, each with worlds of its own.
//! The belief is then as reproducible, but not bit-identical to one thread's: a world keeps
//! rapier's contact warm start from the particle it stepped before, and in contact that
//! difference grows. Both are equally valid samples of the same filter.

use model::{ChainPoses, JointVector, RobotModel, Task};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim::{Parts, Setpoint, World, WorldState};

use crate::config::EstimatorConfig;
use crate::particle::Particle;
use crate::touch::TouchTest;

/// How each particle was propagated in one step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepCounts {
    /// Stepped in the full world (contact, or an arm of its own).
    pub full: usize,
    /// Shared arm, object stepped alone.
    pub object_only: usize,
    /// Shared arm, object at rest.
    pub frozen: usize,
    /// Arms that rejoined the shared arm this step.
    pub rejoined: usize,
}

/// The worlds and tests of the motion model.
pub struct MotionModel {
    arm: World,
    /// One set of particle worlds per worker thread.
    workers: Vec<ParticleWorlds>,
    rules: StepRules,
    shared: (JointVector, JointVector),
}

/// The worlds a worker steps its particles in.
struct ParticleWorlds {
    full: World,
    object: World,
}

/// What stepping one particle reads and never changes.
struct StepRules {
    robot: RobotModel,
    touch: TouchTest,
    margin_m: f64,
    rejoin_tolerance_rad: f64,
    rest: RestTest,
    dt_s: f64,
}

/// What one step is, the same for every particle.
struct StepInput<'a> {
    setpoint: &'a Setpoint,
    stream_seed: u64,
    poses_now: &'a ChainPoses,
    poses_next: &'a ChainPoses,
    margin_m: f64,
    next: &'a (JointVector, JointVector),
}

/// When an object counts as at rest.
#[derive(Clone, Copy, Debug)]
struct RestTest {
    speed_m_s: f64,
    angular_speed_rad_s: f64,
    steps: u32,
    force_limit_n: f64,
    torque_limit_nm: f64,
}

impl MotionModel {
    /// The worlds of `task`, the arm starting at rest at `q`, with `config.threads` sets of
    /// particle worlds. Setup only.
    pub fn new(task: &Task, robot: &RobotModel, config: &EstimatorConfig, q: &JointVector) -> Self {
        let mut model_task = task.clone();
        if let Some(iterations) = config.solver_iterations {
            model_task.physics.solver_iterations = iterations;
        }
        let world = |parts| World::with_parts(&model_task, robot.clone(), parts);
        let workers = (0..config.threads.max(1))
            .map(|_| ParticleWorlds {
                full: world(Parts::Everything),
                // The object alone is cheap at any substep count; the task's keeps a resting
                // object as still as in the truth, so that it is recognised as at rest.
                object: World::with_parts(task, robot.clone(), Parts::ObjectAndScene),
            })
            .collect();
        Self {
            arm: world(Parts::ArmAndScene),
            workers,
            rules: StepRules {
                robot: robot.clone(),
                touch: TouchTest::new(task, robot),
                margin_m: config.touch_margin_m,
                rejoin_tolerance_rad: config.rejoin_tolerance_rad,
                rest: RestTest::of(task, config),
                dt_s: task.physics.dt_s,
            },
            shared: (*q, JointVector::zeros()),
        }
    }

    /// The shared free-space arm (q, q̇).
    pub fn shared_arm(&self) -> &(JointVector, JointVector) {
        &self.shared
    }

    /// Restarts the shared arm at (q, q̇).
    pub fn reset_shared_arm(&mut self, q: &JointVector, qd: &JointVector) {
        self.shared = (*q, *qd);
    }

    /// The object's OU process, to draw initial wrenches.
    pub fn object_noise(&self) -> &sim::OuProcess {
        self.workers[0].full.object_noise()
    }

    /// Steps every particle under `setpoint`; `stream_seed` seeds this step's noise streams.
    /// With several workers, each steps its share of the particles on its own thread.
    pub fn propagate(
        &mut self,
        particles: &mut [Particle],
        setpoint: &Setpoint,
        stream_seed: u64,
    ) -> StepCounts {
        let (q, qd) = self.shared;
        let next = self.step_shared_arm(setpoint, stream_seed);
        let poses_now = self.rules.robot.forward(&q);
        let poses_next = self.rules.robot.forward(&next.0);
        let input = StepInput {
            setpoint,
            stream_seed,
            poses_now: &poses_now,
            poses_next: &poses_next,
            // The arm is tested where it is and where it will be; between the two, a point of
            // it strays from the segment by at most this much.
            margin_m: self.rules.margin_m + self.rules.sweep_bulge(&qd, &next.1),
            next: &next,
        };
        let counts = self.step_all(particles, &input);
        self.shared = next;
        counts
    }

    /// The particles dealt out to the workers in turn (copies made by resampling sit next to
    /// each other, and so do particles in contact), the first worker's on this thread.
    fn step_all(&mut self, particles: &mut [Particle], input: &StepInput) -> StepCounts {
        let rules = &self.rules;
        let workers = self.workers.len();
        if workers == 1 {
            let slots = particles.iter_mut().enumerate();
            return rules.step_share(&mut self.workers[0], slots, input);
        }
        let mut shares: Vec<Vec<(usize, &mut Particle)>> = (0..workers)
            .map(|_| Vec::with_capacity(particles.len().div_ceil(workers)))
            .collect();
        for (slot, particle) in particles.iter_mut().enumerate() {
            shares[slot % workers].push((slot, particle));
        }
        let first = std::mem::take(&mut shares[0]);
        let (first_worlds, other_worlds) =
            self.workers.split_first_mut().expect("workers > 1 here");
        std::thread::scope(|scope| {
            let others: Vec<_> = shares
                .into_iter()
                .skip(1)
                .zip(other_worlds)
                .map(|(share, worlds)| {
                    scope.spawn(move || rules.step_share(worlds, share.into_iter(), input))
                })
                .collect();
            let mut counts = rules.step_share(first_worlds, first.into_iter(), input);
            for handle in others {
                // A panic in a worker is a bug in the motion model; pass it on unchanged.
                let theirs = handle
                    .join()
                    .unwrap_or_else(|e| std::panic::resume_unwind(e));
                counts.add(&theirs);
            }
            counts
        })
    }

    /// One step of the arm with no object: the shared free-space arm's next state.
    fn step_shared_arm(
        &mut self,
        setpoint: &Setpoint,
        stream_seed: u64,
    ) -> (JointVector, JointVector) {
        let (q, qd) = self.shared;
        self.arm.set_robot_state(&q, &qd);
        let mut rng = ChaCha8Rng::seed_from_u64(mix(stream_seed, u64::MAX));
        self.arm.step(setpoint, &mut rng);
        (self.arm.robot_q(), self.arm.robot_qd())
    }
}

impl StepCounts {
    fn add(&mut self, other: &StepCounts) {
        self.full += other.full;
        self.object_only += other.object_only;
        self.frozen += other.frozen;
        self.rejoined += other.rejoined;
    }
}

impl StepRules {
    /// Steps each particle of `slots`, with its slot in the set, in `worlds`.
    fn step_share<'p>(
        &self,
        worlds: &mut ParticleWorlds,
        slots: impl Iterator<Item = (usize, &'p mut Particle)>,
        input: &StepInput,
    ) -> StepCounts {
        let mut counts = StepCounts::default();
        for (slot, particle) in slots {
            let slot = slot as u64;
            let mut rng = ChaCha8Rng::seed_from_u64(mix(input.stream_seed, slot));
            let object_margin =
                input.margin_m + particle.state.object_linvel_m_s.norm() * self.dt_s;
            let object = &particle.state.pose_world_object;
            let free = particle.shared_arm
                && !self.touch.may_touch(input.poses_now, object, object_margin)
                && !self
                    .touch
                    .may_touch(input.poses_next, object, object_margin);
            if free {
                particle.state.q_rad = input.next.0;
                particle.state.qd_rad_s = input.next.1;
                particle.own_arm_steps = 0;
                if self.rest.holds(particle) {
                    worlds
                        .full
                        .object_noise()
                        .step(&mut particle.state.object_wrench, &mut rng);
                    counts.frozen += 1;
                } else {
                    step_object(&mut worlds.object, particle, input.setpoint, &mut rng);
                    counts.object_only += 1;
                }
            } else {
                worlds.full.set_state(&particle.state);
                worlds.full.step(input.setpoint, &mut rng);
                particle.state = worlds.full.state();
                counts.full += 1;
                if self.rejoins(particle, input.next) {
                    counts.rejoined += 1;
                }
            }
            self.rest.update(particle);
        }
        counts
    }

    /// An arm of its own rejoins the shared arm once it is back on it, away from the object.
    fn rejoins(&self, particle: &mut Particle, next: &(JointVector, JointVector)) -> bool {
        let close = (particle.state.q_rad - next.0).amax() < self.rejoin_tolerance_rad
            && (particle.state.qd_rad_s - next.1).amax() < self.rejoin_tolerance_rad / self.dt_s;
        let poses = self.robot.forward(&next.0);
        let clear = !self
            .touch
            .may_touch(&poses, &particle.state.pose_world_object, self.margin_m);
        particle.shared_arm = close && clear;
        particle.own_arm_steps = if particle.shared_arm {
            0
        } else {
            particle.own_arm_steps.saturating_add(1)
        };
        if particle.shared_arm {
            particle.state.q_rad = next.0;
            particle.state.qd_rad_s = next.1;
        }
        particle.shared_arm
    }

    /// How far a point of the arm can stray in one step from the straight line between its
    /// positions at the step's ends (m): at most A T²/8 for a point accelerating at most A, and
    /// a point at reach R accelerates at most R (|Δq̇|/T + |q̇|²) with |·| the sum over joints.
    fn sweep_bulge(&self, qd: &JointVector, qd_next: &JointVector) -> f64 {
        const REACH_M: f64 = 1.4;
        let t = self.dt_s;
        let speed = qd
            .iter()
            .chain(qd_next.iter())
            .map(|v| v.abs())
            .fold(0.0, f64::max)
            * qd.len() as f64;
        let change: f64 = (qd_next - qd).iter().map(|v| v.abs()).sum();
        REACH_M / 8.0 * (change * t + speed * speed * t * t)
    }
}

/// Steps `particle`'s object alone in `world`.
fn step_object(
    world: &mut World,
    particle: &mut Particle,
    setpoint: &Setpoint,
    rng: &mut ChaCha8Rng,
) {
    world.set_state(&particle.state);
    world.step(setpoint, rng);
    let moved: WorldState = world.state();
    particle.state.pose_world_object = moved.pose_world_object;
    particle.state.object_linvel_m_s = moved.object_linvel_m_s;
    particle.state.object_angvel_rad_s = moved.object_angvel_rad_s;
    particle.state.object_wrench = moved.object_wrench;
}

impl RestTest {
    fn of(task: &Task, config: &EstimatorConfig) -> Self {
        let gravity = task.physics.gravity_m_s2;
        let g = (gravity[0].powi(2) + gravity[1].powi(2) + gravity[2].powi(2)).sqrt();
        // rapier averages the two coefficients of a contact; take the least slippery support.
        let support = task
            .fixtures
            .iter()
            .map(|f| f.friction)
            .fold(f64::INFINITY, f64::min);
        let mu = if support.is_finite() {
            0.5 * (task.object.friction + support)
        } else {
            task.object.friction
        };
        let friction_n = mu * task.object.mass_kg * g;
        let smallest_reach = task
            .object
            .parts
            .iter()
            .map(|p| inscribed_radius(&p.shape.shape()))
            .fold(f64::INFINITY, f64::min);
        Self {
            speed_m_s: config.rest_speed_m_s,
            angular_speed_rad_s: config.rest_angular_speed_rad_s,
            steps: config.rest_steps,
            force_limit_n: config.rest_friction_fraction * friction_n,
            torque_limit_nm: config.rest_friction_fraction * friction_n * smallest_reach,
        }
    }

    fn slow(&self, state: &WorldState) -> bool {
        state.object_linvel_m_s.norm() < self.speed_m_s
            && state.object_angvel_rad_s.norm() < self.angular_speed_rad_s
    }

    /// At rest long enough, and the noise wrench cannot break static friction.
    fn holds(&self, particle: &Particle) -> bool {
        let w = &particle.state.object_wrench;
        let force = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        let torque = (w[3] * w[3] + w[4] * w[4] + w[5] * w[5]).sqrt();
        particle.rest_steps >= self.steps
            && self.slow(&particle.state)
            && force < self.force_limit_n
            && torque < self.torque_limit_nm
    }

    fn update(&self, particle: &mut Particle) {
        particle.rest_steps = if self.slow(&particle.state) {
            particle.rest_steps.saturating_add(1)
        } else {
            0
        };
    }
}

fn inscribed_radius(shape: &model::Shape) -> f64 {
    match *shape {
        model::Shape::Box { half_extents_m } => half_extents_m.min(),
        model::Shape::Cylinder {
            radius_m,
            half_length_m,
        } => radius_m.min(half_length_m),
        model::Shape::Capsule { radius_m, .. } | model::Shape::Sphere { radius_m } => radius_m,
    }
}

/// A 64-bit mix of two values (SplitMix64's finaliser), for per-particle stream seeds.
pub fn mix(a: u64, b: u64) -> u64 {
    let mut z = a ^ b.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
