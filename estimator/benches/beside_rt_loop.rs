//! The estimator in real time beside rt-loop on this 2-core machine: `proprio-sim` (real time),
//! `proprio-rt-loop` (core 1, SCHED_FIFO 80 where allowed) and `proprio-estimator` (core 0) as
//! processes; this process plays the policy and sends the robot pressing on the faces of the
//! cube's first mode in turn, so that many particles are in contact. For each particle count
//! it reports the estimator's step time and whether it kept up: records it had to catch up on
//! or drop, and cycles rt-loop spent on a stale belief.
//!
//!     cargo build --release --bins && cargo bench -p estimator --bench beside_rt_loop
//!
//! `PROPRIO_BENCH_SECONDS` sets the duration per particle count (default 20);
//! `PROPRIO_PARTICLE_COUNTS` the counts (default "300,200,150").

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use ipc::{Ipc, Publisher, Subscriber};
use shm_types::{Belief, Channel, ControllerChoice};

fn binary(name: &str) -> PathBuf {
    let path = PathBuf::from(env!("CARGO_BIN_EXE_proprio-estimator")).with_file_name(name);
    assert!(
        path.exists(),
        "{} is missing: run `cargo build --release --bins` first",
        path.display()
    );
    path
}

fn terminate(child: Child) -> String {
    // SAFETY: kill with a valid pid and signal has no memory-safety preconditions.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
    let output = child.wait_with_output().expect("child output");
    String::from_utf8_lossy(&output.stderr).into_owned()
}

fn run(particles: usize, seconds: u64) {
    let prefix = format!("beside{}n{particles}", std::process::id());
    let dir = std::env::temp_dir().join(&prefix);
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("proprio.toml");
    std::fs::write(
        &config,
        "[rt_loop]\ncpu_core = 1\nfifo_priority = 80\n\n[estimator]\ncpu_core = 0\n",
    )
    .unwrap();
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let task = repo.join("assets/tasks/cube-on-table.toml");
    let (task, config, out) = (
        task.to_str().unwrap(),
        config.to_str().unwrap(),
        dir.to_str().unwrap(),
    );
    let ipc = Ipc::new("beside-policy", &prefix).unwrap();
    let beliefs: Subscriber<Belief> = ipc.subscriber(Channel::Belief).unwrap();
    let choices: Publisher<ControllerChoice> = ipc.publisher(Channel::ControllerChoice).unwrap();
    let spawn = |name: &str, args: &[&str]| {
        Command::new(binary(name))
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("process starts")
    };
    let sim = spawn(
        "proprio-sim",
        &["--task", task, "--prefix", &prefix, "--pacing", "realtime"],
    );
    let estimator = spawn(
        "proprio-estimator",
        &[
            "--task",
            task,
            "--prefix",
            &prefix,
            "--config",
            config,
            "--particles",
            &particles.to_string(),
            "--output-dir",
            out,
        ],
    );
    let cycles = (seconds * 200).to_string();
    let rt = spawn(
        "proprio-rt-loop",
        &[
            "--task",
            task,
            "--prefix",
            &prefix,
            "--config",
            config,
            "--allow-non-rt",
            "--cycles",
            &cycles,
            "--output-dir",
            out,
        ],
    );
    let start = Instant::now();
    let mut seq = 0;
    // Above the cube, then pressing on each face in turn, two seconds each.
    let plan = [0u32, 1, 0, 2, 0, 3, 0, 4];
    while start.elapsed() < Duration::from_secs(seconds + 2) {
        while let Ok(Some(sample)) = beliefs.receive() {
            let belief = *sample.payload();
            if belief.header.seq % 100 == 1 {
                seq += 1;
                let index = plan[(start.elapsed().as_secs() / 2) as usize % plan.len()];
                let choice = ControllerChoice::new(
                    seq,
                    belief.header.stamp_ns,
                    belief.header.seq,
                    index,
                    10,
                    None,
                )
                .unwrap();
                let _ = choices.send_copy(choice);
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let rt_log = String::from_utf8_lossy(&rt.wait_with_output().unwrap().stderr).into_owned();
    let est_log = terminate(estimator);
    let _ = terminate(sim);
    let pick = |log: &str, key: &str| {
        log.lines()
            .find(|l| l.contains(key))
            .unwrap_or("(missing)")
            .trim_start_matches("proprio-rt-loop: ")
            .trim_start_matches("proprio-estimator: ")
            .to_string()
    };
    println!(
        "N_P = {particles}, {seconds} s\n  estimator: {}\n  rt-loop:   {}",
        pick(&est_log, "beliefs"),
        pick(&rt_log, &format!("cycles {cycles}"))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn main() {
    let seconds = std::env::var("PROPRIO_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let counts: Vec<usize> = std::env::var("PROPRIO_PARTICLE_COUNTS")
        .unwrap_or_else(|_| "300,200,150".to_string())
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    println!("estimator beside rt-loop in real time, robot pressing on the cube's faces");
    for n in counts {
        run(n, seconds);
    }
}
