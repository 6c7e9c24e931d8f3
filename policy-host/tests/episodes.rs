//! Lockstep episodes of the benchmark tasks: reproducible, and solvable when the pose is known.

use std::path::PathBuf;

use model::task::{ObjectDimension, Task};
use policy_host::episode::chooser::RandomChooser;
use policy_host::episode::goal::marginal_entropy_bound;
use policy_host::episode::{
    Chooser, Decision, EpisodeRunner, Observability, Outcome, RunnerSettings, TruthModel,
};
use policy_host::features::{FeatureLayout, POSITION_SCALE_M};
use policy_host::policy::PolicyError;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use shm_types::{Belief, MessageKind, MsgHeader};

fn tasks_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/tasks")
}

fn task(name: &str) -> Task {
    Task::load(&tasks_dir().join(name)).expect("shipped task")
}

fn settings(observability: Observability, particles: usize) -> RunnerSettings {
    RunnerSettings {
        observability,
        estimator: estimator::EstimatorConfig {
            particles,
            ..Default::default()
        },
        rt: rt_loop::config::RtConfig::default(),
        measurement_sigma_rad: None,
        truth: TruthModel::NOMINAL,
        trace_particles: false,
    }
}

/// Plays a fixed list of controllers, then repeats the last.
struct Script(Vec<usize>, usize);

impl Chooser for Script {
    fn choose(&mut self, _: &Decision) -> Result<usize, PolicyError> {
        let action = self.0[self.1.min(self.0.len() - 1)];
        self.1 += 1;
        Ok(action)
    }
}

#[test]
fn lockstep_episodes_are_reproducible() {
    let cube = task("cube-on-table.toml");
    let run = |runner: &mut EpisodeRunner| {
        let mut chooser = RandomChooser::new(ChaCha8Rng::seed_from_u64(5));
        runner.run(3, &mut chooser).unwrap()
    };
    let mut first = EpisodeRunner::new(&cube, settings(Observability::Partial, 20)).unwrap();
    let a = run(&mut first);
    // The same seed after another episode in the same runner, and in a fresh runner.
    let _ = run(&mut first);
    let b = run(&mut first);
    let mut fresh = EpisodeRunner::new(&cube, settings(Observability::Partial, 20)).unwrap();
    let c = run(&mut fresh);
    for other in [&b, &c] {
        assert_eq!(a.outcome, other.outcome);
        assert_eq!(a.actions, other.actions);
        assert_eq!(a.steps, other.steps);
        assert_eq!(a.observations, other.observations, "bit for bit");
    }
    assert_eq!(a.observations.len(), a.actions.len() + 1);
    assert!(a.observations.iter().all(|o| o.len() == 54));
}

#[test]
fn the_simulated_encoder_noise_can_differ_from_the_filters_assumption() {
    let cube = task("cube-on-table.toml");
    let run = |measurement_sigma_rad| {
        let mut s = settings(Observability::Partial, 20);
        s.measurement_sigma_rad = measurement_sigma_rad;
        let mut runner = EpisodeRunner::new(&cube, s).unwrap();
        let mut chooser = RandomChooser::new(ChaCha8Rng::seed_from_u64(5));
        runner.run(3, &mut chooser).unwrap()
    };
    let task_sigma = run(None);
    let same = run(Some(cube.encoder.sigma_rad()));
    let exact = run(Some(0.0));
    assert_eq!(
        task_sigma.observations, same.observations,
        "None is the task's sigma"
    );
    assert_ne!(task_sigma.observations[1], exact.observations[1]);
}

#[test]
fn with_the_pose_known_a_straight_insertion_succeeds() {
    // Full observability puts the controllers on the true pose: above, then insert.
    let peg = task("peg-in-hole.toml");
    let mut runner = EpisodeRunner::new(&peg, settings(Observability::Full, 1)).unwrap();
    assert_eq!(runner.n_controllers(), 10);
    assert_eq!(runner.feature_len(), 13);
    for seed in 0..3 {
        let mut script = Script(vec![0, 0, 0, 1], 0);
        let episode = runner.run(seed, &mut script).unwrap();
        assert_eq!(
            episode.outcome,
            Outcome::Success,
            "seed {seed}: {episode:?}"
        );
        assert!(
            episode.actions.len() <= 8,
            "{} actions",
            episode.actions.len()
        );
    }
}

/// Straight from one side's probe to the opposite one and back, several times.
const SIDE_TO_SIDE: [usize; 16] = [2, 3, 3, 3, 5, 5, 5, 5, 3, 3, 3, 3, 5, 5, 5, 5];

/// How far the part's true pose moved in the plane over an episode (m).
fn pushed_m(episode: &policy_host::episode::Episode) -> f64 {
    let (first, last) = (&episode.trace[0], episode.trace.last().unwrap());
    (last.object_true.xyz_m[0] - first.object_true.xyz_m[0])
        .hypot(last.object_true.xyz_m[1] - first.object_true.xyz_m[1])
}

#[test]
fn without_guarded_approaches_pressing_through_the_hole_part_loses_it() {
    // Straight from one side's probe to the opposite one drags the part along.
    let peg = task("peg-in-hole.toml");
    assert!(
        peg.controllers.transit.is_none(),
        "the paper's straight controllers"
    );
    let mut runner = EpisodeRunner::new(&peg, settings(Observability::Full, 1)).unwrap();
    let mut script = Script(SIDE_TO_SIDE.to_vec(), 0);
    let episode = runner.run(1, &mut script).unwrap();
    assert_eq!(episode.outcome, Outcome::ObjectLost, "{episode:?}");
    // The trace shows it: one entry per observation, the truth as the one mode, and the
    // object beyond the 15 cm leash at the end.
    assert_eq!(episode.trace.len(), episode.observations.len());
    let (first, last) = (&episode.trace[0], episode.trace.last().unwrap());
    assert!(episode.trace.iter().all(|t| t.modes.len() == 1));
    assert!(last.nearest_mode_error_m().unwrap() < 1e-9);
    // The one mode is the truth, so the truth is 0 σ from the belief at every observation.
    assert_eq!(
        episode.truth_distance_sigma.len(),
        episode.observations.len()
    );
    assert!(episode.truth_distance_sigma.iter().all(|d| *d < 1e-6));
    assert!(pushed_m(&episode) > 0.15, "pushed {} m", pushed_m(&episode));
    assert!(last.time_s > first.time_s);
}

#[test]
fn guarded_approaches_cross_over_the_hole_part() {
    // The same script in the same scene with [controllers.transit]: each move lifts the peg
    // over the walls, and the part stays where it lay until the episode times out.
    let peg = task("peg-in-hole-guarded.toml");
    assert!(peg.controllers.transit.is_some());
    let mut runner = EpisodeRunner::new(&peg, settings(Observability::Full, 1)).unwrap();
    let mut script = Script(SIDE_TO_SIDE.to_vec(), 0);
    let episode = runner.run(1, &mut script).unwrap();
    assert_eq!(episode.outcome, Outcome::Timeout, "{episode:?}");
    assert!(
        pushed_m(&episode) < 0.005,
        "pushed {} m",
        pushed_m(&episode)
    );
}

#[test]
fn the_marginal_entropy_bound_of_one_gaussian_is_its_entropy() {
    let mut belief = Belief::zeroed();
    belief.header = MsgHeader::new(MessageKind::Belief, 1, 1);
    belief.n_components = 1;
    let c = &mut belief.components[0];
    c.heft = 1.0;
    c.var_position_m2 = [1e-4, 4e-4, 1e-6];
    c.var_orientation_rad2 = [1e-6, 1e-6, 0.01];
    let dims = [
        ObjectDimension::PositionX,
        ObjectDimension::PositionY,
        ObjectDimension::OrientationZ,
    ];
    let expected = 0.5
        * (3.0 * (2.0 * std::f64::consts::PI * std::f64::consts::E).ln()
            + (1e-4f64 * 4e-4 * 0.01).ln());
    assert!((marginal_entropy_bound(&belief, &dims) - expected).abs() < 1e-12);
    // Two equal, identical components add ln 2 (the discrete choice between them).
    belief.n_components = 2;
    belief.components[0].heft = 0.5;
    belief.components[1] = belief.components[0];
    let two = marginal_entropy_bound(&belief, &dims);
    assert!((two - expected - std::f64::consts::LN_2).abs() < 1e-12);
}

/// The script above, reporting made-up Q-values that name the decision they belong to.
struct ScriptWithValues(Script, Vec<f32>);

impl Chooser for ScriptWithValues {
    fn choose(&mut self, decision: &Decision) -> Result<usize, PolicyError> {
        let action = self.0.choose(decision)?;
        self.1 = vec![self.0.1 as f32; decision.n_controllers];
        Ok(action)
    }

    fn last_q_values(&self) -> Option<&[f32]> {
        Some(&self.1)
    }
}

#[test]
fn the_trace_keeps_each_decisions_q_values() {
    let peg = task("peg-in-hole.toml");
    let mut runner = EpisodeRunner::new(&peg, settings(Observability::Full, 1)).unwrap();
    let mut chooser = ScriptWithValues(Script(vec![0, 0, 0, 1], 0), Vec::new());
    let episode = runner.run(0, &mut chooser).unwrap();
    let (last, decided) = episode.trace.split_last().unwrap();
    assert_eq!(decided.len(), episode.actions.len());
    for (k, trace) in decided.iter().enumerate() {
        assert_eq!(trace.q_values, vec![(k + 1) as f32; 10], "decision {k}");
    }
    assert!(
        last.q_values.is_empty(),
        "no choice after the last observation"
    );
    // Random switching has no values to give.
    let mut random = RandomChooser::new(ChaCha8Rng::seed_from_u64(5));
    let episode = runner.run(0, &mut random).unwrap();
    assert!(episode.trace.iter().all(|t| t.q_values.is_empty()));
}

/// The TCP's position in the frame of the object's true planar pose (m).
fn tcp_in_object_m(trace: &policy_host::episode::DecisionTrace) -> [f64; 2] {
    let o = &trace.object_true;
    let (dx, dy) = (trace.tcp_m[0] - o.xyz_m[0], trace.tcp_m[1] - o.xyz_m[1]);
    let (sin, cos) = o.yaw_rad.sin_cos();
    [cos * dx + sin * dy, -sin * dx + cos * dy]
}

#[test]
fn with_the_pose_known_a_touch_stops_the_peg_at_the_face() {
    // peg-in-hole-touch.toml: 0 above, 1 insert, 2..=5 touch +x, -x, +y, -y. A touch descends
    // where the probe of peg-in-hole-guarded.toml does (2.5 mm clear of the face: the TCP, the
    // peg's centre, 77.5 mm out), then presses towards 65 mm; the +x and -y faces are 55 mm
    // out, so the peg stops against them near 75 mm, and the part stays put.
    let touch_task = task("peg-in-hole-touch.toml");
    let probe_task = task("peg-in-hole-guarded.toml");
    let mut touching = EpisodeRunner::new(&touch_task, settings(Observability::Full, 1)).unwrap();
    let mut probing = EpisodeRunner::new(&probe_task, settings(Observability::Full, 1)).unwrap();
    assert_eq!(touching.n_controllers(), 6);
    // (touch, the guarded task's probe of the same face, axis, sign)
    for (touch, probe, axis, sign) in [(2, 3, 0, 1.0), (5, 9, 1, -1.0)] {
        let seed = touch as u64;
        let end_of_move = |runner: &mut EpisodeRunner, action| {
            let mut script = Script(vec![action; 12], 0);
            let episode = runner.run(seed, &mut script).unwrap();
            let [x, y] = tcp_in_object_m(&episode.trace[11]);
            let (along, across) = if axis == 0 { (x, y) } else { (y, x) };
            (
                sign * along,
                across,
                episode.trace[11].tcp_m[2],
                pushed_m(&episode),
            )
        };
        let (touched, across, height_m, pushed) = end_of_move(&mut touching, touch);
        let (probed, ..) = end_of_move(&mut probing, probe);
        assert!(
            (0.073..0.0765).contains(&touched) && probed > touched + 0.0015,
            "touch {touch}: TCP {touched} m out, the probe's {probed} m"
        );
        assert!(across.abs() < 0.005, "touch {touch}: {across} m across");
        assert!(height_m < 0.045, "beside the wall, below its top");
        assert!(pushed < 0.002, "pushed {pushed} m");
    }
}

/// `peg-in-hole-guarded.toml` with its insert target moved by (dx, dy) m and turned by `yaw`
/// rad in the part's frame, as a belief's mode that far off would place it, with or without
/// the target's search. Parsed as if beside the shipped tasks, so that the robot's path
/// resolves.
fn guarded_with_insert_off(dx: f64, dy: f64, yaw: f64, search: bool) -> Task {
    let text = std::fs::read_to_string(tasks_dir().join("peg-in-hole-guarded.toml")).unwrap();
    let insert = "pose = { xyz_m = [0.0, 0.0, 0.0], rpy_rad = [0.0, 3.141592653589793, 0.0] }";
    let moved = format!(
        "pose = {{ xyz_m = [{dx}, {dy}, 0.0], rpy_rad = [0.0, 3.141592653589793, {yaw}] }}"
    );
    assert_eq!(text.matches(insert).count(), 1, "the shipped insert target");
    let mut text = text.replacen(insert, &moved, 1);
    if !search {
        let line = text
            .lines()
            .find(|line| line.starts_with("search = "))
            .expect("the insert's search")
            .to_string();
        text = text.replacen(&format!("{line}\n"), "", 1);
    }
    let path = tasks_dir().join("peg-in-hole-guarded-insert-off.toml");
    let task = Task::parse(&text, &path).expect("the edited task");
    assert_eq!(task.controllers.targets[1].search.is_some(), search);
    task
}

#[test]
fn a_search_finds_the_hole_that_an_insert_a_centimetre_off_misses() {
    // Full observability, the insert target off the hole as a belief's mode can be: the peg
    // lands on a wall's top. Without the search it stays there until the timeout; with it, it
    // spirals and turns under a light press until it drops in, moving the part by less than
    // 5 mm (3.4 mm in the turned case, under 0.1 mm in the others).
    for (dx, dy, yaw) in [(0.008, 0.0, 0.0), (0.01, 0.01, 0.0), (-0.01, 0.004, -0.12)] {
        for search in [false, true] {
            let task = guarded_with_insert_off(dx, dy, yaw, search);
            let mut runner = EpisodeRunner::new(&task, settings(Observability::Full, 1)).unwrap();
            let mut script = Script(vec![0, 0, 0, 1], 0);
            let episode = runner.run(1, &mut script).unwrap();
            let expected = if search {
                Outcome::Success
            } else {
                Outcome::Timeout
            };
            assert_eq!(
                episode.outcome, expected,
                "insert off by ({dx}, {dy}) m, {yaw} rad, search {search}"
            );
            assert!(
                pushed_m(&episode) < 0.005,
                "pushed {} m",
                pushed_m(&episode)
            );
        }
    }
}

#[test]
fn a_search_twice_as_wide_reaches_a_hole_the_shipped_one_misses() {
    // Full observability, the insert target 18 mm off: beyond what the shipped 24 mm spiral
    // finds, within a 48 mm one over 16 s (the same 12 mm between turns), which finds it
    // without moving the part more than a millimetre. The wider search is not the default:
    // in the closed loop it gains within chance (`peg-in-hole-guarded.eval.md`).
    for (radius_m, expected) in [(0.024, Outcome::Timeout), (0.048, Outcome::Success)] {
        let mut task = guarded_with_insert_off(0.018, 0.0, 0.0, true);
        let search = task.controllers.targets[1].search.as_mut().unwrap();
        assert_eq!(search.radius_m, 0.024, "the shipped search");
        search.spiral_period_s *= radius_m / search.radius_m;
        search.radius_m = radius_m;
        let mut runner = EpisodeRunner::new(&task, settings(Observability::Full, 1)).unwrap();
        let episode = runner.run(1, &mut Script(vec![0, 0, 0, 1], 0)).unwrap();
        assert_eq!(episode.outcome, expected, "radius {radius_m} m");
        assert!(
            pushed_m(&episode) < 0.001,
            "pushed {} m",
            pushed_m(&episode)
        );
    }
}

#[test]
fn a_search_held_for_its_hold_s_outlasts_a_choice_that_flips_away() {
    // The insert 8 mm off, chosen for two decisions only, then "above": the search has just
    // begun on the rim, and without a hold the peg is lifted off it. Held for 8 s, the search
    // runs on past the choice until the peg drops in, and the episode records the insert as
    // the action of every held decision.
    for hold_s in [0.0, 8.0] {
        let mut task = guarded_with_insert_off(0.008, 0.0, 0.0, true);
        task.controllers.targets[1].search.as_mut().unwrap().hold_s = hold_s;
        let mut runner = EpisodeRunner::new(&task, settings(Observability::Full, 1)).unwrap();
        let mut script = Script(vec![0, 0, 0, 1, 1, 0], 0);
        let episode = runner.run(1, &mut script).unwrap();
        let inserts = episode.actions.iter().filter(|&&a| a == 1).count();
        if hold_s > 0.0 {
            assert_eq!(episode.outcome, Outcome::Success, "held {hold_s} s");
            assert!(inserts > 2, "{:?}", episode.actions);
            assert!(
                episode.actions[3..].iter().all(|&a| a == 1),
                "{:?}",
                episode.actions
            );
        } else {
            assert_eq!(episode.outcome, Outcome::Timeout, "not held");
            assert_eq!(inserts, 2, "{:?}", episode.actions);
        }
    }
}

/// Inserts at the belief's component whose mean lies furthest in y from the part's true
/// position (given as a feature): the prior's other mode.
struct InsertAtTheOtherMode {
    layout: FeatureLayout,
    true_y_feature: f32,
}

impl Chooser for InsertAtTheOtherMode {
    fn choose(&mut self, decision: &Decision) -> Result<usize, PolicyError> {
        // A component's object position follows its heft and mean joints (features.rs).
        let y_offset = 1 + self.layout.n_joints + 1;
        let off = |c: &[f32]| (c[y_offset] - self.true_y_feature).abs();
        let other = decision
            .features
            .chunks_exact(self.layout.per_component())
            .enumerate()
            .max_by(|(_, a), (_, b)| off(a).total_cmp(&off(b)))
            .map_or(0, |(k, _)| k);
        let insert = 1;
        Ok(other * decision.n_controllers / self.layout.n_components + insert)
    }
}

/// The heft of the last decision's modes more than 3 cm from the part's true position.
fn heft_away_from_the_part(episode: &policy_host::episode::Episode) -> f64 {
    let last = episode.trace.last().unwrap();
    last.modes
        .iter()
        .filter(|m| m.object.planar_distance_m(&last.object_true) > 0.03)
        .map(|m| m.heft)
        .sum()
}

/// Inserts at the prior's other mode, 8 cm beside the part, for at most `decisions` decisions
/// in `task`: the outcome and the heft the filter keeps away from the part at the end.
fn insert_beside_the_part(mut task: Task, seed: u64, decisions: u32) -> (Outcome, f64) {
    task.episode.max_actions = 1;
    let mut runner = EpisodeRunner::new(&task, settings(Observability::Partial, 100)).unwrap();
    let layout = *runner.layout();
    let truth = runner.run(seed, &mut Script(vec![0], 0)).unwrap().trace[0].object_true;
    let reference_y_m = layout.pose_world_reference.translation.y;
    let true_y_feature = ((truth.xyz_m[1] - reference_y_m) / POSITION_SCALE_M) as f32;
    task.episode.max_actions = decisions;
    let mut runner = EpisodeRunner::new(&task, settings(Observability::Partial, 100)).unwrap();
    let mut chooser = InsertAtTheOtherMode {
        layout,
        true_y_feature,
    };
    let episode = runner.run(seed, &mut chooser).unwrap();
    (episode.outcome, heft_away_from_the_part(&episode))
}

#[test]
fn the_holes_floor_tells_a_peg_in_it_from_a_peg_beside_the_part() {
    // Partial observability with the guarded task's two modes 8 cm apart, narrowed to 2 mm so
    // that the peg inserted at the mode the part is not in lands on the table beside it.
    // - With a hole through to the table, the peg would be down at the table in that mode's
    //   hole as well: the mode lives on (0.38 to 0.58 of the heft on seeds 0..10), and the
    //   chooser keeps inserting beside the part until the episode ends.
    // - With the floor, the peg would stop 1.5 cm up there: the filter drops the mode, and the
    //   next "other" component is at the part, where the insert succeeds (in 9 to 13
    //   decisions).
    let text = std::fs::read_to_string(tasks_dir().join("peg-in-hole-guarded.toml")).unwrap();
    let spread = "xyz_sigma_m = [0.015, 0.015, 0.0]\nrotvec_sigma_rad = [0.0, 0.0, 0.05]";
    assert_eq!(text.matches(spread).count(), 2, "the shipped prior");
    let narrow = text.replace(
        spread,
        "xyz_sigma_m = [0.002, 0.002, 0.0]\nrotvec_sigma_rad = [0.0, 0.0, 0.01]",
    );
    let floor = "[[object.part]]\nshape = { type = \"box\", half_extents_m = [0.025, 0.025, 0.0075] }\npose = { xyz_m = [0.0, 0.0, 0.0075] }\n";
    assert_eq!(narrow.matches(floor).count(), 1, "the shipped floor");
    let path = tasks_dir().join("peg-in-hole-guarded-narrow.toml");
    let floored = Task::parse(&narrow, &path).unwrap();
    let through = Task::parse(&narrow.replacen(floor, "", 1), &path).unwrap();
    assert_eq!(through.object.parts.len() + 1, floored.object.parts.len());
    for seed in 0..3 {
        let (outcome, _) = insert_beside_the_part(floored.clone(), seed, 16);
        assert_eq!(outcome, Outcome::Success, "floored, seed {seed}");
        let (outcome, away) = insert_beside_the_part(through.clone(), seed, 16);
        assert_eq!(outcome, Outcome::Timeout, "through, seed {seed}");
        assert!(away > 0.3, "through, seed {seed}: {away} of the heft away");
    }
}

#[test]
fn the_particle_trace_holds_every_particle_with_weights_that_sum_to_one() {
    let mut peg = task("peg-in-hole-guarded.toml");
    peg.episode.max_actions = 3;
    let mut traced = settings(Observability::Partial, 20);
    traced.trace_particles = true;
    let mut runner = EpisodeRunner::new(&peg, traced).unwrap();
    let episode = runner.run(4, &mut Script(vec![7], 0)).unwrap();
    assert_eq!(
        episode.trace.len(),
        4,
        "three decisions and the last observation"
    );
    for (k, trace) in episode.trace.iter().enumerate() {
        assert_eq!(trace.particles.len(), 20, "decision {k}");
        let total: f64 = trace.particles.iter().map(|p| p.weight).sum();
        assert!(
            (total - 1.0).abs() < 1e-9,
            "decision {k}: weights sum to {total}"
        );
        assert!(trace.particles.iter().all(|p| p.weight >= 0.0
            && p.tcp_z_m.is_finite()
            && p.object.xyz_m.iter().all(|v| v.is_finite())));
    }
    // The truth's distance from the belief, in σ of its nearest mode, is kept for each
    // observation; at the start the modes are about the prior's 1.5 cm wide.
    let distances: Vec<f32> = episode
        .trace
        .iter()
        .map(|t| t.truth_distance_sigma().unwrap() as f32)
        .collect();
    assert_eq!(episode.truth_distance_sigma, distances);
    let first = &episode.trace[0];
    for mode in &first.modes {
        let [sx, sy] = mode.position_sigma_m;
        assert!(
            (0.005..0.03).contains(&sx) && (0.005..0.03).contains(&sy),
            "the first modes' σ: {:?}",
            mode.position_sigma_m
        );
    }
    // At the start: the prior's draws (its two modes 8 cm apart in y, 1.5 cm wide), all on the
    // one shared arm.
    let ys_m: Vec<f64> = first.particles.iter().map(|p| p.object.xyz_m[1]).collect();
    let y_range_m = ys_m.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - ys_m.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(y_range_m > 0.04, "the particles span {y_range_m} m in y");
    assert!(
        first
            .particles
            .iter()
            .all(|p| (p.object.xyz_m[0] - 0.6).abs() < 0.075),
        "every x within 5 sigma of the prior's 0.6 m"
    );
    assert!(first.particles.iter().all(|p| p.shared_arm));
    let spread_m = first
        .particles
        .iter()
        .map(|p| (p.tcp_z_m - first.particles[0].tcp_z_m).abs())
        .fold(0.0, f64::max);
    assert!(spread_m < 1e-9, "one shared arm: {spread_m} m apart");
    // The same episode without the option records none and is otherwise the same.
    let mut runner = EpisodeRunner::new(&peg, settings(Observability::Partial, 20)).unwrap();
    let plain = runner.run(4, &mut Script(vec![7], 0)).unwrap();
    assert!(plain.trace.iter().all(|t| t.particles.is_empty()));
    assert_eq!(plain.actions, episode.actions);
    assert_eq!(
        plain.trace.last().unwrap().object_true,
        episode.trace.last().unwrap().object_true
    );
}

#[test]
fn a_truth_heavier_and_rougher_than_the_task_file_resists_the_same_push() {
    // The straight script that drags the part off its leash in the task file's world, run in
    // a world whose part weighs three times as much and grips twice as hard (the filter and
    // the controllers keep the file's model): the part does not budge, and pressing on it
    // trips the load limit.
    let peg = task("peg-in-hole.toml");
    let push = |truth| {
        let mut s = settings(Observability::Full, 1);
        s.truth = truth;
        let mut runner = EpisodeRunner::new(&peg, s).unwrap();
        runner
            .run(1, &mut Script(SIDE_TO_SIDE.to_vec(), 0))
            .unwrap()
    };
    let nominal = push(TruthModel::NOMINAL);
    assert_eq!(nominal.outcome, Outcome::ObjectLost);
    let heavy = push(TruthModel::new(2.0, 3.0).unwrap());
    assert_eq!(heavy.outcome, Outcome::LoadLimit, "{heavy:?}");
    assert!(pushed_m(&heavy) < 0.001, "pushed {} m", pushed_m(&heavy));
}

#[test]
fn in_a_world_twice_as_rough_as_the_task_file_the_search_misses_holes_it_finds_there() {
    // Full observability, the insert target off the hole by 1 cm in x and y, and by 1 cm
    // turned by the search's full 0.12 rad: in the task file's world the search finds both
    // (the test above). With every friction coefficient doubled in the world alone, the
    // controllers and the pose left as they were, the spiral under its light press no longer
    // brings the peg in before the timeout: a truth rougher than the file is what costs the
    // closed loop most (decision 0025).
    for (dx, dy, yaw) in [(0.01, 0.01, 0.0), (-0.01, 0.004, -0.12)] {
        for (truth, expected) in [
            (TruthModel::NOMINAL, Outcome::Success),
            (TruthModel::new(2.0, 1.0).unwrap(), Outcome::Timeout),
        ] {
            let task = guarded_with_insert_off(dx, dy, yaw, true);
            let mut s = settings(Observability::Full, 1);
            s.truth = truth;
            let mut runner = EpisodeRunner::new(&task, s).unwrap();
            let episode = runner.run(1, &mut Script(vec![0, 0, 0, 1], 0)).unwrap();
            assert_eq!(
                episode.outcome, expected,
                "insert off by ({dx}, {dy}) m, {yaw} rad, friction × {}",
                truth.friction_scale
            );
        }
    }
}
