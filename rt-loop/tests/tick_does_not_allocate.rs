//! Zero heap allocations per cycle in steady state, over the full path: the iceoryx2 receive of
//! the state, belief and choice, the tick with its QP solve, the sends of the command, its
//! notification and the step record, the histograms, health and fault-dump hand-over.
//!
//! A counting global allocator counts only on threads that switch counting on, and this test
//! switches it on around the RT side alone: the simulated world, which plays the robot, and the
//! test's own publishers are outside the count.
//!
//! States come from a feeder thread. Most are published before the cycle starts; every tenth
//! is published only after the cycle has begun to wait, so the event wake-up really blocks in
//! its `ppoll` and wakes on the notification, inside the count.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use common::*;
use ipc::{Ipc, Notifier, Publisher, Subscriber};
use model::task::{SearchSpec, TransitSpec};
use rt_loop::config::{QpBackend, RtConfig, WakeMode};
use rt_loop::process::{LoopParams, RtProcess};
use rt_loop::setup::{self, RtPorts};
use rt_loop::wake::WakeParams;
use shm_types::{Belief, Channel, ControllerChoice, JointCommand, JointState, StepRecord};

struct CountingAllocator;

thread_local! {
    /// Whether this thread counts its allocations, and how many it counted. Both per thread, so
    /// that concurrent tests cannot add to each other's counts.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    if COUNTING.try_with(Cell::get).unwrap_or(false) {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
    }
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// Allocations made by `f` on this thread.
fn counted(f: impl FnOnce()) -> u64 {
    let before = ALLOCATIONS.with(Cell::get);
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.with(Cell::get) - before
}

/// The robot's state publication, on a thread of its own: each state it is handed is published
/// and notified after the delay that comes with it, then acknowledged.
struct Feeder {
    states: mpsc::Sender<(JointState, Duration)>,
    sent: mpsc::Receiver<()>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Feeder {
    fn start(prefix: &str) -> Self {
        let (states, inbox) = mpsc::channel::<(JointState, Duration)>();
        let (ack, sent) = mpsc::channel();
        let prefix = prefix.to_string();
        let thread = std::thread::spawn(move || {
            let ipc = Ipc::new("alloc-test-feeder", &prefix).unwrap();
            let state: Publisher<JointState> = ipc.publisher(Channel::JointState).unwrap();
            let ready: Notifier = ipc.notifier(Channel::JointStateReady).unwrap();
            ack.send(()).unwrap();
            while let Ok((s, delay)) = inbox.recv() {
                std::thread::sleep(delay);
                state.send_copy(s).unwrap();
                ready.notify().unwrap();
                ack.send(()).unwrap();
            }
        });
        sent.recv().expect("the feeder opened its ports");
        Self {
            states,
            sent,
            thread: Some(thread),
        }
    }

    /// Hands `state` over to be published after `delay`.
    fn publish(&self, state: JointState, delay: Duration) {
        self.states.send((state, delay)).unwrap();
    }

    /// Waits until the state last handed over is published.
    fn published(&self) {
        self.sent.recv().expect("the feeder runs");
    }
}

impl Drop for Feeder {
    fn drop(&mut self) {
        let (closed, _) = mpsc::channel();
        self.states = closed;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The RT side's other peers: the robot's command and record subscribers, and the estimator's
/// and policy's inputs.
struct Peers {
    _ipc: Ipc,
    command: Subscriber<JointCommand>,
    records: Subscriber<StepRecord>,
    belief: Publisher<Belief>,
    choice: Publisher<ControllerChoice>,
}

impl Peers {
    fn open(prefix: &str) -> Self {
        let ipc = Ipc::new("alloc-test-peers", prefix).unwrap();
        Self {
            command: ipc.subscriber(Channel::JointCommand).unwrap(),
            records: ipc.subscriber(Channel::StepRecord).unwrap(),
            belief: ipc.publisher(Channel::Belief).unwrap(),
            choice: ipc.publisher(Channel::ControllerChoice).unwrap(),
            _ipc: ipc,
        }
    }
}

/// Every this many cycles, the state is published only once the cycle waits for it.
const LATE_EVERY: u64 = 10;

/// How long after the cycle has started a late state is published.
const LATE_BY: Duration = Duration::from_micros(300);

/// What a run counted.
struct Counted {
    allocations: u64,
    dumps: u64,
    /// Cycles after the warm-up that found no state waiting and woke on its notification.
    woken_by_event: u64,
    /// States published late after the warm-up.
    late: u64,
}

/// The cube task's controllers with guarded approaches (`[controllers.transit]`) whose moves
/// hold their controller.
const GUARDED: Option<TransitSpec> = Some(TransitSpec {
    height_m: 0.12,
    capture_radius_m: 0.004,
    funnel_slope: 0.1,
    lift_band_m: 0.01,
    hold_s: 2.0,
});

/// A search on every target that engages at any height below 1 m, so that every cycle that
/// reaches its target runs it (about 2,100 of the 10,000 below, counted once by hand).
const SEARCH: SearchSpec = SearchSpec {
    radius_m: 0.02,
    circle_period_s: 2.0,
    spiral_period_s: 8.0,
    yaw_rad: 0.1,
    yaw_period_s: 3.0,
    engage_m: 1.0,
    fade_m: 0.01,
    press_m: 0.004,
    hold_s: 2.0,
};

/// Runs `cycles` cycles of the process against the world, with the estimator silent during
/// `silent` (so the cycle falls back to hold and hands a fault dump over), and returns what
/// the RT side allocated and how it woke up. `controllers` replaces the task's transit and
/// sets every target's search.
fn run(
    qp: QpBackend,
    wake: WakeMode,
    cycles: u64,
    silent: std::ops::Range<u64>,
    controllers: (Option<TransitSpec>, Option<SearchSpec>),
) -> Counted {
    let prefix = system_prefix(match wake {
        WakeMode::Event => "ev",
        WakeMode::Poll => "po",
    });
    let mut task = cube_task();
    task.controllers.transit = controllers.0;
    for target in &mut task.controllers.targets {
        target.search = controllers.1;
    }
    let config = RtConfig {
        qp_solver: qp,
        ..RtConfig::default()
    };
    let cycle = setup::build_cycle(&task, &config).unwrap();
    let ports = RtPorts::open(&prefix).unwrap();
    let peers = Peers::open(&prefix);
    let feeder = Feeder::start(&prefix);
    let output_dir = std::env::temp_dir().join(&prefix);
    std::fs::create_dir_all(&output_dir).unwrap();
    let params = LoopParams {
        wake: WakeParams {
            mode: wake,
            period_ns: 100_000,
            margin_ns: 50_000,
            window_ns: 2_000_000,
        },
        deadline_ns: 1_000_000,
        health_every_cycles: 40,
        max_cycles: None,
        output_dir,
    };
    let mut process = RtProcess::new(cycle, ports, params);
    let mut world = Lockstep::new(&config);
    let cube = task.prior.modes[0].mean.isometry();
    let warm_up = 300;
    let (mut allocations, mut late, mut woken_in_warm_up) = (0, 0, 0);
    for k in 0..warm_up + cycles {
        if k == warm_up {
            woken_in_warm_up = process.wake_counters().by_event;
        }
        // Simulated time stamps, 5 ms apart, as a lockstep simulator gives them.
        let state = world.measure();
        let in_silence = silent.contains(&k.saturating_sub(warm_up));
        if k % 4 == 0 && !in_silence {
            let n = 10;
            let b = belief(&[cube, cube], k + 1, state.header.stamp_ns, 7);
            peers.belief.send_copy(b).unwrap();
            peers
                .choice
                .send_copy(choice(
                    (k / 50 % n) as u32,
                    n as u32,
                    k + 1,
                    state.header.stamp_ns,
                ))
                .unwrap();
        }
        let is_late = wake == WakeMode::Event && k % LATE_EVERY == 0;
        let made = if is_late {
            feeder.publish(state, LATE_BY);
            let made = counted(|| while !process.step_once() {});
            feeder.published();
            late += u64::from(k >= warm_up);
            made
        } else {
            feeder.publish(state, Duration::ZERO);
            feeder.published();
            counted(|| assert!(process.step_once(), "a state was waiting"))
        };
        if k >= warm_up {
            allocations += made;
        }
        let mut command = None;
        while let Some(sample) = peers.command.receive().unwrap() {
            command = Some(*sample.payload());
        }
        while peers.records.receive().unwrap().is_some() {}
        world.apply(&command.expect("every state is answered"));
    }
    let c = process.cycle().counters();
    assert_eq!(c.cycles, warm_up + cycles);
    assert!(
        c.faulted_cycles() > 0 || silent.is_empty(),
        "the silent stretch faulted"
    );
    let woken_by_event = process.wake_counters().by_event - woken_in_warm_up;
    process.shutdown();
    Counted {
        allocations,
        dumps: process.counters().dumps_written,
        woken_by_event,
        late,
    }
}

/// A prefix of its own for every run, so that concurrent tests share no service: a peer joining
/// a service makes iceoryx2 set up the connection lazily, inside the next receive or send, which
/// allocates (once per new peer, not per cycle; see docs/decisions/0005). The warm-up absorbs
/// those of this test's own peers.
fn system_prefix(label: &str) -> String {
    static RUNS: AtomicU64 = AtomicU64::new(0);
    let run = RUNS.fetch_add(1, Ordering::Relaxed);
    format!("alloc{}x{run}{label}", std::process::id())
}

#[test]
fn ten_thousand_cycles_do_not_allocate() {
    // Guarded approaches with searches: every controller's goal is a waypoint or a search
    // computed in the cycle.
    let event = run(
        QpBackend::ActiveSet,
        WakeMode::Event,
        10_000,
        4_000..4_100,
        (GUARDED, Some(SEARCH)),
    );
    println!(
        "event wake-up: {} allocations in 10000 cycles ({} of them woken by the notification, {} states late), {} fault dumps handed over",
        event.allocations, event.woken_by_event, event.late, event.dumps
    );
    assert_eq!(event.allocations, 0);
    assert!(event.dumps >= 1, "the fault dump path ran");
    // A late state is found without waiting only when this thread was held up for longer than
    // `LATE_BY`, which a loaded machine does now and then.
    assert!(
        event.late >= 1_000 && event.woken_by_event >= event.late / 2,
        "the late states were waited for: {} woken by event, {} late",
        event.woken_by_event,
        event.late
    );
    let poll = run(
        QpBackend::ActiveSet,
        WakeMode::Poll,
        2_000,
        0..0,
        (None, None),
    );
    println!(
        "poll wake-up: {} allocations in 2000 cycles",
        poll.allocations
    );
    assert_eq!(poll.allocations, 0);
}

/// Why clarabel is not the default: it allocates in every solve (its timers), as measured in
/// `dependencies-measured.md`. If a release stops doing so, this test says so.
#[test]
fn the_clarabel_backend_allocates_in_every_solve() {
    let allocations = run(
        QpBackend::Clarabel,
        WakeMode::Event,
        500,
        0..0,
        (None, None),
    )
    .allocations;
    println!("clarabel: {allocations} allocations in 500 cycles");
    assert!(
        allocations >= 500,
        "clarabel allocated {allocations} times in 500 solves"
    );
}
