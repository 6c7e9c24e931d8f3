//! Controller synthesis: the N_C = n · N_G Cartesian targets from the belief's object modes.
//!
//! Target j of mode i is T_world_target = T_world_object(μ_o,i) · t_j, with t_j the TCP pose in
//! the object frame from the task file. Controller index a selects mode a / n and target a % n.
//!
//! With a `[controllers.transit]` in the task, each cycle's goal is a waypoint on a guarded
//! approach to the target instead of the target itself (see [`waypoint`]); a target with an
//! approach point is a touch, reached sideways from that point (see [`touch_waypoint`]).

use model::task::{ControllersSpec, TransitSpec};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector2};
use shm_types::{Belief, GmmComponent, MAX_CONTROLLERS, MAX_GMM_COMPONENTS};

/// The task's targets, in the object frame.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetGrid {
    targets: heapless::Vec<GridEntry, { MAX_CONTROLLERS / MAX_GMM_COMPONENTS }>,
    transit: Option<TransitSpec>,
}

/// One target of the grid, in the object frame.
#[derive(Clone, Copy, Debug, PartialEq)]
struct GridEntry {
    pose: Isometry3<f64>,
    approach: Option<Point3<f64>>,
}

/// A selected controller's target: its object mode and its pose in that mode's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridTarget {
    /// T_world_object of the mode.
    pub object: Isometry3<f64>,
    /// t_j, the TCP target in the object frame.
    pub in_object: Isometry3<f64>,
    /// A touch's approach point in the object frame (the task's `approach_xyz_m`).
    pub approach: Option<Point3<f64>>,
}

impl GridTarget {
    /// T_world_target.
    pub fn world(&self) -> Isometry3<f64> {
        self.object * self.in_object
    }
}

/// The waypoint, in the object frame, for a TCP at `tcp` heading to `target` on a guarded
/// approach (the task's `[controllers.transit]`, rule in [`TransitSpec`]): lift, cross at a
/// safe height, then descend, so that moving between targets does not sweep the tool through
/// the object.
///
/// Stateless: the waypoint is a function of the TCP's pose in the object frame alone, so a
/// controller switch or a shift of the belief never leaves a stale phase behind.
pub fn waypoint(
    transit: &TransitSpec,
    tcp: &Point3<f64>,
    target: &Isometry3<f64>,
) -> Isometry3<f64> {
    let goal = target.translation.vector;
    let horizontal_m = (tcp.x - goal.x).hypot(tcp.y - goal.y);
    let below_m = (transit.height_m - tcp.z).max(0.0);
    let funnel_m = transit.capture_radius_m + transit.funnel_slope * below_m;
    if horizontal_m <= funnel_m {
        return *target;
    }
    let (x, y, z) = if tcp.z < transit.height_m - transit.lift_band_m {
        (tcp.x, tcp.y, transit.height_m)
    } else {
        (goal.x, goal.y, transit.height_m.max(goal.z))
    };
    Isometry3::from_parts(Translation3::new(x, y, z), target.rotation)
}

/// The waypoint, in the object frame, for a TCP at `tcp` heading to a touch: `target` reached
/// sideways from `approach`. Low beside the approach point, within the capture radius of the
/// segment from it to the target and no more than the lift band above it, the goal is the
/// target; anywhere else it is the guarded approach's waypoint to the approach point (with the
/// target's orientation). A TCP that came to rest on the object's top, above the approach
/// point, stays there: the touch then tells what a probe tells.
pub fn touch_waypoint(
    transit: &TransitSpec,
    tcp: &Point3<f64>,
    approach: &Point3<f64>,
    target: &Isometry3<f64>,
) -> Isometry3<f64> {
    let goal = Point3::from(target.translation.vector);
    let beside = tcp.z <= approach.z + transit.lift_band_m
        && horizontal_distance_to_segment_m(tcp, approach, &goal) <= transit.capture_radius_m;
    if beside {
        return *target;
    }
    let approach_pose = Isometry3::from_parts(Translation3::from(approach.coords), target.rotation);
    waypoint(transit, tcp, &approach_pose)
}

/// The horizontal (x, y) distance from `point` to the segment from `a` to `b`.
fn horizontal_distance_to_segment_m(point: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    let p = Vector2::new(point.x - a.x, point.y - a.y);
    let ab = Vector2::new(b.x - a.x, b.y - a.y);
    let length2 = ab.norm_squared();
    let along = if length2 > 0.0 {
        (p.dot(&ab) / length2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - ab * along).norm()
}

/// Why a controller index does not name a controller of the current belief.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OutOfRange {
    /// The index.
    pub index: u32,
    /// The number of controllers the belief and grid define.
    pub n_controllers: u32,
}

impl TargetGrid {
    /// The grid of a task. Setup only.
    pub fn new(spec: &ControllersSpec) -> Result<Self, String> {
        let mut targets = heapless::Vec::new();
        for target in &spec.targets {
            let entry = GridEntry {
                pose: target.pose.isometry(),
                approach: target.approach_xyz_m.map(Point3::from),
            };
            targets
                .push(entry)
                .map_err(|_| format!("at most {} targets per mode", targets.capacity()))?;
        }
        if targets.is_empty() {
            return Err("the task defines no [[controllers.target]]".to_string());
        }
        Ok(Self {
            targets,
            transit: spec.transit,
        })
    }

    /// Targets per object mode, n.
    pub fn per_mode(&self) -> usize {
        self.targets.len()
    }

    /// N_C for a belief with `components` modes.
    pub fn n_controllers(&self, components: usize) -> usize {
        self.targets.len() * components
    }

    /// Controller `index`'s target under `belief`.
    pub fn target(&self, belief: &Belief, index: u32) -> Result<GridTarget, OutOfRange> {
        let n = self.targets.len();
        let n_controllers = self.n_controllers(belief.components().len());
        let a = index as usize;
        if a >= n_controllers {
            return Err(OutOfRange {
                index,
                n_controllers: n_controllers as u32,
            });
        }
        let entry = self.targets[a % n];
        Ok(GridTarget {
            object: object_pose(&belief.components()[a / n]),
            in_object: entry.pose,
            approach: entry.approach,
        })
    }

    /// This cycle's goal in the world for a TCP at `pose_world_tcp` heading to `target`: the
    /// target itself, or the guarded approach's waypoint.
    pub fn goal(&self, target: &GridTarget, pose_world_tcp: &Isometry3<f64>) -> Isometry3<f64> {
        match &self.transit {
            None => target.world(),
            Some(transit) => {
                let tcp = target
                    .object
                    .inverse_transform_point(&Point3::from(pose_world_tcp.translation.vector));
                let waypoint = match &target.approach {
                    None => waypoint(transit, &tcp, &target.in_object),
                    Some(approach) => touch_waypoint(transit, &tcp, approach, &target.in_object),
                };
                target.object * waypoint
            }
        }
    }
}

/// The object pose of a GMM component's mean.
pub fn object_pose(component: &GmmComponent) -> Isometry3<f64> {
    let [w, x, y, z] = component.orientation_wxyz;
    let [px, py, pz] = component.position_m;
    Isometry3::from_parts(
        Translation3::new(px, py, pz),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRANSIT: TransitSpec = TransitSpec {
        height_m: 0.09,
        capture_radius_m: 0.004,
        funnel_slope: 0.1,
        lift_band_m: 0.01,
    };

    fn at(x: f64, y: f64, z: f64) -> Isometry3<f64> {
        Isometry3::translation(x, y, z)
    }

    fn position(pose: &Isometry3<f64>) -> [f64; 3] {
        let v = pose.translation.vector;
        [v.x, v.y, v.z]
    }

    #[test]
    fn low_and_far_from_the_target_lifts_straight_up() {
        let probe = at(-0.0775, 0.0, 0.03);
        let point = waypoint(&TRANSIT, &Point3::new(0.0775, 0.0, 0.03), &probe);
        assert_eq!(position(&point), [0.0775, 0.0, 0.09]);
    }

    #[test]
    fn high_and_far_crosses_at_the_transit_height() {
        let probe = at(-0.0775, 0.0, 0.03);
        let point = waypoint(&TRANSIT, &Point3::new(0.0775, 0.0, 0.085), &probe);
        assert_eq!(position(&point), [-0.0775, 0.0, 0.09]);
        // A target above the crossing height is crossed to at its own height.
        let above = at(0.0, 0.0, 0.12);
        let point = waypoint(&TRANSIT, &Point3::new(0.0775, 0.0, 0.1), &above);
        assert_eq!(position(&point), [0.0, 0.0, 0.12]);
    }

    #[test]
    fn inside_the_funnel_drives_to_the_target() {
        let insert = at(0.0, 0.0, 0.005);
        // 3 mm off at the crossing height: inside the 4 mm capture radius.
        assert_eq!(
            waypoint(&TRANSIT, &Point3::new(0.003, 0.0, 0.09), &insert),
            insert
        );
        // 6 mm off 4 cm lower: the funnel is 4 + 0.1 * 40 = 8 mm wide there.
        assert_eq!(
            waypoint(&TRANSIT, &Point3::new(0.0, 0.006, 0.05), &insert),
            insert
        );
        // 1 cm off at the same height: outside, so it lifts.
        let lifted = waypoint(&TRANSIT, &Point3::new(0.0, 0.01, 0.05), &insert);
        assert_eq!(position(&lifted), [0.0, 0.01, 0.09]);
    }

    #[test]
    fn the_waypoint_keeps_the_target_orientation() {
        let down = UnitQuaternion::from_euler_angles(0.0, std::f64::consts::PI, 0.0);
        let probe = Isometry3::from_parts(Translation3::new(0.0775, 0.0, 0.03), down);
        let point = waypoint(&TRANSIT, &Point3::new(-0.0775, 0.0, 0.03), &probe);
        assert_eq!(point.rotation, down);
    }

    /// A touch of the +x face: 10 mm into the wall, from the probe 2.5 mm clear of it.
    fn touch() -> (Point3<f64>, Isometry3<f64>) {
        (Point3::new(0.0775, 0.0, 0.03), at(0.065, 0.0, 0.03))
    }

    /// The position of the touch's goal for a TCP at `tcp`.
    fn touch_goal(tcp: [f64; 3]) -> [f64; 3] {
        let (approach, target) = touch();
        position(&touch_waypoint(
            &TRANSIT,
            &Point3::from(tcp),
            &approach,
            &target,
        ))
    }

    #[test]
    fn a_touch_from_afar_is_the_guarded_approach_to_its_approach_point() {
        // Low on the other side: lift in place.
        assert_eq!(touch_goal([-0.0775, 0.0, 0.03]), [-0.0775, 0.0, 0.09]);
        // High: cross to above the approach point, not above the target.
        assert_eq!(touch_goal([-0.0775, 0.0, 0.09]), [0.0775, 0.0, 0.09]);
        // Above the approach point but high: descend onto it.
        assert_eq!(touch_goal([0.0775, 0.0, 0.07]), [0.0775, 0.0, 0.03]);
    }

    #[test]
    fn a_touch_low_beside_its_approach_point_moves_sideways_onto_the_target() {
        let (approach, target) = touch();
        for tcp in [
            Point3::new(0.0775, 0.0, 0.035),
            // Pressed against the face, 6 mm on, 3 mm off the line.
            Point3::new(0.0715, 0.003, 0.03),
        ] {
            assert_eq!(touch_waypoint(&TRANSIT, &tcp, &approach, &target), target);
        }
        // Resting on the wall's top above the approach point: no sideways drag.
        assert_eq!(touch_goal([0.0775, 0.0, 0.05]), [0.0775, 0.0, 0.03]);
        // Low but 6 mm off the line: back to the approach point.
        assert_eq!(touch_goal([0.0715, 0.006, 0.03]), [0.0775, 0.0, 0.03]);
    }

    #[test]
    fn the_goal_is_the_waypoint_in_the_world() {
        let spec = ControllersSpec {
            time_constant_s: 0.2,
            targets: vec![model::task::TargetSpec {
                name: "probe".to_string(),
                pose: model::task::PoseSpec {
                    xyz_m: [0.0775, 0.0, 0.03],
                    rpy_rad: [0.0, 0.0, 0.0],
                },
                approach_xyz_m: None,
            }],
            transit: Some(TransitSpec {
                height_m: 0.09,
                capture_radius_m: 0.004,
                funnel_slope: 0.1,
                lift_band_m: 0.01,
            }),
        };
        let grid = TargetGrid::new(&spec).unwrap();
        let yaw = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let object = Isometry3::from_parts(Translation3::new(0.6, 0.0, 0.0), yaw);
        let target = GridTarget {
            object,
            in_object: at(0.0775, 0.0, 0.03),
            approach: None,
        };
        // The TCP at the object's -x probe, low: lift in place, in world coordinates.
        let tcp_world = object * at(-0.0775, 0.0, 0.03);
        let goal = grid.goal(&target, &tcp_world);
        let expected = object * at(-0.0775, 0.0, 0.09);
        assert!((goal.translation.vector - expected.translation.vector).norm() < 1e-12);
        // Without a transit the goal is the target.
        let direct = TargetGrid::new(&ControllersSpec {
            transit: None,
            ..spec
        })
        .unwrap();
        assert_eq!(direct.goal(&target, &tcp_world), target.world());
    }
}
