//! The policy-host process over iceoryx2: a belief in, the network's arg-max out, with the
//! Q-values tract computes in this process for the same features; and a model that does not fit
//! the task is refused at start with a message that says why.

use std::path::{Path, PathBuf};
use std::time::Duration;

use ipc::{Ipc, Publisher, Subscriber};
use policy_host::episode::chooser::argmax;
use policy_host::network::{Architecture, QNetwork};
use policy_host::onnx::PolicyMetadata;
use rand::SeedableRng;
use shm_types::{Belief, BeliefFlags, Channel, ControllerChoice, MessageKind, MsgHeader};
use system_tests::{ChildGuard, binary, poll_until, task_path, unique_prefix};

fn belief(seq: u64, shift_m: f64) -> Belief {
    let mut b = Belief::zeroed();
    b.header = MsgHeader::new(MessageKind::Belief, seq, seq * 5_000_000);
    b.source_state_seq = seq;
    b.n_components = 2;
    b.n_joints = 7;
    b.n_particles = 300;
    b.effective_sample_size = 150.0;
    for (i, c) in b.components.iter_mut().take(2).enumerate() {
        c.heft = 0.5;
        c.q_robot_rad[..7].copy_from_slice(&[0.0, 0.6, 0.0, -1.6, 0.0, 0.9, 0.0]);
        c.position_m = [0.6 + shift_m, if i == 0 { 0.12 } else { -0.12 }, 0.04];
        c.orientation_wxyz = [1.0, 0.0, 0.0, 0.0];
        c.var_q_robot_rad2[..7].fill(1e-5);
        c.var_position_m2 = [9e-4, 9e-4, 1e-6];
        c.var_orientation_rad2 = [1e-6, 1e-6, 0.04];
    }
    b
}

/// A freshly initialised network for the cube task, exported as the trainer exports.
fn model(dir: &Path, task_name: &str) -> (PathBuf, PolicyMetadata) {
    let task = model::Task::load(&task_path("cube-on-table.toml")).unwrap();
    let (probe, layout) = (
        belief(1, 0.0),
        policy_host::features::FeatureLayout::of(&task, 7, 2),
    );
    let mut features = vec![0.0; layout.belief_len()];
    layout.write_belief(&probe, &mut features).unwrap();
    let metadata = PolicyMetadata {
        task: task_name.into(),
        layout: policy_host::features::BELIEF_LAYOUT.into(),
        n_joints: 7,
        n_components: 2,
        n_controllers: 10,
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let net = QNetwork::new(Architecture::paper(features.len(), 10), &mut rng);
    let path = policy_host::train::export(dir, "probe", &net, &metadata, &[]).unwrap();
    (path, metadata)
}

/// A policy-host process on the cube task with a fresh network, choosing every 0.05 s until
/// `choices`, with `extra` options; the test's ports to it and the network it runs.
struct HostUnderTest {
    dir: PathBuf,
    path: PathBuf,
    metadata: PolicyMetadata,
    beliefs: Publisher<Belief>,
    choices: Subscriber<ControllerChoice>,
    host: ChildGuard,
    _ipc: Ipc,
}

impl HostUnderTest {
    fn start(tag: &str, choices: &str, extra: &[&str]) -> Self {
        let prefix = unique_prefix(tag);
        let dir = std::env::temp_dir().join(&prefix);
        std::fs::create_dir_all(&dir).unwrap();
        let (path, metadata) = model(&dir, "cube-on-table");
        let ipc = Ipc::new("ph-test", &prefix).unwrap();
        let beliefs: Publisher<Belief> = ipc.publisher(Channel::Belief).unwrap();
        let subscriber: Subscriber<ControllerChoice> =
            ipc.subscriber(Channel::ControllerChoice).unwrap();
        let task = task_path("cube-on-table.toml");
        let mut args = vec![
            "--task",
            task.to_str().unwrap(),
            "--policy",
            path.to_str().unwrap(),
            "--prefix",
            &prefix,
            "--period-s",
            "0.05",
            "--choices",
            choices,
            "--output-dir",
            dir.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let host = ChildGuard::spawn(&binary("proprio-policy-host"), &args);
        Self {
            dir,
            path,
            metadata,
            beliefs,
            choices: subscriber,
            host,
            _ipc: ipc,
        }
    }

    /// The network the host runs, loaded here too, and the cube task's feature layout.
    fn reference(
        &self,
    ) -> (
        policy_host::policy::Policy,
        policy_host::features::FeatureLayout,
    ) {
        let task = model::Task::load(&task_path("cube-on-table.toml")).unwrap();
        (
            policy_host::policy::Policy::load(&self.path, &self.metadata).unwrap(),
            policy_host::features::FeatureLayout::of(&task, 7, 2),
        )
    }

    /// The host's newest choice for belief `sent`, sending it until the choice comes.
    fn choice_for(&self, sent: Belief) -> ControllerChoice {
        let seq = sent.header.seq;
        poll_until(Duration::from_secs(20), "a choice for the belief", || {
            let _ = self.beliefs.send_copy(sent);
            std::thread::sleep(Duration::from_millis(10));
            let mut newest = None;
            while let Some(s) = self.choices.receive().unwrap() {
                newest = Some(*s.payload());
            }
            newest.filter(|c| c.source_belief_seq == seq)
        })
    }

    /// Waits for the host to exit; its success and standard error.
    fn wait(self) -> (bool, String, PathBuf) {
        let (ok, stderr) = self.host.wait(Duration::from_secs(10));
        (ok, stderr, self.dir)
    }
}

/// The Q-values of the 10 cube controllers that `reference` gives `belief`.
fn q_values(
    reference: &mut policy_host::policy::Policy,
    layout: &policy_host::features::FeatureLayout,
    belief: &Belief,
) -> Vec<f32> {
    let mut features = vec![0.0; layout.belief_len()];
    layout.write_belief(belief, &mut features).unwrap();
    let mut q = vec![0.0; 10];
    reference.q_values(&features, &mut q).unwrap();
    q
}

#[test]
fn the_policy_host_answers_each_new_belief_with_the_networks_choice() {
    let host = HostUnderTest::start("ph", "3", &[]);
    let (mut reference, layout) = host.reference();
    for (seq, shift) in [(10u64, 0.0), (20, 0.03), (30, -0.03)] {
        let sent = belief(seq, shift);
        let choice = host.choice_for(sent);
        assert!(choice.validate().is_ok());
        let q = q_values(&mut reference, &layout, &sent);
        assert_eq!(choice.n_controllers, 10);
        assert_eq!(choice.controller_index as usize, argmax(&q));
        for (a, b) in q.iter().zip(&choice.q_values[..10]) {
            assert!((a - b).abs() < 1e-5, "Q-values differ: {a} vs {b}");
        }
    }
    let (ok, stderr, dir) = host.wait();
    assert!(ok, "policy-host failed:\n{stderr}");
    assert!(stderr.contains("choices 3"), "{stderr}");
    assert!(dir.join("policy-host-inference.hgrm").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn with_a_handover_the_script_chooses_after_n_decisions_of_each_episode() {
    let host = HostUnderTest::start(
        "phho",
        "6",
        &[
            "--handover-script",
            "press -y face:1,above:1",
            "--handover-after",
            "2",
        ],
    );
    let (mut reference, layout) = host.reference();
    // The second component is the heavier: the script's targets are its (5 targets a mode).
    let heavy_second = |seq: u64, flags: u32| {
        let mut b = belief(seq, 0.0);
        b.components[0].heft = 0.3;
        b.components[1].heft = 0.7;
        b.flags = flags;
        b
    };
    // "press -y face" is the cube's 5th target, "above" its 1st.
    let expected = [None, None, Some(5 + 4), Some(5), None, None];
    for (k, want) in expected.iter().enumerate() {
        let seq = 10 * (k as u64 + 1);
        // The fifth belief starts a new episode: the network chooses again.
        let flags = if k == 4 {
            BeliefFlags::REINITIALISED
        } else {
            0
        };
        let sent = heavy_second(seq, flags);
        let choice = host.choice_for(sent);
        match want {
            None => {
                assert_eq!(choice.q_values_valid, 1, "choice {k}");
                assert_eq!(
                    choice.controller_index as usize,
                    argmax(&q_values(&mut reference, &layout, &sent)),
                    "choice {k}"
                );
            }
            Some(index) => {
                assert_eq!(choice.q_values_valid, 0, "choice {k}: the script's");
                assert_eq!(choice.controller_index as usize, *index, "choice {k}");
            }
        }
    }
    let (ok, stderr, dir) = host.wait();
    assert!(ok, "policy-host failed:\n{stderr}");
    assert!(stderr.contains("hands over to the script"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_model_for_another_task_is_refused_at_start() {
    let prefix = unique_prefix("phbad");
    let dir = std::env::temp_dir().join(&prefix);
    std::fs::create_dir_all(&dir).unwrap();
    let (path, _) = model(&dir, "peg-in-hole");
    let task = task_path("cube-on-table.toml");
    let args = [
        "--task",
        task.to_str().unwrap(),
        "--policy",
        path.to_str().unwrap(),
        "--prefix",
        &prefix,
    ];
    let host = ChildGuard::spawn(&binary("proprio-policy-host"), &args);
    let (ok, stderr) = host.wait(Duration::from_secs(20));
    assert!(!ok);
    assert!(
        stderr.contains("the model is for") && stderr.contains("peg-in-hole"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
