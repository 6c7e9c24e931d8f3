//! The fake controller's robot: the simulator's world model under joint impedance control,
//! following the client's joint positions in COMMANDING_ACTIVE and the held ipo position
//! otherwise.

use model::{JointVector, Task, TaskError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use shm_types::GroundTruth;
use sim::{ImpedanceTerms, Setpoint, World};

use crate::messages::FRI_JOINTS;

/// The simulated robot and its scene.
pub struct SimRobot {
    world: World,
    world_rng: ChaCha8Rng,
    encoder_rng: ChaCha8Rng,
    encoder_sigma_rad: f64,
    setpoint: Setpoint,
    last_terms: Option<ImpedanceTerms>,
    time_ahead_s: f64,
}

impl SimRobot {
    /// Builds the world of `task`, draws the object from the prior with `seed`, and holds the
    /// robot at its initial configuration.
    pub fn new(task: &Task, seed: u64, encoder_sigma_deg: Option<f64>) -> Result<Self, TaskError> {
        let mut world = World::new(task)?;
        let mut world_rng = ChaCha8Rng::seed_from_u64(seed);
        let pose = sim::prior::sample_object_pose(&task.prior, &mut world_rng);
        world.reset(&pose, &mut world_rng);
        let q0 = world.robot().joint_vector(&task.robot.q_initial_rad);
        if world.robot().dof() != FRI_JOINTS {
            return Err(task.invalid(
                "robot.urdf",
                format!("a robot of {FRI_JOINTS} joints for the fake FRI controller"),
            ));
        }
        Ok(Self {
            world,
            world_rng,
            encoder_rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5EED_E4C0_DE00_0001),
            encoder_sigma_rad: encoder_sigma_deg
                .unwrap_or(task.encoder.sigma_deg)
                .to_radians(),
            setpoint: Setpoint::hold(&q0),
            last_terms: None,
            time_ahead_s: 0.0,
        })
    }

    /// Sets what the robot tracks from now on.
    pub fn track(&mut self, q_rad: &[f64; FRI_JOINTS], qd_rad_s: &[f64; FRI_JOINTS]) {
        let robot = self.world.robot();
        self.setpoint = Setpoint {
            q_rad: robot.joint_vector(q_rad),
            qd_rad_s: robot.joint_vector(qd_rad_s),
            qdd_rad_s2: JointVector::zeros(),
        };
    }

    /// Advances the world by `elapsed_s`, in whole world steps.
    pub fn advance(&mut self, elapsed_s: f64) {
        self.time_ahead_s += elapsed_s;
        let dt = self.world.dt_s();
        while self.time_ahead_s >= dt * 0.999 {
            self.last_terms = Some(self.world.step(&self.setpoint, &mut self.world_rng));
            self.time_ahead_s -= dt;
        }
    }

    /// True joint positions.
    pub fn q_true(&self) -> [f64; FRI_JOINTS] {
        first_seven(&self.world.robot_q())
    }

    /// What the encoders read: true positions plus noise.
    pub fn q_measured(&mut self) -> [f64; FRI_JOINTS] {
        let noisy = sim::noise::add_encoder_noise(
            &self.world.robot_q(),
            FRI_JOINTS,
            self.encoder_sigma_rad,
            &mut self.encoder_rng,
        );
        first_seven(&noisy)
    }

    /// The joint torque the impedance controller applies.
    pub fn tau_measured(&self) -> [f64; FRI_JOINTS] {
        let q = self.world.robot_q();
        let tau = match &self.last_terms {
            Some(terms) => {
                terms.stiffness.component_mul(&(self.setpoint.q_rad - q))
                    - terms.damping.component_mul(&self.world.robot_qd())
                    + terms.feedforward_nm
            }
            None => {
                let robot = self.world.robot();
                robot.gravity_torques(&robot.forward(&q))
            }
        };
        first_seven(&tau)
    }

    /// The commanded position the robot tracks.
    pub fn q_setpoint(&self) -> [f64; FRI_JOINTS] {
        first_seven(&self.setpoint.q_rad)
    }

    /// Ground truth for evaluation.
    pub fn ground_truth(&self, seq: u64) -> GroundTruth {
        sim::measure::ground_truth(&self.world, seq, 1)
    }
}

fn first_seven(v: &JointVector) -> [f64; FRI_JOINTS] {
    let mut out = [0.0; FRI_JOINTS];
    out.copy_from_slice(&v.as_slice()[..FRI_JOINTS]);
    out
}
