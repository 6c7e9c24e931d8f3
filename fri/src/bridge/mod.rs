//! The FRI bridge: the hardware process for a real LBR iiwa.
//!
//! Setup ([`Bridge::new`]) loads the robot model for the limits, binds the UDP socket, opens the
//! iceoryx2 ports and preallocates the buffers and the histogram. The cycle
//! ([`Bridge::cycle`], in `cycle.rs`) allocates nothing.

mod config;
mod cycle;
mod ports;
mod recent;

use std::net::UdpSocket;
use std::path::Path;
use std::time::Duration;

use hdrhistogram::Histogram;
use ipc::clock::monotonic_ns;
use ipc::{IpcError, signals};
use model::{RobotModel, TaskError};
use shm_types::{Health, ProcessKind, ProcessState};

pub use config::{BridgeConfig, FriVersion, RtSettings, USAGE};
pub use cycle::CycleEvent;
pub use ports::BridgePorts;
pub use recent::{Recent, RecentStates, ReplyKind};

use crate::limits::CommandLimits;
use crate::messages::{FRI_JOINTS, MAX_DATAGRAM_BYTES};
use crate::session::{Session, SessionCounters, SessionFault};
use crate::wire::framing::Framing;

/// Why the bridge could not start.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The task file is invalid.
    #[error(transparent)]
    Task(#[from] TaskError),
    /// The robot cannot be commanded over FRI.
    #[error("{0}")]
    Robot(String),
    /// The UDP socket could not be set up.
    #[error("UDP socket {addr}: {source}")]
    Socket {
        /// Address.
        addr: std::net::SocketAddr,
        /// Cause.
        source: std::io::Error,
    },
    /// A port could not be opened.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// What the bridge counted besides the session's counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BridgeCounters {
    /// Datagrams received.
    pub datagrams: u64,
    /// Datagrams rejected: framing, CRC, decoding, missing fields.
    pub rejected: u64,
    /// rt-loop commands refused by the limits check (malformed, non-finite, wrong joints).
    pub commands_refused: u64,
    /// rt-loop commands that answered an older state and were dropped.
    pub stale_commands: u64,
    /// Replies with a position clamped into the joint limits.
    pub position_clamped: u64,
    /// Replies with a step clamped to the velocity limit.
    pub step_clamped: u64,
    /// Replies with a torque clamped.
    pub torque_clamped: u64,
    /// Replies blocked because a value was not finite.
    pub non_finite_blocked: u64,
    /// Replies sent later than one send period after the message arrived.
    pub late_replies: u64,
    /// Sends (UDP or iceoryx2) that failed.
    pub send_failures: u64,
    /// Socket receive errors other than timeouts.
    pub socket_errors: u64,
}

/// What a run ended with.
#[derive(Clone, Debug, PartialEq)]
pub struct BridgeSummary {
    /// The bridge's counters.
    pub counters: BridgeCounters,
    /// The session's counters.
    pub session: SessionCounters,
    /// The fault that stopped commanding, if one did.
    pub fault: Option<SessionFault>,
    /// Receive → reply latency percentiles p50, p99, p99.9, p99.99, max (µs).
    pub latency_us: [f64; 5],
}

/// The running bridge.
pub struct Bridge {
    config: BridgeConfig,
    socket: UdpSocket,
    ports: BridgePorts,
    robot: RobotModel,
    limits: CommandLimits,
    session: Session,
    framing: Option<Framing>,
    rx: Box<[u8; MAX_DATAGRAM_BYTES]>,
    tx: Box<[u8; MAX_DATAGRAM_BYTES]>,
    state_seq: u64,
    send_period_ms: u32,
    receive_multiplier: u32,
    last_sent_q: Option<[f64; FRI_JOINTS]>,
    holding: bool,
    recent: RecentStates,
    latency: Histogram<u64>,
    counters: BridgeCounters,
    fault_reported: bool,
    health_seq: u64,
    heartbeat: ipc::systemd::Heartbeat,
}

/// Health is published every this many datagrams.
const HEALTH_EVERY: u64 = 20;

impl Bridge {
    /// Setup: robot model and limits, UDP socket, iceoryx2 ports, buffers.
    pub fn new(config: BridgeConfig) -> Result<Self, BridgeError> {
        let task = model::Task::load(&config.task)?;
        let robot = task.robot_model()?;
        let limits = CommandLimits::from_robot(
            &robot,
            config.limit_margin_deg.to_radians(),
            config.torque_share,
        )
        .map_err(BridgeError::Robot)?;
        let socket = bind(&config)?;
        let ports = BridgePorts::open(&config.prefix)?;
        eprintln!(
            "proprio-fri-bridge: robot `{}`, listening on {}, version {}, mode {:?}, miss limit {}",
            robot.name,
            socket.local_addr().map_or(config.bind, |a| a),
            config
                .version
                .map_or("auto".to_string(), |v| format!("{v:?}")),
            config.mode,
            config.miss_limit
        );
        Ok(Self {
            session: Session::new(config.mode, config.miss_limit),
            framing: config.version.map(FriVersion::framing),
            rx: Box::new([0; MAX_DATAGRAM_BYTES]),
            tx: Box::new([0; MAX_DATAGRAM_BYTES]),
            state_seq: 0,
            send_period_ms: 5,
            receive_multiplier: 1,
            last_sent_q: None,
            holding: false,
            recent: RecentStates::default(),
            latency: ipc::histogram::new_ns(),
            counters: BridgeCounters::default(),
            fault_reported: false,
            health_seq: 0,
            heartbeat: ipc::systemd::Heartbeat::new(),
            config,
            socket,
            ports,
            robot,
            limits,
        })
    }

    /// The bound UDP address (useful with port 0).
    pub fn local_addr(&self) -> std::net::SocketAddr {
        self.socket.local_addr().unwrap_or(self.config.bind)
    }

    /// The heartbeat the loop bumps each cycle, for the systemd watchdog feeder.
    pub fn heartbeat(&self) -> ipc::systemd::Heartbeat {
        self.heartbeat.clone()
    }

    /// Runs cycles until the configured number of datagrams or a termination signal.
    pub fn run(&mut self) -> BridgeSummary {
        while !self.finished() {
            self.heartbeat.beat();
            self.cycle();
        }
        self.publish_health(ProcessState::Stopping);
        self.summary()
    }

    /// The counters and latency so far.
    pub fn summary(&self) -> BridgeSummary {
        BridgeSummary {
            counters: self.counters,
            session: self.session.counters(),
            fault: self.session.fault(),
            latency_us: ipc::histogram::percentiles_us(&self.latency),
        }
    }

    /// The session.
    pub fn session(&self) -> &Session {
        &self.session
    }

    /// The framing in use (detected or configured).
    pub fn framing(&self) -> Option<Framing> {
        self.framing
    }

    /// The recent states.
    pub fn recent(&self) -> &RecentStates {
        &self.recent
    }

    /// Writes the receive → reply histogram.
    pub fn write_histogram(&self, path: &Path) -> std::io::Result<()> {
        ipc::histogram::write_hgrm(path, &self.latency)
    }

    fn finished(&self) -> bool {
        signals::termination_requested()
            || self
                .config
                .max_datagrams
                .is_some_and(|max| self.counters.datagrams >= max)
    }

    /// Reports a new fault once: the named error and the recent states.
    fn check_fault(&mut self) {
        if self.fault_reported {
            return;
        }
        if let Some(fault) = self.session.fault() {
            self.fault_reported = true;
            eprintln!(
                "proprio-fri-bridge: STOPPED COMMANDING: {fault}; holding at the measured position until restarted\n{}",
                self.recent.dump()
            );
            self.publish_health(ProcessState::Faulted);
        }
    }

    fn publish_health_sometimes(&mut self) {
        if self.counters.datagrams.is_multiple_of(HEALTH_EVERY) {
            let state = if self.session.fault().is_some() {
                ProcessState::Faulted
            } else if self.holding {
                ProcessState::Degraded
            } else {
                ProcessState::Running
            };
            self.publish_health(state);
        }
    }

    /// `cycles` counts datagrams, `faults` rejected datagrams plus refused commands,
    /// `stale_inputs` holds; `detail` is [session state, lost messages, late replies,
    /// consecutive misses].
    fn publish_health(&mut self, state: ProcessState) {
        self.health_seq += 1;
        let s = self.session.counters();
        let c = self.counters;
        let mut health = Health::new(
            ProcessKind::FriBridge,
            state,
            self.health_seq,
            monotonic_ns(),
        );
        health.cycles = c.datagrams;
        health.deadline_misses = c.late_replies;
        health.faults = c.rejected + c.commands_refused;
        health.stale_inputs = s.holds;
        health.detail = [
            u64::from(self.session.state().code()),
            s.lost,
            c.late_replies,
            u64::from(self.session.consecutive_misses()),
        ];
        if self.ports.health.send_copy(health).is_err() {
            self.counters.send_failures += 1;
        }
    }
}

fn bind(config: &BridgeConfig) -> Result<UdpSocket, BridgeError> {
    let error = |source| BridgeError::Socket {
        addr: config.bind,
        source,
    };
    let socket = UdpSocket::bind(config.bind).map_err(error)?;
    socket
        .set_read_timeout(Some(Duration::from_millis(config.receive_timeout_ms)))
        .map_err(error)?;
    Ok(socket)
}
