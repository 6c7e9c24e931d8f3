//! `proprio-eval` as a user runs it: a policy file it cannot use is refused before any
//! episode, with the file named and nothing else on standard error.

use std::path::PathBuf;
use std::process::Command;

fn repository() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn a_missing_policy_is_the_only_thing_an_evaluation_reports() {
    let missing = std::env::temp_dir().join(format!("proprio-no-such-{}.onnx", std::process::id()));
    let output = Command::new(env!("CARGO_BIN_EXE_proprio-eval"))
        .current_dir(repository())
        .args([
            "--task",
            "assets/tasks/peg-in-hole-guarded.toml",
            "--no-random",
            "true",
        ])
        .arg("--policy")
        .arg(&missing)
        .args(["--episodes", "2", "--particles", "10", "--threads", "1"])
        .output()
        .expect("proprio-eval runs");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.starts_with("proprio-eval: "), "{stderr}");
    assert!(stderr.contains(&*missing.to_string_lossy()), "{stderr}");
    assert_eq!(
        stderr.lines().count(),
        1,
        "no progress before the error: {stderr}"
    );
    assert!(
        output.stdout.is_empty(),
        "no table: {}",
        String::from_utf8_lossy(&output.stdout)
    );
}
