//! The simulated stack as installed: `deploy/install.sh` into a scratch root, then the processes
//! of `proprio-sim.target` started with the command lines of their units (environment file and
//! paths resolved under the root, as systemd would). The estimator is killed mid-run and started
//! again: rt-loop holds (stale-belief fallbacks counted), then resumes with fresh beliefs.
//!
//! The one difference from the units: `--allow-non-rt` for rt-loop, because outside systemd no
//! `LimitRTPRIO=` or `LimitMEMLOCK=` applies and the test host may refuse SCHED_FIFO.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use ipc::Ipc;
use shm_types::{Belief, Channel, Health, ProcessKind};
use system_tests::{ChildGuard, binary, poll_until, repo_root, unique_prefix};

fn install(root: &Path) {
    let bin_dir = binary("proprio-rt-loop").parent().unwrap().to_path_buf();
    let ok = Command::new("bash")
        .arg(repo_root().join("deploy/install.sh"))
        .args([
            "--root".as_ref(),
            root.as_os_str(),
            "--bin-dir".as_ref(),
            bin_dir.as_os_str(),
        ])
        .status()
        .unwrap()
        .success();
    assert!(ok, "install.sh failed");
}

/// The unit's ExecStart, as systemd would run it under `root`.
fn command_line(root: &Path, unit: &str, env: &HashMap<String, String>) -> Vec<String> {
    let text = std::fs::read_to_string(root.join("etc/systemd/system").join(unit)).unwrap();
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("ExecStart="))
        .unwrap_or_else(|| panic!("{unit} has no ExecStart"));
    line.split_whitespace()
        .map(|word| {
            let word = env.iter().fold(word.to_string(), |w, (k, v)| {
                w.replace(&format!("${{{k}}}"), v)
            });
            rooted(root, &word)
        })
        .collect()
}

/// Absolute install paths moved under the scratch root.
fn rooted(root: &Path, word: &str) -> String {
    ["/opt/proprio", "/etc/proprio", "/var/lib/proprio"]
        .iter()
        .find(|p| word.starts_with(*p))
        .map_or(word.to_string(), |_| {
            root.join(word.trim_start_matches('/'))
                .to_string_lossy()
                .to_string()
        })
}

fn environment(root: &Path, prefix: &str) -> HashMap<String, String> {
    let text = std::fs::read_to_string(root.join("etc/proprio/environment")).unwrap();
    let mut env: HashMap<String, String> = text
        .lines()
        .filter(|l| !l.starts_with('#') && l.contains('='))
        .map(|l| {
            let (k, v) = l.split_once('=').unwrap();
            (k.to_string(), v.to_string())
        })
        .collect();
    env.insert("PROPRIO_PREFIX".to_string(), prefix.to_string());
    env
}

fn start(root: &Path, unit: &str, env: &HashMap<String, String>, extra: &[&str]) -> ChildGuard {
    let line = command_line(root, unit, env);
    let args: Vec<&str> = line[1..]
        .iter()
        .map(String::as_str)
        .chain(extra.iter().copied())
        .collect();
    ChildGuard::spawn_in(
        &PathBuf::from(&line[0]),
        &args,
        &root.join("var/lib/proprio"),
    )
}

/// rt-loop's newest health, waiting at most `timeout` for one newer than `after_seq`.
fn rt_health(sub: &ipc::Subscriber<Health>, after_seq: u64, timeout: Duration) -> Health {
    poll_until(timeout, "rt-loop health", || {
        let mut newest = None;
        while let Some(s) = sub.receive().unwrap() {
            newest = Some(*s.payload());
        }
        newest.filter(|h| h.header.seq > after_seq)
    })
}

#[test]
fn the_installed_simulated_stack_rides_out_an_estimator_restart() {
    let root = std::env::temp_dir().join(format!("proprio-stack-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    install(&root);
    std::fs::create_dir_all(root.join("var/lib/proprio")).unwrap();
    let prefix = unique_prefix("stack");
    let env = environment(&root, &prefix);
    let ipc = Ipc::new("stack-test", &prefix).unwrap();
    let health = ipc
        .subscriber::<Health>(Channel::Health(ProcessKind::RtLoop))
        .unwrap();
    let beliefs = ipc.subscriber::<Belief>(Channel::Belief).unwrap();

    let rt = start(&root, "proprio-rt-loop.service", &env, &["--allow-non-rt"]);
    let _sim = start(&root, "proprio-sim.service", &env, &[]);
    let estimator = start(&root, "proprio-estimator.service", &env, &[]);
    let _policy = start(&root, "proprio-policy-host.service", &env, &[]);

    poll_until(Duration::from_secs(60), "the first belief", || {
        beliefs.receive().unwrap().map(drop)
    });
    std::thread::sleep(Duration::from_secs(2));
    let before = rt_health(&health, 0, Duration::from_secs(5));

    drop(estimator); // SIGKILL: the estimator dies without a clean stop.
    std::thread::sleep(Duration::from_secs(2));
    let during = rt_health(&health, before.header.seq, Duration::from_secs(5));
    assert!(
        during.stale_inputs > before.stale_inputs + 50,
        "rt-loop counted no stale beliefs: before {before:?}, during {during:?}"
    );
    assert!(
        during.cycles > before.cycles + 200,
        "rt-loop kept cycling: {during:?}"
    );

    let restart_ns = ipc::clock::monotonic_ns();
    let estimator = start(&root, "proprio-estimator.service", &env, &[]);
    let start_wait = Instant::now();
    // A belief of a state measured after the restart (the simulator stamps on this clock).
    poll_until(Duration::from_secs(60), "beliefs after the restart", || {
        beliefs
            .receive()
            .unwrap()
            .filter(|b| b.header.stamp_ns > restart_ns)
            .map(drop)
    });
    println!("beliefs again after {:?}", start_wait.elapsed());
    std::thread::sleep(Duration::from_secs(2));
    let resumed = rt_health(&health, during.header.seq, Duration::from_secs(5));
    std::thread::sleep(Duration::from_secs(2));
    let later = rt_health(&health, resumed.header.seq, Duration::from_secs(5));
    let stale_rate = |a: &Health, b: &Health| {
        (b.stale_inputs - a.stale_inputs) as f64 / (b.cycles - a.cycles).max(1) as f64
    };
    println!(
        "stale beliefs per cycle: without the estimator {:.2}, after its restart {:.3}",
        stale_rate(&before, &during),
        stale_rate(&resumed, &later)
    );
    assert!(
        stale_rate(&resumed, &later) < 0.2,
        "rt-loop did not resume: {resumed:?} → {later:?}"
    );
    drop(estimator);
    let (ok, stderr) = rt.terminate(Duration::from_secs(20));
    assert!(ok, "rt-loop did not stop cleanly:\n{stderr}");
    let _ = std::fs::remove_dir_all(&root);
}
