//! Cross-process state → command latency: `proprio-sim` in real time publishes each state,
//! `proprio-rt-loop` answers it, while a busy loop keeps the other core loaded.
//!
//! The simulator and the load share core 0; rt-loop is pinned to core 1 with SCHED_FIFO 80
//! (where the host allows it; otherwise it runs with loud warnings and says so). This process
//! plays the estimator and the policy: a belief at the cube's prior modes for every state and a
//! new controller choice every half second, so every cycle runs a Cartesian QP controller. Both
//! wake-up modes are measured in the same run. Needs the release binaries:
//!
//!     cargo build --release --bins && cargo bench -p rt-loop --bench state_to_command
//!
//! `PROPRIO_BENCH_SECONDS` sets the duration per mode (default 30).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use ipc::{Ipc, Publisher, Subscriber};
use shm_types::{Belief, Channel, ControllerChoice, JointState, MessageKind, MsgHeader};

fn binary(name: &str) -> PathBuf {
    let rt_loop = PathBuf::from(env!("CARGO_BIN_EXE_proprio-rt-loop"));
    let path = rt_loop.with_file_name(name);
    assert!(
        path.exists(),
        "{} is missing: run `cargo build --release --bins` first",
        path.display()
    );
    path
}

fn busy_core_0(stop: Arc<AtomicBool>) -> std::thread::JoinHandle<u64> {
    std::thread::spawn(move || {
        if let Some(core) =
            core_affinity::get_core_ids().and_then(|c| c.into_iter().find(|c| c.id == 0))
        {
            core_affinity::set_for_current(core);
        }
        let mut spins = 0u64;
        while !stop.load(Ordering::Relaxed) {
            spins = spins.wrapping_add(1);
            std::hint::spin_loop();
        }
        spins
    })
}

fn run(wake: &str, seconds: u64, repo: &Path) -> String {
    let prefix = format!("bench{}{wake}", std::process::id());
    let dir = std::env::temp_dir().join(&prefix);
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("rt.toml");
    std::fs::write(
        &config,
        format!("[rt_loop]\ncpu_core = 1\nfifo_priority = 80\nwake = \"{wake}\"\n"),
    )
    .unwrap();
    let task = repo.join("assets/tasks/cube-on-table.toml");
    // The hardware role is real-time too where the host allows it (SCHED_FIFO 70, below
    // rt-loop's 80), so the load on its core delays neither its states nor their stamps.
    let fifo = Command::new("chrt")
        .args(["-f", "70", "true"])
        .status()
        .is_ok_and(|s| s.success());
    let mut launcher = Command::new("taskset");
    launcher.args(["-c", "0"]);
    if fifo {
        launcher.args(["chrt", "-f", "70"]);
    }
    let mut sim = launcher
        .arg(binary("proprio-sim"))
        .args([
            "--task",
            task.to_str().unwrap(),
            "--prefix",
            &prefix,
            "--pacing",
            "realtime",
        ])
        .stderr(Stdio::null())
        .spawn()
        .expect("taskset and proprio-sim start");
    let cycles = (seconds * 200).to_string();
    let steering = Steering::new(&prefix);
    let mut rt_loop = Command::new(binary("proprio-rt-loop"))
        .args([
            "--task",
            task.to_str().unwrap(),
            "--prefix",
            &prefix,
            "--config",
            config.to_str().unwrap(),
        ])
        .args([
            "--allow-non-rt",
            "--cycles",
            &cycles,
            "--output-dir",
            dir.to_str().unwrap(),
        ])
        .stderr(Stdio::piped())
        .spawn()
        .expect("proprio-rt-loop starts");
    while rt_loop.try_wait().expect("rt-loop status").is_none() {
        steering.steer();
        std::thread::sleep(Duration::from_micros(500));
    }
    let output = rt_loop.wait_with_output().expect("rt-loop output");
    let _ = sim.kill();
    let _ = sim.wait();
    let stderr = String::from_utf8_lossy(&output.stderr);
    let mut lines: Vec<String> = stderr
        .lines()
        .filter(|l| {
            l.contains("WARNING")
                || l.contains("state_to_command:")
                || l.contains("cycle_compute:")
                || l.contains("deadline misses")
        })
        .map(|l| l.trim_start_matches("proprio-rt-loop: ").to_string())
        .collect();
    let sim_policy = if fifo {
        "SCHED_FIFO 70"
    } else {
        "SCHED_OTHER (chrt refused)"
    };
    lines.insert(
        0,
        format!(
            "wake = {wake}, {seconds} s, simulator {sim_policy}, histograms in {}",
            dir.display()
        ),
    );
    lines.join("\n  ")
}

/// The estimator's and the policy's outputs, played by this process.
struct Steering {
    _ipc: Ipc,
    states: Subscriber<JointState>,
    belief: Publisher<Belief>,
    choice: Publisher<ControllerChoice>,
}

impl Steering {
    fn new(prefix: &str) -> Self {
        let ipc = Ipc::new("bench-steering", prefix).unwrap();
        Self {
            states: ipc.subscriber(Channel::JointState).unwrap(),
            belief: ipc.publisher(Channel::Belief).unwrap(),
            choice: ipc.publisher(Channel::ControllerChoice).unwrap(),
            _ipc: ipc,
        }
    }

    fn steer(&self) {
        while let Ok(Some(sample)) = self.states.receive() {
            let (seq, stamp) = (sample.header.seq, sample.header.stamp_ns);
            let _ = self.belief.send_copy(cube_belief(seq, stamp));
            if seq % 100 == 1 {
                let index = ((seq / 100) % 10) as u32;
                let choice = ControllerChoice::new(seq, stamp, seq, index, 10, None).unwrap();
                let _ = self.choice.send_copy(choice);
            }
        }
    }
}

/// Both prior modes of the cube task as a two-component belief.
fn cube_belief(seq: u64, stamp_ns: u64) -> Belief {
    let mut b = Belief::zeroed();
    b.header = MsgHeader::new(MessageKind::Belief, seq, stamp_ns);
    b.source_state_seq = seq;
    b.n_components = 2;
    b.n_joints = 7;
    b.n_particles = 300;
    b.effective_sample_size = 300.0;
    for (c, y) in b.components.iter_mut().zip([0.12, -0.12]) {
        c.heft = 0.5;
        c.position_m = [0.6, y, 0.04];
        c.orientation_wxyz = [1.0, 0.0, 0.0, 0.0];
        c.var_position_m2 = [1e-4; 3];
    }
    b
}

fn main() {
    let seconds: u64 = std::env::var("PROPRIO_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(30);
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let stop = Arc::new(AtomicBool::new(false));
    let load = busy_core_0(Arc::clone(&stop));
    println!(
        "state -> command latency, proprio-sim (real time, core 0) -> proprio-rt-loop (core 1), core 0 busy"
    );
    for wake in ["poll", "event"] {
        println!("{}", run(wake, seconds, &repo));
    }
    stop.store(true, Ordering::Relaxed);
    load.join().unwrap();
}
