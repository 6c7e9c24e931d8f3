//! The simulator process driven over real iceoryx2 channels by a client in this test process.

use std::f64::consts::PI;
use std::time::{Duration, Instant};

use ipc::{Ipc, Notifier, Publisher, Subscriber};
use shm_types::{
    Channel, CommandMode, GroundTruth, JointCommand, JointState, JointStateFlags, SimControl,
};
use system_tests::{ChildGuard, binary, poll_until, task_path, unique_prefix};

const TIMEOUT: Duration = Duration::from_secs(20);
const DT_S: f64 = 0.005;

/// The test's side of the channels: what rt-loop and an evaluator would hold.
struct Client {
    _ipc: Ipc,
    states: Subscriber<JointState>,
    truth: Subscriber<GroundTruth>,
    commands: Publisher<JointCommand>,
    command_ready: Notifier,
    control: Publisher<SimControl>,
    command_seq: u64,
}

impl Client {
    /// Opens the services before the simulator starts, so no state is missed.
    fn new(prefix: &str) -> Self {
        let ipc = Ipc::new("sim-test-client", prefix).unwrap();
        Self {
            states: ipc.subscriber(Channel::JointState).unwrap(),
            truth: ipc.subscriber(Channel::GroundTruth).unwrap(),
            commands: ipc.publisher(Channel::JointCommand).unwrap(),
            command_ready: ipc.notifier(Channel::JointCommandReady).unwrap(),
            control: ipc.publisher(Channel::SimControl).unwrap(),
            _ipc: ipc,
            command_seq: 0,
        }
    }

    fn next_state(&self) -> JointState {
        poll_until(TIMEOUT, "a joint state", || {
            self.states.receive().unwrap().map(|s| *s.payload())
        })
    }

    fn truth_of(&self, state: &JointState) -> GroundTruth {
        poll_until(TIMEOUT, "the ground truth of a state", || {
            self.truth
                .receive()
                .unwrap()
                .map(|s| *s.payload())
                .filter(|t| t.header.seq == state.header.seq)
        })
    }

    fn answer(&mut self, state: &JointState, q: &[f64], qd: &[f64], qdd: &[f64]) {
        self.command_seq += 1;
        let command =
            JointCommand::new(self.command_seq, state, CommandMode::Track, q, qd, qdd).unwrap();
        self.commands.send_copy(command).unwrap();
        self.command_ready.notify().unwrap();
    }
}

fn start_sim(prefix: &str, extra: &[&str]) -> ChildGuard {
    let task = task_path("cube-on-table.toml");
    let mut args = vec!["--task", task.to_str().unwrap(), "--prefix", prefix];
    args.extend_from_slice(extra);
    ChildGuard::spawn(&binary("proprio-sim"), &args)
}

/// q_d(t) = q0 + a (1 − cos 2πft) on three joints, with its derivatives.
fn wave(q0: &[f64], t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (a, w) = (0.15, 2.0 * PI * 0.5);
    let moving = [0, 1, 3];
    let mut q = q0.to_vec();
    let mut qd = vec![0.0; q0.len()];
    let mut qdd = vec![0.0; q0.len()];
    for j in moving {
        q[j] += a * (1.0 - (w * t).cos());
        qd[j] = a * w * (w * t).sin();
        qdd[j] = a * w * w * (w * t).cos();
    }
    (q, qd, qdd)
}

#[test]
fn lockstep_simulator_tracks_a_joint_trajectory() {
    let prefix = unique_prefix("track");
    let mut client = Client::new(&prefix);
    let sim = start_sim(
        &prefix,
        &["--pacing", "lockstep", "--steps", "800", "--seed", "3"],
    );
    let first = client.next_state();
    assert_eq!(first.n_joints, 7);
    assert!(first.flags & JointStateFlags::SIMULATED != 0);
    let q0 = client.truth_of(&first).q_true_rad[..7].to_vec();
    let (mut worst_tracking, mut noise) = (0.0f64, Vec::new());
    let mut state = first;
    for k in 0..800 {
        let t = k as f64 * DT_S;
        let (q, qd, qdd) = wave(&q0, t);
        if k > 0 {
            state = client.next_state();
            let truth = client.truth_of(&state);
            let (q_expected, _, _) = wave(&q0, t - DT_S);
            for (j, expected) in q_expected.iter().enumerate() {
                worst_tracking = worst_tracking.max((truth.q_true_rad[j] - expected).abs());
                noise.push(state.q_rad[j] - truth.q_true_rad[j]);
            }
        }
        client.answer(&state, &q, &qd, &qdd);
    }
    let (ok, stderr) = sim.wait(TIMEOUT);
    assert!(ok, "the simulator failed:\n{stderr}");
    let sigma = (noise.iter().map(|e| e * e).sum::<f64>() / noise.len() as f64).sqrt();
    println!(
        "tracking: worst {worst_tracking:.2e} rad; encoder noise sigma {:.3} deg",
        sigma.to_degrees()
    );
    assert!(
        worst_tracking < 5e-3,
        "worst tracking error {worst_tracking} rad"
    );
    assert!(
        (sigma.to_degrees() - 1.0).abs() < 0.1,
        "encoder noise {} deg",
        sigma.to_degrees()
    );
    assert!(stderr.contains("invalid_commands: 0"), "{stderr}");
}

#[test]
fn holds_the_last_setpoint_when_commands_stop_and_says_so() {
    let prefix = unique_prefix("hold");
    let mut client = Client::new(&prefix);
    let sim = start_sim(
        &prefix,
        &[
            "--pacing",
            "lockstep",
            "--steps",
            "400",
            "--lockstep-wait-ms",
            "2",
        ],
    );
    let mut state = client.next_state();
    let q0 = client.truth_of(&state).q_true_rad[..7].to_vec();
    let mut last_q_d = q0.clone();
    for k in 0..100 {
        let (q, qd, qdd) = wave(&q0, k as f64 * DT_S);
        client.answer(&state, &q, &qd, &qdd);
        last_q_d = q;
        state = client.next_state();
    }
    // Stop commanding; the simulator steps on every 2 ms without an answer.
    let mut holding_states = 0;
    let mut worst_from_setpoint = 0.0f64;
    let deadline = Instant::now() + TIMEOUT;
    while state.header.seq < 390 && Instant::now() < deadline {
        state = client.next_state();
        let truth = client.truth_of(&state);
        if state.flags & JointStateFlags::HOLDING_NO_COMMAND != 0 {
            holding_states += 1;
            if holding_states > 200 {
                for (q_true, q_held) in truth.q_true_rad.iter().zip(&last_q_d) {
                    worst_from_setpoint = worst_from_setpoint.max((q_true - q_held).abs());
                }
            }
        }
    }
    let (ok, stderr) = sim.wait(TIMEOUT);
    assert!(ok, "{stderr}");
    assert!(
        holding_states > 250,
        "only {holding_states} states flagged as holding"
    );
    assert!(
        worst_from_setpoint < 1e-3,
        "drifted {worst_from_setpoint} rad from the held set-point"
    );
    assert!(stderr.contains("holding the last set-point"), "{stderr}");
}

#[test]
fn a_reset_request_starts_a_reproducible_episode() {
    let prefix = unique_prefix("reset");
    let mut client = Client::new(&prefix);
    let sim = start_sim(
        &prefix,
        &[
            "--pacing",
            "lockstep",
            "--steps",
            "100",
            "--lockstep-wait-ms",
            "5",
        ],
    );
    let mut object_at_episode = Vec::new();
    let mut state = client.next_state();
    let mut episode = state.episode;
    object_at_episode.push(client.truth_of(&state).object_position_m);
    for (i, seed) in [77u64, 78, 77].into_iter().enumerate() {
        client
            .control
            .send_copy(SimControl::reset(i as u64 + 1, 0, seed))
            .unwrap();
        let q = state.q_rad[..7].to_vec();
        while state.episode == episode {
            client.answer(&state, &q, &[0.0; 7], &[0.0; 7]);
            state = client.next_state();
        }
        episode = state.episode;
        object_at_episode.push(client.truth_of(&state).object_position_m);
    }
    assert_eq!(episode, 4);
    assert_ne!(
        object_at_episode[1], object_at_episode[2],
        "seeds 77 and 78 differ"
    );
    assert_eq!(
        object_at_episode[1], object_at_episode[3],
        "seed 77 twice gives one pose"
    );
    drop(sim);
}

#[test]
fn real_time_pacing_never_runs_early() {
    let prefix = unique_prefix("rt");
    let client = Client::new(&prefix);
    let sim = start_sim(&prefix, &["--pacing", "realtime", "--steps", "200"]);
    let first = client.next_state();
    let mut last = first;
    while last.header.seq < first.header.seq + 200 {
        last = client.next_state();
        assert!(
            last.header.stamp_ns > first.header.stamp_ns || last.header.seq == first.header.seq
        );
    }
    let periods = (last.header.seq - first.header.seq) as f64;
    let mean_ms = (last.header.stamp_ns - first.header.stamp_ns) as f64 / periods / 1e6;
    let (ok, stderr) = sim.wait(TIMEOUT);
    assert!(ok, "{stderr}");
    println!("real time: mean period {mean_ms:.3} ms");
    assert!(
        mean_ms >= 4.95,
        "absolute deadlines never run early: mean period {mean_ms} ms"
    );
    assert!(mean_ms < 10.0, "mean period {mean_ms} ms");
}
