//! `proprio bench` end to end at a short duration: the stack over FRI, the iceoryx2 probe and
//! cyclictest run, and every histogram, plot and the report are written. Needs cyclictest
//! (Debian's rt-tests; `.ci/run` installs it if missing) and the right to use SCHED_FIFO.

use std::path::PathBuf;
use std::process::Command;

#[test]
fn the_benchmark_suite_writes_every_histogram_plot_and_the_report() {
    let output = std::env::temp_dir().join(format!("proprio-bench-{}", std::process::id()));
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("a free UDP port")
        .port();
    let repo_root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let run = Command::new(env!("CARGO_BIN_EXE_proprio"))
        .current_dir(repo_root)
        .args(["bench", "--duration", "5", "--particles", "60"])
        .args(["--fri-port", &port.to_string()])
        .arg("--output-dir")
        .arg(&output)
        .output()
        .expect("proprio starts");
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        run.status.success(),
        "proprio bench failed:\n{stdout}\n{stderr}"
    );
    for name in [
        "rt-loop-state_to_command",
        "rt-loop-cycle_compute",
        "rt-loop-period_jitter",
        "rt-loop-qp_solve",
        "ipc-one-way",
        "fri-bridge-receive-to-reply",
        "cyclictest",
    ] {
        for ext in ["hgrm", "png"] {
            let file = output.join(format!("{name}.{ext}"));
            let size = std::fs::metadata(&file).map_or(0, |m| m.len());
            assert!(size > 100, "{} missing or empty", file.display());
        }
    }
    assert!(output.join("period-jitter-vs-cyclictest.png").exists());
    let report = std::fs::read_to_string(output.join("report.md")).unwrap();
    for needle in [
        "| cyclictest (baseline) |",
        "proprio / cyclictest: p99 ",
        "- kernel: ",
        "deadline misses",
    ] {
        assert!(
            report.contains(needle),
            "report lacks `{needle}`:\n{report}"
        );
    }
    // Each histogram has samples: about 1000 cycles in 5 s at 5 ms.
    let samples: Vec<u64> = report
        .lines()
        .filter(|l| l.ends_with(".hgrm` |"))
        .map(|l| l.split('|').nth(2).unwrap().trim().parse().unwrap())
        .collect();
    assert_eq!(samples.len(), 7, "{report}");
    assert!(samples.iter().all(|&n| n > 500), "{samples:?}\n{report}");
    let _ = std::fs::remove_dir_all(&output);
}
