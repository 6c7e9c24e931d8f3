//! The estimator's configuration.

use std::path::PathBuf;

use estimator::{EstimatorConfig, InvalidField};

#[test]
fn the_shipped_example_configuration_is_valid() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../deploy/proprio.example.toml");
    let config = EstimatorConfig::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        config,
        EstimatorConfig {
            output_dir: "/var/lib/proprio/estimator".into(),
            ..EstimatorConfig::default()
        }
    );
}

#[test]
fn errors_name_the_file_and_the_field() {
    let dir = std::env::temp_dir().join(format!("estcfg{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, text, mention) in [
        (
            "count.toml",
            "[estimator]\nparticles = 0\n",
            "estimator.particles",
        ),
        (
            "frac.toml",
            "[estimator]\nresample_threshold = 1.5\n",
            "estimator.resample_threshold",
        ),
        ("typo.toml", "[estimator]\nparticle = 10\n", "particle"),
        (
            "n_g.toml",
            "[estimator]\ncomponents = 9\n",
            "estimator.components",
        ),
        (
            "shrink.toml",
            "[estimator]\nroughening = 1.5\nroughening_shrinks = true\n",
            "estimator.roughening",
        ),
        (
            "none.toml",
            "[estimator]\nthreads = 0\n",
            "estimator.threads",
        ),
        (
            "pinned.toml",
            "[estimator]\nthreads = 2\ncpu_core = 0\n",
            "estimator.threads",
        ),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let err = EstimatorConfig::load(&path).unwrap_err().to_string();
        assert!(err.contains(name) && err.contains(mention), "{name}: {err}");
    }
}

#[test]
fn the_check_names_the_field_whatever_the_source() {
    assert_eq!(EstimatorConfig::default().check(), Ok(()));
    let wide = EstimatorConfig {
        roughening: 1.5,
        roughening_shrinks: true,
        ..EstimatorConfig::default()
    };
    assert_eq!(
        wide.check().map_err(|e| e.field),
        Err("roughening"),
        "shrinkage needs a bandwidth of at most 1"
    );
    let many = EstimatorConfig {
        particles: 20_000,
        ..EstimatorConfig::default()
    };
    let err: InvalidField = many.check().unwrap_err();
    assert_eq!(err.field, "particles");
    assert!(err.to_string().contains("estimator.particles"), "{err}");
}

#[test]
fn the_inconsistency_check_needs_a_rise_and_a_fast_window_inside_the_slow_one() {
    let with = |rise: f64, fast: u32, slow: u32| {
        EstimatorConfig {
            inconsistency_rise_chi2: rise,
            inconsistency_fast_steps: fast,
            inconsistency_slow_steps: slow,
            ..EstimatorConfig::default()
        }
        .check()
        .map_err(|e| e.field)
    };
    assert_eq!(with(f64::INFINITY, 400, 4000), Ok(()), "inf turns it off");
    assert_eq!(with(0.0, 400, 4000), Err("inconsistency_rise_chi2"));
    assert_eq!(with(f64::NAN, 400, 4000), Err("inconsistency_rise_chi2"));
    assert_eq!(with(1.0, 0, 4000), Err("inconsistency_fast_steps"));
    assert_eq!(with(1.0, 4000, 4000), Err("inconsistency_fast_steps"));
    let dir = std::env::temp_dir().join(format!("estcfg-off{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("off.toml");
    std::fs::write(&path, "[estimator]\ninconsistency_rise_chi2 = inf\n").unwrap();
    let off = EstimatorConfig::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(off.inconsistency_rise_chi2, f64::INFINITY);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_command_line_names_the_flag_that_set_a_field_out_of_range() {
    use estimator::cli::Cli;
    let check = |list: &[&str]| {
        let mut all = vec!["--task".to_string(), "t.toml".to_string()];
        all.extend(list.iter().map(|s| s.to_string()));
        let cli = Cli::parse(&all).unwrap();
        let mut config = EstimatorConfig::default();
        cli.apply(&mut config);
        cli.check(&config)
    };
    assert_eq!(check(&["--particles", "500", "--threads", "2"]), Ok(()));
    for (flag, value) in [
        ("--particles", "0"),
        ("--particles", "20000"),
        ("--threads", "65"),
        ("--sigma-multiplier", "0"),
    ] {
        let e = check(&[flag, value]).unwrap_err();
        assert!(e.starts_with(&format!("{flag} {value}: expected ")), "{e}");
    }
}
