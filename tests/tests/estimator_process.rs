//! Simulator, rt-loop and estimator as processes over iceoryx2, in real time; the test plays the
//! policy with a fixed controller choice.

use std::time::{Duration, Instant};

use ipc::{Ipc, Publisher, Subscriber};
use shm_types::{Belief, Channel, ControllerChoice};
use system_tests::{ChildGuard, binary, task_path, unique_prefix};

#[test]
fn the_estimator_feeds_rt_loop_in_real_time() {
    let prefix = unique_prefix("est");
    let ipc = Ipc::new("est-test-policy", &prefix).unwrap();
    let beliefs: Subscriber<Belief> = ipc.subscriber(Channel::Belief).unwrap();
    let choices: Publisher<ControllerChoice> = ipc.publisher(Channel::ControllerChoice).unwrap();
    let task = task_path("cube-on-table.toml");
    let task = task.to_str().unwrap();
    let output = std::env::temp_dir().join(&prefix);
    let out = output.to_str().unwrap();
    let sim = ChildGuard::spawn(
        &binary("proprio-sim"),
        &["--task", task, "--prefix", &prefix, "--pacing", "realtime"],
    );
    let estimator = ChildGuard::spawn(
        &binary("proprio-estimator"),
        &[
            "--task",
            task,
            "--prefix",
            &prefix,
            "--particles",
            "100",
            "--output-dir",
            out,
        ],
    );
    let rt = ChildGuard::spawn(
        &binary("proprio-rt-loop"),
        &[
            "--task",
            task,
            "--prefix",
            &prefix,
            "--no-rt-scheduling",
            "--cycles",
            "1400",
            "--output-dir",
            out,
        ],
    );
    let (mut received, mut last_source, mut seq) = (0u64, 0u64, 0u64);
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(9) {
        while let Some(sample) = beliefs.receive().unwrap() {
            let belief = *sample.payload();
            assert!(
                belief.validate().is_ok(),
                "an invalid belief: {:?}",
                belief.validate()
            );
            assert!(
                belief.source_state_seq > last_source,
                "beliefs follow the states in order"
            );
            last_source = belief.source_state_seq;
            received += 1;
            if received % 100 == 1 {
                seq += 1;
                // Controller 0: above the first mode of the belief.
                let stamp = belief.header.stamp_ns;
                choices
                    .send_copy(
                        ControllerChoice::new(seq, stamp, belief.header.seq, 0, 10, None).unwrap(),
                    )
                    .unwrap();
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let (rt_ok, rt_log) = rt.wait(Duration::from_secs(20));
    let (est_ok, est_log) = estimator.terminate(Duration::from_secs(20));
    drop(sim);
    assert!(rt_ok, "rt-loop failed:\n{rt_log}");
    assert!(est_ok, "the estimator failed:\n{est_log}");
    let rt_summary = rt_log
        .lines()
        .find(|l| l.contains("cycles 1400"))
        .unwrap_or_else(|| panic!("{rt_log}"));
    let est_summary = est_log
        .lines()
        .find(|l| l.contains("beliefs"))
        .unwrap_or_else(|| panic!("{est_log}"));
    println!("{rt_summary}\n{est_summary}");
    assert!(received >= 1000, "only {received} beliefs arrived");
    let faulted: u64 = rt_summary
        .split("faulted cycles ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .expect("the summary counts faulted cycles");
    assert!(
        faulted < 140,
        "rt-loop ran its safe controller for {faulted} of 1400 cycles"
    );
    let _ = std::fs::remove_dir_all(&output);
}
