//! The FRI bridge against the fake KUKA controller over loopback UDP, with rt-loop (a real
//! process) answering the states. The bridge runs in a thread of this test so that its counters
//! and its allocations can be read; the fake controller runs in the test's own thread.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::Duration;

use fri::bridge::{Bridge, BridgeConfig, BridgeSummary, FriVersion};
use fri::fake::{FakeConfig, FakeController, FakeReport};
use fri::messages::{ClientCommandMode, Quality, SessionState};
use fri::session::{CommandMode, SessionFault};
use fri::wire::framing::Framing;
use ipc::Ipc;
use shm_types::{Channel, Health, ProcessKind};
use system_tests::{ChildGuard, binary, poll_until, task_path, unique_prefix};

/// Counts allocations of the threads that switch counting on.
struct CountingAllocator;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.with(|a| a.set(a.get() + 1));
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// The tests of this file run one at a time: each is a real-time session on loopback, and two
/// at once on a 2-core machine would measure each other.
fn serial() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Datagrams the bridge handles before allocations are counted (setup, first publications).
const WARM_UP_DATAGRAMS: u64 = 40;

const TASK: &str = "peg-in-hole.toml";

/// Asserts that rt-loop's commands, not the bridge's holds, are what reached the robot: more
/// than half of the COMMANDING_ACTIVE replies carried a fresh one. How many arrive within the
/// reply budget is a real-time figure of this shared, unpinned machine (0.675 to 1.0 of the
/// cycles in the loopback tests, this one and the main job's); it is measured by `cargo bench -p fri --bench receive_to_reply` and
/// `proprio bench`. A broken chain (commands answering an older state, a wrong budget, rt-loop
/// not subscribed) carries none.
fn assert_rt_loop_commanded(fresh_commands: u64, active: u64, case: &str) {
    assert!(
        2 * fresh_commands > active,
        "{case}: {fresh_commands} of {active} replies carried rt-loop's command"
    );
}

/// What the bridge thread hands back.
struct BridgeOutcome {
    summary: BridgeSummary,
    framing: Option<Framing>,
    recent_entries: usize,
    counted_cycles: u64,
    allocations: u64,
}

/// rt-loop as a process plus the bridge in a thread, under a prefix of their own.
struct Rig {
    stop: Arc<AtomicBool>,
    bridge: Option<JoinHandle<BridgeOutcome>>,
    bridge_addr: SocketAddr,
    rt_loop: Option<ChildGuard>,
}

impl Rig {
    /// With rt-loop answering the states.
    fn with_rt_loop(label: &str, tweak: impl FnOnce(&mut BridgeConfig) + Send + 'static) -> Self {
        let prefix = unique_prefix(label);
        let ipc = Ipc::new("fri-test", &prefix).unwrap();
        let health = ipc
            .subscriber::<Health>(Channel::Health(ProcessKind::RtLoop))
            .unwrap();
        let task = task_path(TASK);
        let output = std::env::temp_dir().join(&prefix);
        let rt_loop = ChildGuard::spawn(
            &binary("proprio-rt-loop"),
            &[
                "--task",
                task.to_str().unwrap(),
                "--prefix",
                &prefix,
                "--no-rt-scheduling",
                "--output-dir",
                output.to_str().unwrap(),
            ],
        );
        poll_until(Duration::from_secs(30), "rt-loop's first health", || {
            health.receive().ok().flatten().map(drop)
        });
        let mut rig = Self::bridge_only(&prefix, tweak);
        rig.rt_loop = Some(rt_loop);
        rig
    }

    /// The bridge alone; the test answers the states itself.
    fn bridge_only(prefix: &str, tweak: impl FnOnce(&mut BridgeConfig) + Send + 'static) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let (addr_tx, addr_rx) = mpsc::channel();
        let mut config = BridgeConfig::new(task_path(TASK));
        config.prefix = prefix.to_string();
        config.bind = "127.0.0.1:0".parse().unwrap();
        tweak(&mut config);
        let stop_flag = stop.clone();
        let bridge = std::thread::spawn(move || {
            let mut bridge = Bridge::new(config).expect("the bridge starts");
            addr_tx.send(bridge.local_addr()).unwrap();
            run_bridge(&mut bridge, &stop_flag)
        });
        let bridge_addr = addr_rx.recv_timeout(Duration::from_secs(30)).unwrap();
        Self {
            stop,
            bridge: Some(bridge),
            bridge_addr,
            rt_loop: None,
        }
    }

    fn fake(&self, tweak: impl FnOnce(&mut FakeConfig)) -> FakeReport {
        let mut config = FakeConfig::new(task_path(TASK), self.bridge_addr);
        tweak(&mut config);
        FakeController::new(config).unwrap().run().unwrap()
    }

    fn finish(mut self) -> BridgeOutcome {
        // Let the bridge take the controller's last datagrams before it stops.
        std::thread::sleep(Duration::from_millis(100));
        self.stop.store(true, Ordering::Relaxed);
        let outcome = self
            .bridge
            .take()
            .unwrap()
            .join()
            .expect("the bridge thread ends");
        if let Some(rt) = self.rt_loop.take() {
            let (ok, stderr) = rt.terminate(Duration::from_secs(20));
            assert!(ok, "rt-loop failed:\n{stderr}");
        }
        outcome
    }
}

/// Cycles until told to stop, counting the allocations of every cycle after the warm-up.
fn run_bridge(bridge: &mut Bridge, stop: &AtomicBool) -> BridgeOutcome {
    let mut counted_cycles = 0;
    while !stop.load(Ordering::Relaxed) {
        let counting = bridge.summary().counters.datagrams >= WARM_UP_DATAGRAMS;
        COUNTING.with(|c| c.set(counting));
        bridge.cycle();
        COUNTING.with(|c| c.set(false));
        counted_cycles += u64::from(counting);
    }
    BridgeOutcome {
        summary: bridge.summary(),
        framing: bridge.framing(),
        recent_entries: bridge.recent().iter().count(),
        counted_cycles,
        allocations: ALLOCATIONS.with(Cell::get),
    }
}

/// Messages before COMMANDING_ACTIVE in the default script.
fn active_start(config: &FakeConfig) -> u64 {
    let s = &config.script;
    s.idle + s.monitoring_wait + s.monitoring_ready + s.commanding_wait
}

fn assert_clean_protocol(report: &FakeReport) {
    assert_eq!(report.commands_outside_active, 0, "{report:?}");
    assert_eq!(report.replies_in_idle, 0, "{report:?}");
    assert_eq!(report.non_finite_values, 0, "{report:?}");
    assert_eq!(report.bad_replies, 0, "{report:?}");
    assert_eq!(report.unknown_reflections, 0, "{report:?}");
    assert_eq!(report.client_counter_gaps, 0, "{report:?}");
}

#[test]
fn full_sessions_in_both_framings_and_both_modes_with_zero_allocations_per_cycle() {
    let _serial = serial();
    let cases = [
        (
            FriVersion::V2_7,
            CommandMode::JointPosition,
            Framing::LengthCrc,
        ),
        (FriVersion::V2_7, CommandMode::Torque, Framing::LengthCrc),
        (FriVersion::V2_5, CommandMode::JointPosition, Framing::Bare),
        (FriVersion::V2_5, CommandMode::Torque, Framing::Bare),
        (FriVersion::V1, CommandMode::JointPosition, Framing::Bare),
    ];
    for (version, mode, framing) in cases {
        let rig = Rig::with_rt_loop("fris", move |c| c.mode = mode);
        let report = rig.fake(|c| {
            c.version = version;
            c.mode = mode.fri_mode();
        });
        let outcome = rig.finish();
        let case = format!("{version:?} {mode:?}");
        let s = outcome.summary.session;
        println!("{case}: {report:?}\n{:?}", outcome.summary);
        assert_clean_protocol(&report);
        assert_eq!(outcome.framing, Some(framing), "{case}: detected framing");
        assert_eq!(outcome.summary.fault, None, "{case}");
        assert_eq!(outcome.summary.counters.rejected, 0, "{case}");
        assert_eq!((s.lost, s.stale), (0, 0), "{case}");
        // 0 → 1 → 2 → 3 → 4 → 2 → 0.
        assert_eq!(s.transitions, 6, "{case}");
        for state in [
            SessionState::MonitoringWait,
            SessionState::MonitoringReady,
            SessionState::CommandingWait,
            SessionState::CommandingActive,
        ] {
            assert_eq!(
                report.replies_to(state),
                report.messages_in(state),
                "{case}: every {state:?} message answered"
            );
        }
        let active = report.messages_in(SessionState::CommandingActive);
        assert_eq!(report.commands_in_active, active, "{case}");
        assert_eq!(report.missing_torque, 0, "{case}: torque in TORQUE mode");
        assert_rt_loop_commanded(s.fresh_commands, active, &case);
        assert!(outcome.counted_cycles > 400, "{case}");
        assert_eq!(
            outcome.allocations, 0,
            "{case}: allocations in {} cycles",
            outcome.counted_cycles
        );
    }
}

#[test]
fn one_drop_in_fifty_is_survived_and_counted() {
    let _serial = serial();
    let rig = Rig::with_rt_loop("frid", |_| {});
    let report = rig.fake(|c| {
        c.script.commanding_active = Some(1000);
        c.faults.drop_every = Some(50);
    });
    let outcome = rig.finish();
    println!("{report:?}\n{:?}", outcome.summary);
    assert_clean_protocol(&report);
    assert!(report.dropped >= 20, "{report:?}");
    assert_eq!(outcome.summary.fault, None);
    assert_eq!(outcome.summary.session.lost, report.dropped);
    assert_eq!(report.supervision_aborts, 0);
    let s = outcome.summary.session;
    let active = report.messages_in(SessionState::CommandingActive);
    assert_rt_loop_commanded(
        s.fresh_commands,
        active.saturating_sub(report.dropped),
        &format!("{s:?}"),
    );
}

#[test]
fn a_burst_longer_than_the_miss_limit_stops_commanding_with_the_named_error() {
    let _serial = serial();
    let rig = Rig::with_rt_loop("frib", |c| c.miss_limit = 20);
    let mut at = 0;
    let report = rig.fake(|c| {
        at = active_start(c) + 100;
        c.faults.drop_burst = Some((at, 25));
    });
    let outcome = rig.finish();
    println!("{report:?}\n{:?}", outcome.summary);
    assert_clean_protocol(&report);
    assert_eq!(report.dropped, 25);
    // The burst's 25 misses at once, plus on a loaded machine the late answers just before it
    // (each a miss too, in the same run).
    let s = outcome.summary.session;
    let Some(SessionFault::CommunicationLost {
        consecutive_misses,
        limit: 20,
    }) = outcome.summary.fault
    else {
        panic!("{:?}: not the miss limit of 20", outcome.summary.fault);
    };
    assert!(
        consecutive_misses >= 25 && u64::from(consecutive_misses) <= s.misses,
        "{consecutive_misses} misses in a row of {} in all",
        s.misses
    );
    // After the fault every COMMANDING_ACTIVE reply is a hold, not rt-loop's command.
    let active = report.messages_in(SessionState::CommandingActive) - 25;
    assert!(s.holds >= active - 100, "{s:?}");
    assert!(s.fresh_commands <= 100, "{s:?}");
    assert_eq!(
        outcome.recent_entries, 32,
        "the recent states are kept for the report"
    );
}

#[test]
fn corrupt_and_truncated_datagrams_are_rejected_and_counted_and_the_session_survives() {
    let _serial = serial();
    let rig = Rig::with_rt_loop("fric", |_| {});
    let report = rig.fake(|c| {
        c.faults.corrupt_every = Some(37);
        c.faults.truncate_every = Some(41);
    });
    let outcome = rig.finish();
    println!("{report:?}\n{:?}", outcome.summary);
    assert_clean_protocol(&report);
    let bad = report.corrupted + report.truncated;
    assert!(bad >= 20, "{report:?}");
    assert_eq!(
        outcome.summary.counters.rejected, bad,
        "every bad datagram rejected"
    );
    assert_eq!(
        outcome.summary.session.lost, bad,
        "and seen as a lost message"
    );
    assert_eq!(outcome.summary.fault, None);
    assert_eq!(outcome.summary.session.transitions, 6);
}

#[test]
fn duplicated_reordered_and_delayed_datagrams_are_refused_as_stale() {
    let _serial = serial();
    let rig = Rig::with_rt_loop("frio", |_| {});
    let report = rig.fake(|c| {
        c.faults.duplicate_every = Some(29);
        c.faults.reorder_every = Some(31);
        c.faults.delay_every = Some((43, 12));
        // 467 messages: the last is none of these, so each faulty one has a newer one after it
        // (with 465, the last would be held for reordering and arrive in order).
        c.script.after = 11;
    });
    let outcome = rig.finish();
    println!("{report:?}\n{:?}", outcome.summary);
    assert_clean_protocol(&report);
    let s = outcome.summary.session;
    assert!(report.duplicated > 0 && report.reordered > 0 && report.delayed > 0);
    assert_eq!(
        s.stale,
        report.duplicated + report.reordered + report.delayed
    );
    assert_eq!(
        s.lost,
        report.reordered + report.delayed,
        "a message overtaken is a gap"
    );
    assert_eq!(outcome.summary.fault, None);
}

#[test]
fn low_quality_and_a_safety_stop_hold_and_commanding_ends() {
    let _serial = serial();
    let rig = Rig::with_rt_loop("friq", |_| {});
    let report = rig.fake(|c| {
        let start = active_start(c);
        c.faults.quality_drop = Some((start + 50, 20, Quality::Fair));
        c.faults.safety_stop_at = Some(start + 200);
    });
    let outcome = rig.finish();
    println!("{report:?}\n{:?}", outcome.summary);
    assert_clean_protocol(&report);
    assert_eq!(report.safety_stops, 1);
    // 20 messages of FAIR quality and the 2 of the safety stop are held (besides any hold for
    // want of a command in time, which a loaded machine can cause).
    assert_eq!(
        outcome.summary.session.holds_not_allowed, 22,
        "{:?}",
        outcome.summary
    );
    assert!(report.messages_in(SessionState::CommandingActive) < 210);
    assert_eq!(outcome.summary.fault, None);
}

#[test]
fn a_robot_application_in_another_mode_is_never_commanded() {
    let _serial = serial();
    let rig = Rig::with_rt_loop("frim", |c| c.mode = CommandMode::JointPosition);
    let report = rig.fake(|c| c.mode = ClientCommandMode::Torque);
    let outcome = rig.finish();
    assert_clean_protocol(&report);
    assert!(matches!(
        outcome.summary.fault,
        Some(SessionFault::ModeMismatch { .. })
    ));
    assert_eq!(outcome.summary.session.fresh_commands, 0);
    // Holds in the robot's own mode carry the torque it needs.
    assert_eq!(report.missing_torque, 0);
}

/// Answers every joint state with a hold at the measured position, with a NaN in every 5th
/// set-point and joint 1 beyond its limit in every 7th: the bad inputs the bridge must stop.
fn answer_with_bad_commands(prefix: &str, stop: &AtomicBool) {
    use shm_types::{CommandMode as Mode, JointCommand, JointState};
    let ipc = Ipc::new("fri-test-commander", prefix).unwrap();
    let states = ipc.subscriber::<JointState>(Channel::JointState).unwrap();
    let commands = ipc
        .publisher::<JointCommand>(Channel::JointCommand)
        .unwrap();
    let ready = ipc.notifier(Channel::JointCommandReady).unwrap();
    let mut n = 0u64;
    while !stop.load(Ordering::Relaxed) {
        while let Some(sample) = states.receive().unwrap() {
            let state = *sample.payload();
            n += 1;
            let zeros = [0.0; 7];
            let mut command =
                JointCommand::new(n, &state, Mode::Track, state.q(), &zeros, &zeros).unwrap();
            if n.is_multiple_of(5) {
                command.q_d_rad[2] = f64::NAN;
            }
            if n.is_multiple_of(7) {
                command.q_d_rad[0] = 4.0;
            }
            commands.send_copy(command).unwrap();
            ready.notify().unwrap();
        }
        std::thread::sleep(Duration::from_micros(50));
    }
}

#[test]
fn non_finite_and_out_of_limit_commands_never_reach_the_robot() {
    let _serial = serial();
    let prefix = unique_prefix("frin");
    let rig = Rig::bridge_only(&prefix, |_| {});
    let stop = Arc::new(AtomicBool::new(false));
    let commander = {
        let (prefix, stop) = (prefix.clone(), stop.clone());
        std::thread::spawn(move || answer_with_bad_commands(&prefix, &stop))
    };
    let report = rig.fake(|_| {});
    let outcome = rig.finish();
    stop.store(true, Ordering::Relaxed);
    commander.join().unwrap();
    println!("{report:?}\n{:?}", outcome.summary);
    assert_clean_protocol(&report);
    let c = outcome.summary.counters;
    let active = report.messages_in(SessionState::CommandingActive);
    // Every 5th answer is non-finite and every 7th (but not every 35th) out of limits. On a
    // loaded machine some answers come late, and a late answer is held without a look. Lateness
    // does not depend on the answer, so of the answers in time about a fifth were non-finite
    // and 4/35 out of limits; the bounds sit four binomial standard deviations below that. More
    // than half in time, as in the other loopback tests, keeps them well above zero.
    let in_time = outcome.summary.session.fresh_commands + c.commands_refused;
    assert!(
        2 * in_time > active,
        "{in_time} of {active} answers in time"
    );
    let at_least = |share: f64| {
        let expected = in_time as f64 * share;
        let sigma = (expected * (1.0 - share)).sqrt();
        (expected - 4.0 * sigma - 2.0).max(1.0) as u64
    };
    assert!(c.commands_refused >= at_least(1.0 / 5.0), "{c:?}");
    assert!(c.position_clamped >= at_least(4.0 / 35.0), "{c:?}");
    // Each bad set-point was replaced by a hold; none came in a row to the limit.
    assert_eq!(outcome.summary.fault, None);
    assert_eq!(report.commands_in_active, active);
}

#[test]
fn with_a_receive_multiplier_every_second_message_is_answered() {
    let _serial = serial();
    let rig = Rig::with_rt_loop("frir", |_| {});
    let report = rig.fake(|c| c.receive_multiplier = 2);
    let outcome = rig.finish();
    assert_clean_protocol(&report);
    for state in [
        SessionState::MonitoringReady,
        SessionState::CommandingActive,
    ] {
        let (sent, answered) = (report.messages_in(state), report.replies_to(state));
        assert!(
            answered.abs_diff(sent / 2) <= 1,
            "{state:?}: {answered} replies to {sent} messages"
        );
    }
    assert_eq!(outcome.summary.fault, None);
    assert_eq!(report.supervision_aborts, 0);
}

#[test]
fn the_controller_aborts_commanding_after_its_supervision_threshold() {
    let _serial = serial();
    // The controller gives up after 10 messages without a reply, before the bridge's own limit.
    let rig = Rig::with_rt_loop("fria", |c| c.miss_limit = 50);
    let mut at = 0;
    let report = rig.fake(|c| {
        at = active_start(c) + 100;
        c.faults.drop_burst = Some((at, 15));
        c.supervision.max_missing_replies = 10;
    });
    let outcome = rig.finish();
    println!("{report:?}\n{:?}", outcome.summary);
    assert_clean_protocol(&report);
    assert_eq!(report.supervision_aborts, 1);
    assert_eq!(report.max_missing_run, 10);
    // Commanding ended there: the bridge saw the session leave COMMANDING_ACTIVE, and no fault.
    assert!(
        report.messages_in(SessionState::CommandingActive) <= 112,
        "{report:?}"
    );
    assert_eq!(outcome.summary.fault, None);
    assert_eq!(outcome.summary.session.transitions, 6);
}
