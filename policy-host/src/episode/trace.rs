//! What happened at each decision of an episode, beside what the policy saw: the true object
//! pose, where the tool was, and the modes the controllers were built on. It is what tells why
//! an episode failed (a mode far from the truth, the object pushed away), and is written out by
//! `proprio-eval --trace`.

use nalgebra::Isometry3;
use shm_types::Belief;

use super::observe::FilterFit;

/// A pose reduced to what the benchmark tasks vary: position and yaw about world z.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanarPose {
    /// Position in the world frame (m).
    pub xyz_m: [f64; 3],
    /// Rotation about world z (rad), from the pose's roll-pitch-yaw.
    pub yaw_rad: f64,
}

impl PlanarPose {
    /// The position and yaw of `pose`.
    pub fn of(pose: &Isometry3<f64>) -> Self {
        let t = pose.translation.vector;
        Self {
            xyz_m: [t.x, t.y, t.z],
            yaw_rad: pose.rotation.euler_angles().2,
        }
    }

    /// The distance (m) to `other` in the table plane.
    pub fn planar_distance_m(&self, other: &Self) -> f64 {
        (self.xyz_m[0] - other.xyz_m[0]).hypot(self.xyz_m[1] - other.xyz_m[1])
    }
}

/// One mode the controllers were built on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeTrace {
    /// Its weight.
    pub heft: f64,
    /// Its mean object pose.
    pub object: PlanarPose,
    /// The standard deviations of its object position in x and y (m).
    pub position_sigma_m: [f64; 2],
}

/// The smallest standard deviation (m) [`ModeTrace::distance_sigma`] divides by. A mode of the
/// full or MLE settings is a point, and a filter's mode can be surer than it is right; but the
/// searching insert finds a hole up to 15 mm (3 of these σ) from where it aims, so a mode a few
/// millimetres off has not lost the truth in any sense that matters to the task.
pub const MIN_POSITION_SIGMA_M: f64 = 0.005;

impl ModeTrace {
    /// How many of its standard deviations `truth` lies from its mean in the table plane
    /// (the Mahalanobis distance with the diagonal of its covariance in x and y).
    pub fn distance_sigma(&self, truth: &PlanarPose) -> f64 {
        let dx = (truth.xyz_m[0] - self.object.xyz_m[0])
            / self.position_sigma_m[0].max(MIN_POSITION_SIGMA_M);
        let dy = (truth.xyz_m[1] - self.object.xyz_m[1])
            / self.position_sigma_m[1].max(MIN_POSITION_SIGMA_M);
        dx.hypot(dy)
    }
}

/// One particle of the filter at a decision: its object pose, its weight and where its own arm
/// holds the tool.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParticleTrace {
    /// The object pose the particle stands for.
    pub object: PlanarPose,
    /// Its normalised weight (the particles' weights sum to 1).
    pub weight: f64,
    /// The height of the tool-centre point of its arm in the world frame (m).
    pub tcp_z_m: f64,
    /// Whether its arm is the shared free-space arm (no contact deflects it).
    pub shared_arm: bool,
}

/// The state of the episode at one decision.
#[derive(Clone, Debug, PartialEq)]
pub struct DecisionTrace {
    /// Simulated time (s).
    pub time_s: f64,
    /// The true object pose.
    pub object_true: PlanarPose,
    /// The true tool-centre-point position in the world frame (m).
    pub tcp_m: [f64; 3],
    /// The modes of the controllers' belief (one in the full and MLE settings).
    pub modes: Vec<ModeTrace>,
    /// The belief's entropy bound (nat).
    pub entropy_upper_bound_nat: f64,
    /// Its effective sample size before resampling.
    pub effective_sample_size: f64,
    /// How well the particles explained the measurements since the decision before.
    pub filter_fit: FilterFit,
    /// The chooser's Q-values at this decision, one per controller; empty for a chooser
    /// without them (random switching) and after the last decision.
    pub q_values: Vec<f32>,
    /// Every particle of the filter, with `RunnerSettings::trace_particles`; empty otherwise
    /// and without a filter.
    pub particles: Vec<ParticleTrace>,
}

impl DecisionTrace {
    /// The trace of a decision at `time_s`, with the true poses and the controllers' belief.
    pub fn new(
        time_s: f64,
        pose_world_object: &Isometry3<f64>,
        pose_world_tcp: &Isometry3<f64>,
        controller_belief: &Belief,
    ) -> Self {
        let t = pose_world_tcp.translation.vector;
        Self {
            time_s,
            object_true: PlanarPose::of(pose_world_object),
            tcp_m: [t.x, t.y, t.z],
            modes: controller_belief
                .components()
                .iter()
                .map(|c| ModeTrace {
                    heft: c.heft,
                    object: PlanarPose::of(&rt_loop::controllers::grid::object_pose(c)),
                    position_sigma_m: [c.var_position_m2[0].sqrt(), c.var_position_m2[1].sqrt()],
                })
                .collect(),
            entropy_upper_bound_nat: controller_belief.entropy_upper_bound_nat,
            effective_sample_size: controller_belief.effective_sample_size,
            filter_fit: FilterFit::default(),
            q_values: Vec::new(),
            particles: Vec::new(),
        }
    }

    /// The distance (m) from the true object position to the nearest mode's mean, in the
    /// table plane.
    pub fn nearest_mode_error_m(&self) -> Option<f64> {
        self.modes
            .iter()
            .map(|m| m.object.planar_distance_m(&self.object_true))
            .min_by(f64::total_cmp)
    }

    /// How far the true object position lies from the belief, in standard deviations of the
    /// mode it is nearest to by that measure ([`ModeTrace::distance_sigma`]); `None` without
    /// modes. Far beyond 3 the filter has lost the truth: no particle is near it, and, unlike
    /// starvation, nothing the filter sees need say so. Only a simulation knows it.
    pub fn truth_distance_sigma(&self) -> Option<f64> {
        self.modes
            .iter()
            .map(|m| m.distance_sigma(&self.object_true))
            .min_by(f64::total_cmp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn pose(x: f64, y: f64, yaw: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(x, y, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
        )
    }

    #[test]
    fn a_point_mode_is_measured_with_the_smallest_sigma() {
        let point = ModeTrace {
            heft: 1.0,
            object: PlanarPose::of(&pose(0.6, 0.0, 0.0)),
            position_sigma_m: [0.0, 0.0],
        };
        let truth = PlanarPose::of(&pose(0.615, -0.02, 0.0));
        assert!((point.distance_sigma(&truth) - 5.0).abs() < 1e-9);
    }

    #[test]
    fn planar_pose_reads_position_and_yaw() {
        let p = PlanarPose::of(&pose(0.6, -0.04, 0.3));
        assert_eq!(p.xyz_m, [0.6, -0.04, 0.0]);
        assert!((p.yaw_rad - 0.3).abs() < 1e-12);
    }

    #[test]
    fn nearest_mode_error_picks_the_closer_mode() {
        let mode = |x, y| ModeTrace {
            heft: 0.5,
            object: PlanarPose::of(&pose(x, y, 0.0)),
            position_sigma_m: [0.01, 0.02],
        };
        let trace = DecisionTrace {
            time_s: 0.0,
            object_true: PlanarPose::of(&pose(0.6, 0.04, 0.0)),
            tcp_m: [0.0; 3],
            modes: vec![mode(0.6, -0.04), mode(0.63, 0.0)],
            entropy_upper_bound_nat: 0.0,
            effective_sample_size: 1.0,
            filter_fit: FilterFit::default(),
            q_values: Vec::new(),
            particles: Vec::new(),
        };
        assert!((trace.nearest_mode_error_m().unwrap() - 0.05).abs() < 1e-12);
        // The first mode is 8 cm off in y (4 σ), the second 3 cm in x and 4 cm in y (3 σ and
        // 2 σ: √13 σ).
        assert!((trace.truth_distance_sigma().unwrap() - 13f64.sqrt()).abs() < 1e-9);
        let empty = DecisionTrace {
            modes: Vec::new(),
            ..trace
        };
        assert_eq!(empty.nearest_mode_error_m(), None);
        assert_eq!(empty.truth_distance_sigma(), None);
    }
}
