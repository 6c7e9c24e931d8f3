//! The simulated stack as installed: `deploy/install.sh` into a scratch root, then the processes
//! of `proprio-sim.target` started with the command lines of their units and the installed
//! configuration (its paths moved under the root, its prefix made this test's own). The estimator is killed mid-run and started
//! again: rt-loop holds (stale-belief fallbacks counted), then resumes with fresh beliefs.
//!
//! The one difference from the units: `--allow-non-rt` for rt-loop, because outside systemd no
//! `LimitRTPRIO=` or `LimitMEMLOCK=` applies and the test host may refuse SCHED_FIFO.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use ipc::Ipc;
use shm_types::{Belief, Channel, Health, ProcessKind};
use system_tests::{ChildGuard, install_into, poll_until, unique_prefix};

/// The unit's ExecStart, with its paths under `root`.
fn command_line(root: &Path, unit: &str) -> Vec<String> {
    let text = std::fs::read_to_string(root.join("etc/systemd/system").join(unit)).unwrap();
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("ExecStart="))
        .unwrap_or_else(|| panic!("{unit} has no ExecStart"));
    line.split_whitespace()
        .map(|word| rooted(root, word))
        .collect()
}

/// Absolute install paths moved under the scratch root.
fn rooted(root: &Path, text: &str) -> String {
    ["/opt/proprio", "/etc/proprio", "/var/lib/proprio"]
        .iter()
        .fold(text.to_string(), |t, p| {
            t.replace(p, &root.join(p.trim_start_matches('/')).to_string_lossy())
        })
}

/// The installed configuration as an operator would adapt it to this host: its paths under the
/// root, the service prefix this test's own, and the estimator's particles at the 150 its
/// comment says a 2-core host keeps up with under contact (the paper's 300 fall behind here
/// once the policy drives into contact, and the stale beliefs would be the host's, not the
/// restart's).
fn adapt_configuration(root: &Path, prefix: &str) {
    let file = root.join("etc/proprio/proprio.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    let text = rooted(root, &text)
        .replace("prefix = \"proprio\"", &format!("prefix = \"{prefix}\""))
        .replace("particles = 300", "particles = 150");
    assert!(
        text.contains(prefix),
        "the installed configuration names a prefix"
    );
    assert!(
        text.contains("particles = 150"),
        "the installed configuration sets the estimator's particles"
    );
    std::fs::write(&file, text).unwrap();
}

fn start(root: &Path, unit: &str, extra: &[&str]) -> ChildGuard {
    let line = command_line(root, unit);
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
    install_into(&root);
    std::fs::create_dir_all(root.join("var/lib/proprio")).unwrap();
    let prefix = unique_prefix("stack");
    adapt_configuration(&root, &prefix);
    let ipc = Ipc::new("stack-test", &prefix).unwrap();
    let health = ipc
        .subscriber::<Health>(Channel::Health(ProcessKind::RtLoop))
        .unwrap();
    let beliefs = ipc.subscriber::<Belief>(Channel::Belief).unwrap();

    let rt = start(&root, "proprio-rt-loop.service", &["--allow-non-rt"]);
    let _sim = start(&root, "proprio-sim.service", &[]);
    let estimator = start(&root, "proprio-estimator.service", &[]);
    let _policy = start(&root, "proprio-policy-host.service", &[]);

    poll_until(Duration::from_secs(60), "the first belief", || {
        beliefs.receive().unwrap().map(drop)
    });
    std::thread::sleep(Duration::from_secs(2));
    let first = rt_health(&health, 0, Duration::from_secs(5));
    std::thread::sleep(Duration::from_secs(2));
    let before = rt_health(&health, first.header.seq, Duration::from_secs(5));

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
    let estimator = start(&root, "proprio-estimator.service", &[]);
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
        "stale beliefs per cycle: before the kill {:.3}, without the estimator {:.2}, after its \
         restart {:.3}",
        stale_rate(&first, &before),
        stale_rate(&before, &during),
        stale_rate(&resumed, &later)
    );
    // Behaviour, not speed: beliefs reach the rt-loop again. How many cycles still see a stale
    // one depends on how fast the estimator runs beside the other processes on this host (from
    // 0.02 to 0.52 on a 2-core machine with 150 particles, with either roughening of decision
    // 0007); without the estimator every cycle does.
    assert!(
        stale_rate(&resumed, &later) < 0.9 * stale_rate(&before, &during),
        "rt-loop did not resume: {resumed:?} → {later:?}"
    );
    drop(estimator);
    let (ok, stderr) = rt.terminate(Duration::from_secs(20));
    assert!(ok, "rt-loop did not stop cleanly:\n{stderr}");
    let _ = std::fs::remove_dir_all(&root);
}
