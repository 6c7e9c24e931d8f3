//! Controller synthesis: the N_C = n · N_G Cartesian targets from the belief's object modes.
//!
//! Target j of mode i is T_world_target = T_world_object(μ_o,i) · t_j, with t_j the TCP pose in
//! the object frame from the task file. Controller index a selects mode a / n and target a % n.
//!
//! With a `[controllers.transit]` in the task, each cycle's goal is a waypoint on a guarded
//! approach to the target instead of the target itself (see [`waypoint`]); a target with an
//! approach point is a touch, reached sideways from that point (see [`touch_waypoint`]). A target
//! with a search circles and turns about itself while the descent onto it is blocked (see
//! [`searched`]). Each goal names the leg of its approach ([`Leg`]), from which the cycle
//! holds a crossing move (the transit's `hold_s`).

use model::task::{ControllersSpec, SearchSpec, TransitSpec};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector2, Vector3};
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
    search: Option<SearchSpec>,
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
    /// The target's search, if it has one.
    pub search: Option<SearchSpec>,
}

/// Where the tool is in a cycle, for its goal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToolAt {
    /// T_world_tcp of the reference (the set-point the cycle integrates).
    pub reference_world_tcp: Isometry3<f64>,
    /// Where the TCP is in the world (from the reference less the low-passed tracking error);
    /// needed only by a target with a search.
    pub measured_world_tcp: Option<Point3<f64>>,
    /// Time since the search's clock started under this controller (s), the phase of the
    /// search; `None` if the clock has not started.
    pub searching_s: Option<f64>,
}

/// A cycle's goal, and where the tool is in its target's search. The search's clock starts
/// when the tool first comes to the face and runs while the waypoint stays the target, so that
/// the encoders' noise on the tool's height does not restart it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Goal {
    /// T_world_goal.
    pub pose: Isometry3<f64>,
    /// The target has a search and the waypoint is the target.
    pub searching: bool,
    /// Searching, and the measured TCP is no more than `fade_m` above the search's `engage_m`:
    /// the search's clock starts.
    pub at_face: bool,
    /// Where the guarded approach is (always [`Leg::Arrived`] without a transit).
    pub leg: Leg,
}

/// The legs of a guarded approach, in the order a move runs them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Leg {
    /// Outside the funnel and low: straight up.
    Lift,
    /// Outside the funnel and high: across to above the target.
    Cross,
    /// In the funnel, more than `lift_band_m` above the target: down onto it.
    Descend,
    /// In the funnel within `lift_band_m` of the target's height, or beside a touch's approach
    /// point: the move has come down (or there is no transit).
    Arrived,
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
    guarded(transit, tcp, target).0
}

/// [`waypoint`], and the leg of the approach it belongs to.
fn guarded(
    transit: &TransitSpec,
    tcp: &Point3<f64>,
    target: &Isometry3<f64>,
) -> (Isometry3<f64>, Leg) {
    let goal = target.translation.vector;
    let horizontal_m = (tcp.x - goal.x).hypot(tcp.y - goal.y);
    let below_m = (transit.height_m - tcp.z).max(0.0);
    let funnel_m = transit.capture_radius_m + transit.funnel_slope * below_m;
    if horizontal_m <= funnel_m {
        let leg = if tcp.z <= goal.z + transit.lift_band_m {
            Leg::Arrived
        } else {
            Leg::Descend
        };
        return (*target, leg);
    }
    let (x, y, z, leg) = if tcp.z < transit.height_m - transit.lift_band_m {
        (tcp.x, tcp.y, transit.height_m, Leg::Lift)
    } else {
        (goal.x, goal.y, transit.height_m.max(goal.z), Leg::Cross)
    };
    let pose = Isometry3::from_parts(Translation3::new(x, y, z), target.rotation);
    (pose, leg)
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
    guarded_touch(transit, tcp, approach, target).0
}

/// [`touch_waypoint`], and the leg of the approach to the approach point it belongs to.
fn guarded_touch(
    transit: &TransitSpec,
    tcp: &Point3<f64>,
    approach: &Point3<f64>,
    target: &Isometry3<f64>,
) -> (Isometry3<f64>, Leg) {
    let goal = Point3::from(target.translation.vector);
    let beside = tcp.z <= approach.z + transit.lift_band_m
        && horizontal_distance_to_segment_m(tcp, approach, &goal) <= transit.capture_radius_m;
    if beside {
        return (*target, Leg::Arrived);
    }
    let approach_pose = Isometry3::from_parts(Translation3::from(approach.coords), target.rotation);
    guarded(transit, tcp, &approach_pose)
}

/// `target`, in the object frame, moved by its search (the rule is in [`SearchSpec`]) for the
/// measured TCP at `measured` (object frame), `time_s` after the tool came to the face: sideways
/// on a spiral, turned about the vertical through the TCP, and raised to press no deeper than
/// `press_m` below the tool. Sunk below the search's band, it is the target.
pub fn searched(
    search: &SearchSpec,
    target: &Isometry3<f64>,
    measured: &Point3<f64>,
    time_s: f64,
) -> Isometry3<f64> {
    let scale = ((measured.z - search.engage_m + search.fade_m) / search.fade_m).clamp(0.0, 1.0);
    if scale.is_nan() || scale == 0.0 {
        return *target;
    }
    let tau = std::f64::consts::TAU;
    let spiral = 1.0 - (2.0 * (time_s / search.spiral_period_s).rem_euclid(1.0) - 1.0).abs();
    let radius_m = scale * search.radius_m * spiral;
    let heading = tau * time_s / search.circle_period_s;
    let goal = target.translation.vector;
    let lowest_m = measured.z - search.press_m;
    let position = Vector3::new(
        goal.x + radius_m * heading.cos(),
        goal.y + radius_m * heading.sin(),
        goal.z + scale * (lowest_m - goal.z).max(0.0),
    );
    let yaw = scale * search.yaw_rad * (tau * time_s / search.yaw_period_s).sin();
    let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    Isometry3::from_parts(Translation3::from(position), turn * target.rotation)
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
                search: target.search,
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

    /// How long a move that has begun to cross keeps its controller at most (s): the transit's
    /// `hold_s`, 0 without a transit.
    pub fn crossing_hold_s(&self) -> f64 {
        self.transit.map_or(0.0, |t| t.hold_s)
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
            search: entry.search,
        })
    }

    /// This cycle's goal in the world for the tool at `tool`, heading to `target`: the target
    /// itself, or the guarded approach's waypoint; once the waypoint is the target and the tool
    /// is at the face, the target moved by its search.
    pub fn goal(&self, target: &GridTarget, tool: &ToolAt) -> Goal {
        let tcp = target
            .object
            .inverse_transform_point(&Point3::from(tool.reference_world_tcp.translation.vector));
        let (waypoint, leg) = match (&self.transit, &target.approach) {
            (None, _) => (target.in_object, Leg::Arrived),
            (Some(transit), None) => {
                // A running search moves the reference off the target; that must not count as
                // leaving the funnel. Before it runs, the approach is as guarded as without one.
                let searching = tool.searching_s.is_some();
                let widened = TransitSpec {
                    capture_radius_m: transit.capture_radius_m
                        + target
                            .search
                            .filter(|_| searching)
                            .map_or(0.0, |s| s.radius_m),
                    ..*transit
                };
                guarded(&widened, &tcp, &target.in_object)
            }
            (Some(transit), Some(approach)) => {
                guarded_touch(transit, &tcp, approach, &target.in_object)
            }
        };
        let mut goal = Goal {
            pose: target.object * waypoint,
            searching: false,
            at_face: false,
            leg,
        };
        if let (Some(search), Some(measured)) = (&target.search, &tool.measured_world_tcp) {
            let measured = target.object.inverse_transform_point(measured);
            goal.searching = waypoint == target.in_object;
            goal.at_face = goal.searching && measured.z <= search.engage_m + search.fade_m;
            if goal.at_face || (goal.searching && tool.searching_s.is_some()) {
                let elapsed_s = tool.searching_s.unwrap_or(0.0);
                goal.pose = target.object * searched(search, &waypoint, &measured, elapsed_s);
            }
        }
        goal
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
        hold_s: 0.0,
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
    fn each_leg_of_a_move_is_named_in_order() {
        let probe = at(-0.0775, 0.0, 0.03);
        let leg = |x: f64, z: f64| guarded(&TRANSIT, &Point3::new(x, 0.0, z), &probe).1;
        assert_eq!(leg(0.0775, 0.03), Leg::Lift);
        assert_eq!(leg(0.0775, 0.085), Leg::Cross);
        assert_eq!(leg(-0.0775, 0.09), Leg::Descend);
        // Down to the lift band above the target (1 cm), and no lower than the target.
        assert_eq!(leg(-0.0775, 0.041), Leg::Descend);
        assert_eq!(leg(-0.0775, 0.04), Leg::Arrived);
        assert_eq!(leg(-0.0775, 0.02), Leg::Arrived);
        let (approach, target) = touch();
        let beside = guarded_touch(&TRANSIT, &approach, &approach, &target).1;
        assert_eq!(beside, Leg::Arrived);
        let far = guarded_touch(
            &TRANSIT,
            &Point3::new(-0.0775, 0.0, 0.085),
            &approach,
            &target,
        );
        assert_eq!(far.1, Leg::Cross);
    }

    #[test]
    fn without_a_transit_every_goal_has_arrived() {
        let above = model::task::TargetSpec {
            name: "above".to_string(),
            pose: model::task::PoseSpec {
                xyz_m: [0.0, 0.0, 0.12],
                rpy_rad: [0.0; 3],
            },
            approach_xyz_m: None,
            search: None,
        };
        let spec = ControllersSpec {
            time_constant_s: 0.2,
            targets: vec![above],
            transit: None,
        };
        let grid = TargetGrid::new(&spec).unwrap();
        assert_eq!(grid.crossing_hold_s(), 0.0);
        let target = GridTarget {
            object: at(0.6, 0.0, 0.0),
            in_object: at(0.0, 0.0, 0.12),
            approach: None,
            search: None,
        };
        let tool = ToolAt {
            reference_world_tcp: at(0.3, 0.2, 0.4),
            measured_world_tcp: None,
            searching_s: None,
        };
        assert_eq!(grid.goal(&target, &tool).leg, Leg::Arrived);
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

    /// Controllers of one target at `pose` with [`TRANSIT`] and an optional search.
    fn one_target(pose: model::task::PoseSpec, search: Option<SearchSpec>) -> ControllersSpec {
        ControllersSpec {
            time_constant_s: 0.2,
            targets: vec![model::task::TargetSpec {
                name: "target".to_string(),
                pose,
                approach_xyz_m: None,
                search,
            }],
            transit: Some(TRANSIT),
        }
    }

    #[test]
    fn the_goal_is_the_waypoint_in_the_world() {
        let probe = model::task::PoseSpec {
            xyz_m: [0.0775, 0.0, 0.03],
            rpy_rad: [0.0, 0.0, 0.0],
        };
        let spec = one_target(probe, None);
        let grid = TargetGrid::new(&spec).unwrap();
        let yaw = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let object = Isometry3::from_parts(Translation3::new(0.6, 0.0, 0.0), yaw);
        let target = GridTarget {
            object,
            in_object: at(0.0775, 0.0, 0.03),
            approach: None,
            search: None,
        };
        // The TCP at the object's -x probe, low: lift in place, in world coordinates.
        let tool = ToolAt {
            reference_world_tcp: object * at(-0.0775, 0.0, 0.03),
            measured_world_tcp: None,
            searching_s: None,
        };
        let goal = grid.goal(&target, &tool).pose;
        let expected = object * at(-0.0775, 0.0, 0.09);
        assert!((goal.translation.vector - expected.translation.vector).norm() < 1e-12);
        // Without a transit the goal is the target.
        let direct = TargetGrid::new(&ControllersSpec {
            transit: None,
            ..spec
        })
        .unwrap();
        assert_eq!(direct.goal(&target, &tool).pose, target.world());
    }

    const SEARCH: SearchSpec = SearchSpec {
        radius_m: 0.012,
        circle_period_s: 2.0,
        spiral_period_s: 8.0,
        yaw_rad: 0.1,
        yaw_period_s: 3.0,
        engage_m: 0.045,
        fade_m: 0.01,
        press_m: 0.008,
        hold_s: 0.0,
    };

    fn down_at(x: f64, y: f64, z: f64) -> Isometry3<f64> {
        let down = UnitQuaternion::from_euler_angles(0.0, std::f64::consts::PI, 0.0);
        Isometry3::from_parts(Translation3::new(x, y, z), down)
    }

    #[test]
    fn a_search_leaves_a_tool_sunk_into_the_opening_alone() {
        let insert = down_at(0.0, 0.0, 0.005);
        for z in [0.034, 0.02, 0.0, f64::NAN] {
            let measured = Point3::new(0.003, 0.0, z);
            assert_eq!(searched(&SEARCH, &insert, &measured, 3.7), insert);
        }
    }

    #[test]
    fn a_search_on_the_face_spirals_turns_and_presses_lightly() {
        let insert = down_at(0.0, 0.0, 0.005);
        let on_top = Point3::new(0.008, 0.0, 0.05);
        // At t = 12 s: six circles (heading +x), one and a half spirals (the widest point) and
        // four turns (no yaw): 12 mm along +x, 8 mm below the tool.
        let goal = searched(&SEARCH, &insert, &on_top, 12.0);
        let v = goal.translation.vector;
        assert!(
            (v.x - 0.012).abs() < 1e-9 && v.y.abs() < 1e-9 && (v.z - 0.042).abs() < 1e-9,
            "{v:?}"
        );
        assert!(goal.rotation.angle_to(&insert.rotation) < 1e-9);
        // Half sunk into the band: half the radius, half the lift.
        let half = searched(&SEARCH, &insert, &Point3::new(0.008, 0.0, 0.04), 12.0);
        let v = half.translation.vector;
        assert!((v.x - 0.006).abs() < 1e-9 && (v.z - (0.005 + 0.5 * 0.027)).abs() < 1e-9);
        // At a spiral's end (t = 8 s): nothing sideways, only the turn, 0.1 sin(2π 8/3).
        let end = searched(&SEARCH, &insert, &on_top, 8.0);
        assert!(end.translation.vector.xy().norm() < 1e-9);
        let expected_yaw = (0.1 * (std::f64::consts::TAU * 8.0 / 3.0).sin()).abs();
        assert!((end.rotation.angle_to(&insert.rotation) - expected_yaw).abs() < 1e-9);
    }

    #[test]
    fn the_goal_searches_only_at_the_target_and_only_when_blocked() {
        let insert = model::task::PoseSpec {
            xyz_m: [0.0, 0.0, 0.005],
            rpy_rad: [0.0, std::f64::consts::PI, 0.0],
        };
        let spec = one_target(insert, Some(SEARCH));
        let grid = TargetGrid::new(&spec).unwrap();
        let object = Isometry3::translation(0.6, 0.0, 0.0);
        let target = GridTarget {
            object,
            in_object: down_at(0.0, 0.0, 0.005),
            approach: None,
            search: Some(SEARCH),
        };
        let tool = |reference: [f64; 3], measured: [f64; 3]| ToolAt {
            reference_world_tcp: object * down_at(reference[0], reference[1], reference[2]),
            measured_world_tcp: Some(object * Point3::from(measured)),
            searching_s: Some(12.0),
        };
        // The tool held on a wall's top 8 mm off, 12 s into its search: searching, with the
        // reference 12 mm off the target, within the funnel the search widens.
        let blocked = grid.goal(&target, &tool([0.012, 0.0, 0.045], [0.008, 0.0, 0.05]));
        assert!(blocked.at_face);
        assert!((blocked.pose.translation.vector.x - 0.612).abs() < 1e-9);
        // Still descending above the face: the target, and the search's clock does not run.
        let high = ToolAt {
            searching_s: None,
            ..tool([0.0, 0.0, 0.03], [0.0, 0.0, 0.07])
        };
        let high = grid.goal(&target, &high);
        assert_eq!(
            (high.pose, high.searching, high.at_face),
            (target.world(), true, false)
        );
        // Sunk into the hole: the target.
        let sunk = grid.goal(&target, &tool([0.0, 0.0, 0.005], [0.0, 0.0, 0.02]));
        assert_eq!(sunk.pose, target.world());
        // Outside the widened funnel the guarded approach lifts.
        let lifting = grid.goal(&target, &tool([0.0, 0.03, 0.03], [0.0, 0.03, 0.06]));
        assert!(!lifting.searching && !lifting.at_face);
        assert_eq!(
            position(&(object.inverse() * lifting.pose)),
            [0.0, 0.03, 0.09]
        );
        // 12 mm off at the face, before the search has started: outside the plain funnel, so
        // the approach lifts as it would without a search.
        let before = ToolAt {
            searching_s: None,
            ..tool([0.012, 0.0, 0.045], [0.012, 0.0, 0.05])
        };
        let before = grid.goal(&target, &before);
        assert!(!before.searching);
        let lifted = (object.inverse() * before.pose).translation.vector;
        assert!((lifted - Vector3::new(0.012, 0.0, 0.09)).norm() < 1e-12);
    }
}
