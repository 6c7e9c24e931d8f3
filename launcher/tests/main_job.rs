//! The main job end to end: `proprio demo` starts the simulator, rt-loop, the estimator and the
//! policy host as processes, runs an episode of PEG-IN-HOLE with the shipped policy, reports
//! it, and leaves no shared memory behind.

use std::path::PathBuf;
use std::process::Command;

#[test]
fn the_main_job_completes_end_to_end() {
    let output = std::env::temp_dir().join(format!("proprio-main-job-{}", std::process::id()));
    // Short episodes keep the test brief: the whole chain runs, an outcome is judged.
    // The other process binaries are built beside it by `cargo test --workspace`.
    let repo_root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let run = Command::new(env!("CARGO_BIN_EXE_proprio"))
        .current_dir(repo_root)
        .args([
            "demo",
            "--episodes",
            "2",
            "--max-actions",
            "6",
            "--particles",
            "60",
        ])
        .arg("--output-dir")
        .arg(&output)
        .output()
        .expect("proprio starts");
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        run.status.success(),
        "proprio demo failed:\n{stdout}\n{stderr}"
    );
    let episodes: Vec<&str> = stdout
        .lines()
        .filter(|l| l.starts_with("episode "))
        .collect();
    assert_eq!(episodes.len(), 2, "{stdout}");
    for line in &episodes {
        // Each episode saw choices from the policy and beliefs from the estimator.
        let count = |unit: &str| -> u64 {
            let before = line.split(&format!(" {unit}")).next().unwrap();
            before.rsplit(' ').next().unwrap().parse().unwrap()
        };
        assert!(count("controller choices") >= 1, "{line}");
        assert!(count("beliefs") >= 100, "{line}");
    }
    assert!(stdout.contains("success rate: "), "{stdout}");
    assert!(stdout.contains("state_to_command: n "), "{stdout}");
    assert!(stdout.contains("no shared memory left behind"), "{stdout}");
    let _ = std::fs::remove_dir_all(&output);
}
