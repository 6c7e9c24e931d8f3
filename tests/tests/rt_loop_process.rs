//! rt-loop as a process, against the simulator in real time, over iceoryx2.

use std::path::Path;
use std::time::{Duration, Instant};

use ipc::{Ipc, Publisher, Subscriber};
use shm_types::{Belief, Channel, ControllerChoice, JointState, MessageKind, MsgHeader};
use system_tests::{ChildGuard, binary, task_path, unique_prefix};

/// The estimator's and the policy's outputs, faked by the test: a belief at the cube's prior
/// mean every state, and a new controller choice every half second.
struct Steering {
    _ipc: Ipc,
    states: Subscriber<JointState>,
    belief: Publisher<Belief>,
    choice: Publisher<ControllerChoice>,
    seq: u64,
}

impl Steering {
    fn new(prefix: &str) -> Self {
        let ipc = Ipc::new("rt-test-steering", prefix).unwrap();
        Self {
            states: ipc.subscriber(Channel::JointState).unwrap(),
            belief: ipc.publisher(Channel::Belief).unwrap(),
            choice: ipc.publisher(Channel::ControllerChoice).unwrap(),
            _ipc: ipc,
            seq: 0,
        }
    }

    fn steer_for(&mut self, duration: Duration) {
        let start = Instant::now();
        while start.elapsed() < duration {
            while let Some(sample) = self.states.receive().unwrap() {
                let state = *sample.payload();
                self.seq += 1;
                let stamp = state.header.stamp_ns;
                self.belief.send_copy(cube_belief(self.seq, stamp)).unwrap();
                if self.seq % 100 == 1 {
                    let index = ((self.seq / 100) % 5) as u32;
                    let choice =
                        ControllerChoice::new(self.seq, stamp, self.seq, index, 10, None).unwrap();
                    self.choice.send_copy(choice).unwrap();
                }
            }
            std::thread::sleep(Duration::from_micros(500));
        }
    }
}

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

fn total_count(hgrm: &Path) -> u64 {
    let text = std::fs::read_to_string(hgrm).unwrap_or_else(|e| panic!("{}: {e}", hgrm.display()));
    let line = text
        .lines()
        .find(|l| l.contains("Total count"))
        .unwrap_or_else(|| panic!("{} has no summary line", hgrm.display()));
    line.rsplit('=')
        .next()
        .unwrap()
        .trim()
        .trim_end_matches(']')
        .trim()
        .parse()
        .unwrap()
}

#[test]
fn sixty_seconds_in_real_time_with_histograms_written() {
    let prefix = unique_prefix("rt60");
    let output = std::env::temp_dir().join(&prefix);
    let mut steering = Steering::new(&prefix);
    let task = task_path("cube-on-table.toml");
    let task = task.to_str().unwrap();
    let sim = ChildGuard::spawn(
        &binary("proprio-sim"),
        &["--task", task, "--prefix", &prefix, "--pacing", "realtime"],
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
            "12000",
            "--output-dir",
            output.to_str().unwrap(),
        ],
    );
    steering.steer_for(Duration::from_secs(61));
    let (ok, stderr) = rt.wait(Duration::from_secs(30));
    drop(sim);
    assert!(ok, "rt-loop failed:\n{stderr}");
    let summary = stderr
        .lines()
        .find(|l| l.contains("cycles 12000"))
        .unwrap_or_else(|| panic!("no summary:\n{stderr}"));
    println!("{summary}");
    for name in [
        "state_to_command",
        "cycle_compute",
        "period_jitter",
        "qp_solve",
        "belief_age",
        "choice_age",
    ] {
        let path = output.join(format!("rt-loop-{name}.hgrm"));
        let n = total_count(&path);
        assert!(n > 10_000, "{name}: only {n} samples");
    }
    assert!(
        stderr.contains("WARNING"),
        "running without SCHED_FIFO is announced:\n{stderr}"
    );
    let _ = std::fs::remove_dir_all(&output);
}
