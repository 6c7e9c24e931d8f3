//! rt-loop's configuration file and command line.

use std::path::PathBuf;

use rt_loop::cli::Cli;
use rt_loop::config::{QpBackend, RtConfig, SafeMode, WakeMode};

fn write(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rtcfg{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn reads_its_own_table_and_ignores_the_others() {
    let path = write(
        "good.toml",
        "[estimator]\nparticles = 300\n\n[rt_loop]\ncpu_core = 1\nwake = \"event\"\nqp_solver = \"clarabel\"\nsafe_controller = \"retract\"\n",
    );
    let config = RtConfig::load(&path).unwrap();
    assert_eq!(config.cpu_core, Some(1));
    assert_eq!(config.wake, WakeMode::Event);
    assert_eq!(config.qp_solver, QpBackend::Clarabel);
    assert_eq!(config.safe_controller, SafeMode::Retract);
    assert_eq!(config.fifo_priority, Some(80), "defaults fill the rest");
}

#[test]
fn errors_name_the_file_and_the_field() {
    let cases = [
        ("typo.toml", "[rt_loop]\ncpu_cor = 1\n", "cpu_cor"),
        (
            "type.toml",
            "[rt_loop]\nwake = \"sometimes\"\n",
            "sometimes",
        ),
        (
            "range.toml",
            "[rt_loop]\nfifo_priority = 120\n",
            "rt_loop.fifo_priority",
        ),
        (
            "age.toml",
            "[rt_loop]\nbelief_max_age_ms = -5.0\n",
            "rt_loop.belief_max_age_ms",
        ),
        (
            "load.toml",
            "[rt_loop]\nload_limit_nm = [1.0, 0.0]\n",
            "rt_loop.load_limit_nm",
        ),
        (
            "filter.toml",
            "[rt_loop]\nload_filter_time_constant_s = -0.01\n",
            "rt_loop.load_filter_time_constant_s",
        ),
    ];
    for (name, text, mention) in cases {
        let err = RtConfig::load(&write(name, text)).unwrap_err().to_string();
        assert!(err.contains(name) && err.contains(mention), "{name}: {err}");
    }
    let missing = RtConfig::load(&PathBuf::from("/nonexistent/proprio.toml")).unwrap_err();
    assert!(missing.to_string().contains("/nonexistent/proprio.toml"));
}

#[test]
fn the_command_line_overrides_the_file() {
    let args: Vec<String> = [
        "--task",
        "t.toml",
        "--no-rt-scheduling",
        "--wake",
        "event",
        "--qp",
        "clarabel",
        "--cycles",
        "10",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let cli = Cli::parse(&args).unwrap();
    assert!(
        cli.allow_non_rt,
        "--no-rt-scheduling implies --allow-non-rt"
    );
    let mut config = RtConfig {
        cpu_core: Some(1),
        ..RtConfig::default()
    };
    cli.apply(&mut config);
    assert_eq!((config.cpu_core, config.fifo_priority), (None, None));
    assert_eq!(config.wake, WakeMode::Event);
    assert_eq!(config.qp_solver, QpBackend::Clarabel);
    assert_eq!(cli.max_cycles, Some(10));
    for (bad, reason) in [
        (vec!["--cycles", "3"], "--task is required"),
        (vec!["--task", "t", "--wake", "often"], "event or poll"),
        (vec!["--task", "t", "--frobnicate", "1"], "unknown option"),
    ] {
        let args: Vec<String> = bad.iter().map(|s| s.to_string()).collect();
        let err = Cli::parse(&args).unwrap_err();
        assert!(err.contains(reason), "{bad:?}: {err}");
    }
}

#[test]
fn the_shipped_example_configuration_is_valid() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../deploy/proprio.example.toml");
    let config = RtConfig::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(config.cpu_core, Some(1));
    assert_eq!(config.wake, WakeMode::Poll);
}
