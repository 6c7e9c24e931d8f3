//! The bridge's receive → reply latency against the fake controller on loopback, at a 5 ms and
//! a 1 ms send period. Run with `cargo bench -p fri-bridge --bench receive_to_reply`.
//!
//! rt-loop's place is taken by a responder thread that answers each joint state at once (a hold
//! at the measured position), so the figures are the bridge's own cost plus one iceoryx2 round
//! trip; with rt-loop in the loop add its state → command latency (`proprio demo --hardware
//! fake-fri` prints both). Writes `target/fri-bench/receive-to-reply-{5,1}ms.hgrm`.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use fri::bridge::{Bridge, BridgeConfig};
use fri::fake::{FakeConfig, FakeController};
use ipc::Ipc;
use shm_types::{Channel, CommandMode, JointCommand, JointState};

const SECONDS: u64 = 20;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn respond(prefix: &str, stop: &AtomicBool) {
    let ipc = Ipc::new("fri-bench-responder", prefix).unwrap();
    let states = ipc.subscriber::<JointState>(Channel::JointState).unwrap();
    let commands = ipc
        .publisher::<JointCommand>(Channel::JointCommand)
        .unwrap();
    let ready = ipc.notifier(Channel::JointCommandReady).unwrap();
    let zeros = [0.0; 7];
    let mut seq = 0;
    while !stop.load(Ordering::Relaxed) {
        while let Some(sample) = states.receive().unwrap() {
            let state = *sample.payload();
            seq += 1;
            let command =
                JointCommand::new(seq, &state, CommandMode::Track, state.q(), &zeros, &zeros)
                    .unwrap();
            commands.send_copy(command).unwrap();
            ready.notify().unwrap();
        }
        std::hint::spin_loop();
    }
}

fn run(period_ms: u32) {
    let prefix = format!("fribench{}p{period_ms}", std::process::id());
    let task = repo().join("assets/tasks/peg-in-hole.toml");
    let mut config = BridgeConfig::new(task.clone());
    config.prefix = prefix.clone();
    config.bind = "127.0.0.1:0".parse().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let (addr_tx, addr_rx) = std::sync::mpsc::channel();
    let bridge_stop = stop.clone();
    let out = repo().join("target/fri-bench");
    std::fs::create_dir_all(&out).unwrap();
    let hgrm = out.join(format!("receive-to-reply-{period_ms}ms.hgrm"));
    let bridge_hgrm = hgrm.clone();
    let bridge = std::thread::spawn(move || {
        let mut bridge = Bridge::new(config).unwrap();
        addr_tx.send(bridge.local_addr()).unwrap();
        while !bridge_stop.load(Ordering::Relaxed) {
            bridge.cycle();
        }
        bridge.write_histogram(&bridge_hgrm).unwrap();
        bridge.summary()
    });
    let responder = {
        let (prefix, stop) = (prefix.clone(), stop.clone());
        std::thread::spawn(move || respond(&prefix, &stop))
    };
    let addr = addr_rx.recv().unwrap();
    let mut fake = FakeConfig::new(task, addr);
    fake.send_period_ms = period_ms;
    fake.script.commanding_active = Some(SECONDS * 1000 / u64::from(period_ms));
    let report = FakeController::new(fake).unwrap().run().unwrap();
    std::thread::sleep(Duration::from_millis(100));
    stop.store(true, Ordering::Relaxed);
    let summary = bridge.join().unwrap();
    responder.join().unwrap();
    let [p50, p99, p999, p9999, max] = summary.latency_us;
    println!(
        "send period {period_ms} ms: {} replies, receive -> reply p50 {p50:.1} us, p99 {p99:.1} us, p99.9 {p999:.1} us, p99.99 {p9999:.1} us, max {max:.1} us; command success rate {:.4}; late replies (fake) {}; {}",
        summary.session.replies,
        summary.session.command_success_rate(),
        report.late_replies,
        hgrm.display()
    );
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    for period_ms in [5, 1] {
        run(period_ms);
    }
}
