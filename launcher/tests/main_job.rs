//! The main job end to end: `proprio demo` starts the simulator, rt-loop, the estimator and the
//! policy host as processes, runs an episode of PEG-IN-HOLE with the shipped policy, reports
//! it, and leaves no shared memory behind.

mod common;

use common::{free_udp_port, run_proprio};

/// The two tests each run the whole system in real time; one at a time on a 2-core machine.
fn serial() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

#[test]
fn the_main_job_completes_end_to_end() {
    let _serial = serial();
    let output = std::env::temp_dir().join(format!("proprio-main-job-{}", std::process::id()));
    // Short episodes keep the test brief: the whole chain runs, an outcome is judged.
    let args = [
        "demo",
        "--episodes",
        "2",
        "--max-actions",
        "6",
        "--particles",
        "60",
    ];
    let stdout = run_proprio(&args, &output);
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
    // The estimator's own count, which says whether it kept up; it refused no record.
    let estimator = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("beliefs ") && l.contains(", caught up "))
        .unwrap_or_else(|| panic!("no estimator summary: {stdout}"));
    assert!(estimator.contains("refused 0,"), "{estimator}");
    assert!(stdout.contains("no shared memory left behind"), "{stdout}");
    let _ = std::fs::remove_dir_all(&output);
}

/// The hardware role swapped for the FRI bridge, talking to the fake KUKA controller (with the
/// simulated robot) over loopback UDP: simulator-backed fake controller + bridge + rt-loop +
/// estimator + policy-host run an episode.
#[test]
fn the_whole_system_runs_an_episode_over_fri() {
    let _serial = serial();
    let output = std::env::temp_dir().join(format!("proprio-fri-job-{}", std::process::id()));
    let port = free_udp_port().to_string();
    let args = ["demo", "--hardware", "fake-fri", "--episodes", "1"];
    let more = [
        "--max-actions",
        "6",
        "--particles",
        "60",
        "--fri-port",
        &port,
    ];
    let args: Vec<&str> = args.iter().chain(&more).copied().collect();
    let stdout = run_proprio(&args, &output);
    let episode = stdout
        .lines()
        .find(|l| l.starts_with("episode 1 "))
        .unwrap_or_else(|| panic!("no episode line:\n{stdout}"));
    assert!(!episode.contains(" 0 controller choices"), "{episode}");
    let bridge = stdout
        .lines()
        .find(|l| l.contains("command success rate"))
        .unwrap_or_else(|| panic!("no bridge summary:\n{stdout}"));
    let rate: f64 = bridge
        .split("command success rate ")
        .nth(1)
        .and_then(|r| r.split(';').next())
        .and_then(|r| r.trim().parse().ok())
        .unwrap_or_else(|| panic!("no rate in {bridge}"));
    // rt-loop's commands, not the bridge's holds, moved the robot. How many arrive within the
    // reply budget is a real-time figure of this shared 2-core machine (0.675 to 1.0 of the
    // cycles seen in this test), measured by `proprio bench`; a broken chain carries none.
    assert!(
        rate > 0.5,
        "rt-loop's commands reached the robot in {rate} of the cycles"
    );
    assert!(stdout.contains("no shared memory left behind"), "{stdout}");
    let _ = std::fs::remove_dir_all(&output);
}
