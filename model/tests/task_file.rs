//! Task files: the shipped ones load; bad ones get errors naming the file, field and expectation.

use std::path::{Path, PathBuf};

use model::Task;

fn tasks_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/tasks")
}

fn shipped(name: &str) -> String {
    std::fs::read_to_string(tasks_dir().join(name)).unwrap()
}

/// Parses `text` as if it were a file in the shipped tasks folder, returning the error message.
fn error_of(text: &str) -> String {
    let path = tasks_dir().join("broken.toml");
    match Task::parse(text, &path).and_then(|task| task.robot_model().map(|_| task)) {
        Ok(_) => panic!("the task should have been refused"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn every_shipped_task_loads_with_its_robot() {
    for entry in std::fs::read_dir(tasks_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let task = Task::load(&path).unwrap_or_else(|e| panic!("{e}"));
            let robot = task.robot_model().unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(robot.dof(), task.robot.q_initial_rad.len());
        }
    }
}

#[test]
fn a_missing_file_is_named() {
    let err = Task::load(Path::new("/nonexistent/task.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("/nonexistent/task.toml") && err.contains("cannot read"),
        "{err}"
    );
}

#[test]
fn a_missing_field_is_named() {
    let text = shipped("cube-on-table.toml").replace("mass_kg = 0.4\n", "");
    let err = error_of(&text);
    assert!(
        err.contains("broken.toml") && err.contains("mass_kg"),
        "{err}"
    );
}

#[test]
fn a_wrong_type_is_named_with_its_line() {
    let text = shipped("cube-on-table.toml").replace("mass_kg = 0.4", "mass_kg = \"heavy\"");
    let err = error_of(&text);
    assert!(err.contains("broken.toml") && err.contains("line"), "{err}");
    assert!(err.contains("mass_kg") || err.contains("heavy"), "{err}");
}

#[test]
fn an_unknown_field_is_refused() {
    let text =
        shipped("cube-on-table.toml").replace("mass_kg = 0.4", "mass_kg = 0.4\nmas_kg = 1.0");
    let err = error_of(&text);
    assert!(err.contains("mas_kg"), "{err}");
}

#[test]
fn out_of_range_values_name_field_and_expectation() {
    let cases = [
        ("mass_kg = 0.4", "mass_kg = -1.0", "object.mass_kg", "> 0"),
        ("dt_s = 0.005", "dt_s = 0.0", "physics.dt_s", "(0, 0.1]"),
        ("tau_s = 0.2", "tau_s = 0.0", "object_noise.tau_s", "> 0"),
        (
            "sigma_deg = 1.0",
            "sigma_deg = -1.0",
            "encoder.sigma_deg",
            ">= 0",
        ),
        (
            "solver_iterations = 4",
            "solver_iterations = 0",
            "physics.solver_iterations",
            "1..=64",
        ),
        (
            "weight = 0.5",
            "weight = 0.0",
            "prior.mode[0].weight",
            "> 0",
        ),
        (
            "format_version = 1",
            "format_version = 2",
            "format_version",
            "1, found 2",
        ),
    ];
    for (from, to, field, expected) in cases {
        let text = shipped("cube-on-table.toml").replacen(from, to, 1);
        let err = error_of(&text);
        assert!(
            err.contains(field) && err.contains(expected),
            "{from} -> {to}: {err}"
        );
    }
}

#[test]
fn transit_values_name_field_and_expectation() {
    let cases = [
        (
            "height_m = 0.08",
            "height_m = 0.0",
            "transit.height_m",
            "> 0",
        ),
        (
            "capture_radius_m = 0.004",
            "capture_radius_m = nan",
            "transit.capture_radius_m",
            "> 0",
        ),
        (
            "funnel_slope = 0.1",
            "funnel_slope = -0.1",
            "transit.funnel_slope",
            ">= 0",
        ),
        (
            "lift_band_m = 0.01",
            "lift_band_m = 0.08",
            "transit.lift_band_m",
            "less than height_m",
        ),
        ("hold_s = 3.0", "hold_s = -3.0", "transit.hold_s", ">= 0"),
        ("hold_s = 3.0", "hold_s = inf", "transit.hold_s", "finite"),
    ];
    for (from, to, field, expected) in cases {
        let shipped = shipped("peg-in-hole-guarded.toml");
        assert!(shipped.contains(from), "{from}");
        let err = error_of(&shipped.replacen(from, to, 1));
        assert!(
            err.contains(field) && err.contains(expected),
            "{from} -> {to}: {err}"
        );
    }
}

#[test]
fn a_touch_needs_a_finite_approach_and_a_transit() {
    let shipped = shipped("peg-in-hole-touch.toml");
    let from = "approach_xyz_m = [0.0775, 0.0, 0.03]";
    assert!(shipped.contains(from));
    let err = error_of(&shipped.replacen(from, "approach_xyz_m = [inf, 0.0, 0.03]", 1));
    assert!(
        err.contains("controllers.target[2].approach_xyz_m") && err.contains("finite"),
        "{err}"
    );
    let transit = "[controllers.transit]\nheight_m = 0.08\ncapture_radius_m = 0.004\nfunnel_slope = 0.1\nlift_band_m = 0.01\n";
    assert!(shipped.contains(transit));
    let err = error_of(&shipped.replacen(transit, "", 1));
    assert!(
        err.contains("controllers.target[2].approach_xyz_m")
            && err.contains("a [controllers.transit] to approach with"),
        "{err}"
    );
}

#[test]
fn robot_dependent_fields_are_checked_against_the_urdf() {
    let base = shipped("cube-on-table.toml");
    let short = base.replace(
        "q_initial_rad = [0.0, 0.6145, 0.0, -1.6024, 0.0, 0.9247, 0.0]",
        "q_initial_rad = [0.0, 0.6145, 0.0]",
    );
    let err = error_of(&short);
    assert!(
        err.contains("robot.q_initial_rad") && err.contains("7 values"),
        "{err}"
    );
    let beyond = base.replace(
        "q_initial_rad = [0.0, 0.6145, 0.0, -1.6024, 0.0, 0.9247, 0.0]",
        "q_initial_rad = [0.0, 2.5, 0.0, -1.6024, 0.0, 0.9247, 0.0]",
    );
    let err = error_of(&beyond);
    assert!(
        err.contains("robot.q_initial_rad[1]") && err.contains("iiwa_A2"),
        "{err}"
    );
    let unknown_link = base.replace(
        "iiwa_link_5\", \"iiwa_link_7",
        "iiwa_link_5\", \"iiwa_link_99",
    );
    let err = error_of(&unknown_link);
    assert!(
        err.contains("robot.collision_ignore[0][1]") && err.contains("iiwa_link_99"),
        "{err}"
    );
}

#[test]
fn a_bad_urdf_path_names_both_files() {
    let text = shipped("cube-on-table.toml").replace("../robots/iiwa7_r800.urdf", "missing.urdf");
    let err = error_of(&text);
    assert!(
        err.contains("broken.toml") && err.contains("robot.urdf") && err.contains("missing.urdf"),
        "{err}"
    );
}

#[test]
fn a_search_is_checked_field_by_field() {
    let shipped = shipped("peg-in-hole-guarded.toml");
    let line = shipped
        .lines()
        .find(|l| l.starts_with("search = "))
        .expect("the insert has a search");
    for (from, to, field, expected) in [
        ("radius_m = 0.024", "radius_m = 0.0", "radius_m", "> 0"),
        (
            "circle_period_s = 2.0",
            "circle_period_s = nan",
            "circle_period_s",
            "> 0",
        ),
        (
            "spiral_period_s = 8.0",
            "spiral_period_s = -8.0",
            "spiral_period_s",
            "> 0",
        ),
        ("yaw_rad = 0.12", "yaw_rad = -0.1", "yaw_rad", ">= 0"),
        ("engage_m = 0.045", "engage_m = inf", "engage_m", "finite"),
        ("fade_m = 0.01", "fade_m = 0.0", "fade_m", "> 0"),
        ("press_m = 0.004", "press_m = -0.004", "press_m", "> 0"),
        ("hold_s = 8.0", "hold_s = -1.0", "hold_s", ">= 0"),
    ] {
        assert!(line.contains(from), "{from}");
        let broken = shipped.replacen(line, &line.replacen(from, to, 1), 1);
        let err = error_of(&broken);
        let field = format!("controllers.target[1].search.{field}");
        assert!(
            err.contains(&field) && err.contains(expected),
            "{from} -> {to}: {err}"
        );
    }
    let err = error_of(&shipped.replacen(line, &line.replacen("press_m", "pres_m", 1), 1));
    assert!(err.contains("pres_m"), "an unknown field is named: {err}");
}
