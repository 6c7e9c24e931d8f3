//! `proprio bench` end to end at a short duration: the stack over FRI, the iceoryx2 probe and
//! cyclictest run, and every histogram, plot and the report are written. Needs cyclictest
//! (Debian's rt-tests; `.ci/run` installs it if missing) and the right to use SCHED_FIFO.

mod common;

use common::{free_udp_port, run_proprio};

#[test]
fn the_benchmark_suite_writes_every_histogram_plot_and_the_report() {
    let output = std::env::temp_dir().join(format!("proprio-bench-{}", std::process::id()));
    let port = free_udp_port().to_string();
    let args = [
        "bench",
        "--duration",
        "5",
        "--particles",
        "60",
        "--fri-port",
        &port,
    ];
    run_proprio(&args, &output);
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
