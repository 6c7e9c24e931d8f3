//! The fake controller's loop: one monitoring message per send period on absolute deadlines,
//! the replies collected and checked until the next one, the robot moved by the world model.

use std::net::{SocketAddr, UdpSocket};
use std::os::fd::AsRawFd;
use std::time::{SystemTime, UNIX_EPOCH};

use ipc::clock::monotonic_ns;
use ipc::{Ipc, IpcError, Publisher, signals};
use model::TaskError;
use prost::Message as _;
use shm_types::{Channel, GroundTruth};

use super::config::FakeConfig;
use super::report::FakeReport;
use super::robot::SimRobot;
use super::wire::{Outbox, SentLog};
use crate::bridge::FriVersion;
use crate::messages::{
    COMMAND_MESSAGE_ID, ClientCommandMode, FRI_JOINTS, MAX_DATAGRAM_BYTES, MONITOR_MESSAGE_ID,
    Quality, SafetyState, SessionState,
};
use crate::schema;

/// Why the fake controller could not run.
#[derive(Debug, thiserror::Error)]
pub enum FakeError {
    /// Bad configuration.
    #[error("{0}")]
    Config(String),
    /// The task file is invalid.
    #[error(transparent)]
    Task(#[from] TaskError),
    /// The UDP socket failed.
    #[error("UDP socket: {0}")]
    Socket(#[from] std::io::Error),
    /// The ground-truth port could not be opened.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// Messages a safety stop keeps COMMANDING_ACTIVE before commanding ends.
const SAFETY_STOP_MESSAGES: u64 = 2;

/// The running fake controller.
pub struct FakeController {
    config: FakeConfig,
    socket: UdpSocket,
    robot: SimRobot,
    truth: Option<(Ipc, Publisher<GroundTruth>)>,
    seq: u32,
    index: u64,
    state: SessionState,
    commanding_ended: bool,
    ipo_q: [f64; FRI_JOINTS],
    client_seq: Option<u32>,
    command: Option<[f64; FRI_JOINTS]>,
    /// The last command tracked and the message index it was tracked at.
    previous_command: Option<([f64; FRI_JOINTS], u64)>,
    replied_on_time: bool,
    missing_run: u64,
    sent: SentLog,
    outbox: Outbox,
    report: FakeReport,
}

impl FakeController {
    /// Setup: world, socket, optional ground-truth port.
    pub fn new(config: FakeConfig) -> Result<Self, FakeError> {
        config.validate().map_err(FakeError::Config)?;
        let task = model::Task::load(&config.task)?;
        let robot = SimRobot::new(&task, config.seed, config.encoder_sigma_deg)?;
        let socket = UdpSocket::bind(config.bind)?;
        socket.set_nonblocking(true)?;
        let truth = match &config.ground_truth_prefix {
            Some(prefix) => {
                let ipc = Ipc::new("proprio-fake-kuka", prefix)?;
                let publisher = ipc.publisher(Channel::GroundTruth)?;
                Some((ipc, publisher))
            }
            None => None,
        };
        let ipo_q = robot.q_true();
        Ok(Self {
            outbox: Outbox::new(config.version.framing()),
            config,
            socket,
            robot,
            truth,
            seq: 0,
            index: 0,
            state: SessionState::Idle,
            commanding_ended: false,
            ipo_q,
            client_seq: None,
            command: None,
            previous_command: None,
            replied_on_time: true,
            missing_run: 0,
            sent: SentLog::default(),
            report: FakeReport::default(),
        })
    }

    /// The controller's own address.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Runs the script to its end (or until a termination signal) and reports.
    pub fn run(&mut self) -> Result<FakeReport, FakeError> {
        let period_ns = u64::from(self.config.send_period_ms) * 1_000_000;
        let mut deadline_ns = monotonic_ns();
        while let Some(scripted) = self.scripted_state(self.index) {
            if signals::termination_requested() {
                break;
            }
            self.index += 1;
            self.enter(self.effective_state(scripted));
            self.supervise();
            self.move_robot();
            self.send_monitoring()?;
            deadline_ns += period_ns;
            self.collect_replies(deadline_ns)?;
        }
        self.outbox.flush_all(&self.socket, self.config.client)?;
        Ok(self.report)
    }

    /// The script's state for message `index` (from 0); `None` after the end.
    fn scripted_state(&self, index: u64) -> Option<SessionState> {
        let s = &self.config.script;
        let mut edge = 0;
        let phases = [
            (s.idle, SessionState::Idle),
            (s.monitoring_wait, SessionState::MonitoringWait),
            (s.monitoring_ready, SessionState::MonitoringReady),
            (s.commanding_wait, SessionState::CommandingWait),
            (
                s.commanding_active.unwrap_or(u64::MAX / 4),
                SessionState::CommandingActive,
            ),
            (s.after, SessionState::MonitoringReady),
            (s.after, SessionState::Idle),
        ];
        for (len, state) in phases {
            edge += len;
            if index < edge {
                return Some(state);
            }
        }
        None
    }

    /// After a supervision abort or a safety stop, commanding does not resume in this run.
    fn effective_state(&self, scripted: SessionState) -> SessionState {
        let commanding = matches!(
            scripted,
            SessionState::CommandingWait | SessionState::CommandingActive
        );
        if commanding && self.commanding_ended {
            SessionState::MonitoringReady
        } else {
            scripted
        }
    }

    fn enter(&mut self, state: SessionState) {
        if state == self.state {
            return;
        }
        // The Java-side motion holds where the robot is: that is the ipo path, never the
        // client's last command (which would make offsets accumulate).
        self.ipo_q = self.robot.q_true();
        self.robot.track(&self.ipo_q, &[0.0; FRI_JOINTS]);
        self.command = None;
        self.previous_command = None;
        self.missing_run = 0;
        self.replied_on_time = true;
        self.state = state;
    }

    /// Aborts commanding after too many messages without an on-time reply, and applies the
    /// injected safety stop.
    fn supervise(&mut self) {
        if self.state != SessionState::CommandingActive {
            return;
        }
        if self.replied_on_time {
            self.missing_run = 0;
        } else {
            self.missing_run += 1;
            self.report.max_missing_run = self.report.max_missing_run.max(self.missing_run);
        }
        self.replied_on_time = false;
        let limit =
            self.config.supervision.max_missing_replies * u64::from(self.config.receive_multiplier);
        if self.missing_run >= limit {
            self.report.supervision_aborts += 1;
            self.end_commanding();
        }
        if let Some(at) = self.config.faults.safety_stop_at
            && self.index == at + SAFETY_STOP_MESSAGES
        {
            self.report.safety_stops += 1;
            self.end_commanding();
        }
    }

    fn end_commanding(&mut self) {
        self.commanding_ended = true;
        self.enter(SessionState::MonitoringReady);
    }

    fn move_robot(&mut self) {
        if self.state == SessionState::CommandingActive {
            self.track_command();
        }
        self.robot
            .advance(f64::from(self.config.send_period_ms) * 1e-3);
        if self.state == SessionState::CommandingActive {
            let q = self.robot.q_true();
            let excursion = q
                .iter()
                .zip(&self.ipo_q)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            self.report.max_excursion_rad = self.report.max_excursion_rad.max(excursion);
        }
        if let Some((_, publisher)) = &self.truth {
            let mut truth = self.robot.ground_truth(self.index);
            truth.header.stamp_ns = monotonic_ns();
            let _ = publisher.send_copy(truth);
        }
    }

    /// Tracks the newest on-time command, with the velocity it implies over the time since the
    /// previous one (a late or missing reply makes that span longer, never the velocity larger).
    /// When the reply this message period expected is missing, the robot holds the last
    /// commanded position at rest: a velocity kept on a position that no longer moves would
    /// drive the joints away from it.
    fn track_command(&mut self) {
        let period_s = f64::from(self.config.send_period_ms) * 1e-3;
        if let Some(q) = self.command.take() {
            let (previous, at) = self.previous_command.unwrap_or((q, self.index - 1));
            let span_s = (self.index - at) as f64 * period_s;
            let qd: [f64; FRI_JOINTS] = std::array::from_fn(|i| (q[i] - previous[i]) / span_s);
            self.robot.track(&q, &qd);
            self.previous_command = Some((q, self.index));
        } else if let Some((q, at)) = self.previous_command
            && self.index - at >= u64::from(self.config.receive_multiplier)
        {
            self.robot.track(&q, &[0.0; FRI_JOINTS]);
        }
    }

    fn quality(&self) -> Quality {
        match self.config.faults.quality_drop {
            Some((at, len, quality)) if (at..at + len).contains(&self.index) => quality,
            _ => Quality::Excellent,
        }
    }

    fn safety(&self) -> SafetyState {
        match self.config.faults.safety_stop_at {
            Some(at) if self.index >= at => SafetyState::Stop1,
            _ => SafetyState::Normal,
        }
    }

    fn send_monitoring(&mut self) -> Result<(), FakeError> {
        self.seq = self.seq.wrapping_add(1);
        self.report.messages[self.state.code() as usize] += 1;
        let message = self.monitoring_message();
        let commanded = (self.config.version == FriVersion::V1).then(|| self.robot.q_setpoint());
        self.sent.push(self.seq, self.state, commanded, self.ipo_q);
        let payload = message.encode_to_vec();
        self.outbox.send(
            &payload,
            self.index,
            &self.config.faults,
            &mut self.report,
            &self.socket,
            self.config.client,
        )?;
        Ok(())
    }

    fn monitoring_message(&mut self) -> schema::FriMonitoringMessage {
        let joints = |values: [f64; FRI_JOINTS]| schema::JointValues {
            value: values.to_vec(),
        };
        let commanding = matches!(
            self.state,
            SessionState::CommandingWait | SessionState::CommandingActive
        );
        let now = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap_or_default();
        schema::FriMonitoringMessage {
            header: schema::MessageHeader {
                message_identifier: MONITOR_MESSAGE_ID,
                sequence_counter: self.seq,
                reflected_sequence_counter: self.client_seq.unwrap_or(0),
            },
            robot_info: Some(schema::RobotInfo {
                number_of_joints: Some(FRI_JOINTS as i32),
                safety_state: Some(self.safety().code() as i32),
                drive_state: vec![schema::DriveState::Active as i32; FRI_JOINTS],
                operation_mode: Some(schema::OperationMode::AutomaticMode as i32),
                control_mode: Some(schema::ControlMode::JointImpedanceControlmode as i32),
            }),
            monitor_data: Some(schema::MessageMonitorData {
                measured_joint_position: Some(joints(self.robot.q_measured())),
                measured_torque: Some(joints(self.robot.tau_measured())),
                commanded_joint_position: (self.config.version == FriVersion::V1)
                    .then(|| joints(self.robot.q_setpoint())),
                external_torque: Some(joints([0.0; FRI_JOINTS])),
                timestamp: Some(schema::TimeStamp {
                    sec: now.as_secs() as u32,
                    nanosec: now.subsec_nanos(),
                }),
                ..Default::default()
            }),
            connection_info: Some(schema::ConnectionInfo {
                session_state: self.state.code() as i32,
                quality: self.quality().code() as i32,
                send_period: Some(self.config.send_period_ms),
                receive_multiplier: Some(self.config.receive_multiplier),
            }),
            ipo_data: commanding.then(|| schema::MessageIpoData {
                joint_position: Some(joints(self.ipo_q)),
                client_command_mode: Some(self.config.mode.code() as i32),
                overlay_type: Some(schema::OverlayType::Joint as i32),
                tracking_performance: Some(1.0),
                ..Default::default()
            }),
            ..Default::default()
        }
    }

    /// Receives and checks replies until `deadline_ns`, releasing delayed datagrams when due.
    /// Waits with `ppoll` (a high-resolution timer), not a socket timeout (whole jiffies), so
    /// the next message goes out on time.
    fn collect_replies(&mut self, deadline_ns: u64) -> Result<(), FakeError> {
        let mut buf = [0u8; MAX_DATAGRAM_BYTES];
        loop {
            self.outbox.release_due(&self.socket, self.config.client)?;
            let now_ns = monotonic_ns();
            if now_ns >= deadline_ns {
                return Ok(());
            }
            let wait_ns = (deadline_ns - now_ns).min(self.outbox.next_due_in_ns(now_ns));
            if !ipc::poll::wait_readable(self.socket.as_raw_fd(), wait_ns)? {
                continue;
            }
            match self.socket.recv_from(&mut buf) {
                Ok((len, _)) => self.on_reply(&buf[..len]),
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
                Err(e) => return Err(e.into()),
            }
        }
    }

    fn on_reply(&mut self, datagram: &[u8]) {
        let Some(message) = self.decode_reply(datagram) else {
            self.report.bad_replies += 1;
            return;
        };
        let header = &message.header;
        if let Some(previous) = self.client_seq
            && header.sequence_counter != previous.wrapping_add(1)
        {
            self.report.client_counter_gaps += 1;
        }
        self.client_seq = Some(header.sequence_counter);
        let Some(sent) = self.sent.find(header.reflected_sequence_counter) else {
            self.report.unknown_reflections += 1;
            return;
        };
        let on_time = header.reflected_sequence_counter == self.seq;
        if !on_time {
            self.report.late_replies += 1;
        }
        self.report.replies[sent.state.code() as usize] += 1;
        let data = message.command_data.unwrap_or_default();
        if !all_finite(&data) {
            self.report.non_finite_values += 1;
            return;
        }
        self.check_reply(sent, &data, on_time);
    }

    fn decode_reply(&self, datagram: &[u8]) -> Option<schema::FriCommandMessage> {
        let payload = self.config.version.framing().unframe(datagram).ok()?;
        let message = schema::FriCommandMessage::decode(payload).ok()?;
        (message.header.message_identifier == COMMAND_MESSAGE_ID).then_some(message)
    }

    fn check_reply(
        &mut self,
        sent: super::wire::Sent,
        data: &schema::MessageCommandData,
        on_time: bool,
    ) {
        let position = data
            .joint_position
            .as_ref()
            .and_then(|j| <[f64; FRI_JOINTS]>::try_from(j.value.as_slice()).ok());
        let carries_data = data.joint_position.is_some()
            || data.joint_torque.is_some()
            || data.cartesian_wrench_feed_forward.is_some();
        match sent.state {
            SessionState::Idle => self.report.replies_in_idle += 1,
            SessionState::MonitoringWait | SessionState::MonitoringReady => {
                let echo_ok = sent.commanded.is_some() && position == sent.commanded;
                if carries_data && !echo_ok {
                    self.report.commands_outside_active += 1;
                }
            }
            SessionState::CommandingWait => {
                if position != Some(sent.ipo) {
                    self.report.commands_outside_active += 1;
                }
            }
            SessionState::CommandingActive => self.take_command(position, data, on_time),
        }
    }

    fn take_command(
        &mut self,
        position: Option<[f64; FRI_JOINTS]>,
        data: &schema::MessageCommandData,
        on_time: bool,
    ) {
        let Some(q) = position else {
            return;
        };
        self.report.commands_in_active += 1;
        if self.config.mode == ClientCommandMode::Torque
            && data
                .joint_torque
                .as_ref()
                .is_none_or(|t| t.value.len() != FRI_JOINTS)
        {
            self.report.missing_torque += 1;
        }
        if on_time && self.state == SessionState::CommandingActive {
            self.command = Some(q);
            self.replied_on_time = true;
        }
    }
}

fn all_finite(data: &schema::MessageCommandData) -> bool {
    let joints = |j: &Option<schema::JointValues>| {
        j.as_ref()
            .is_none_or(|j| j.value.iter().all(|v| v.is_finite()))
    };
    let wrench = data
        .cartesian_wrench_feed_forward
        .as_ref()
        .is_none_or(|w| w.element.iter().all(|v| v.is_finite()));
    joints(&data.joint_position) && joints(&data.joint_torque) && wrench
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD_S: f64 = 0.005;
    /// The commanded ramp on every joint (rad/s), well inside the iiwa's velocity limits.
    const RAMP_RAD_S: f64 = 0.5;

    fn commanding_fake() -> FakeController {
        let task = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../assets/tasks/peg-in-hole.toml");
        let client = SocketAddr::from(([127, 0, 0, 1], 9));
        let mut fake = FakeController::new(FakeConfig::new(task, client)).unwrap();
        fake.index = 1;
        fake.enter(SessionState::CommandingActive);
        fake
    }

    /// One message period: the command answering the previous message if there is one, then
    /// the world step.
    fn period(fake: &mut FakeController, command: Option<[f64; FRI_JOINTS]>) {
        fake.index += 1;
        fake.command = command;
        fake.move_robot();
    }

    /// How far the robot is past `q` in the direction of the ramp, on its worst joint.
    fn past(robot: &SimRobot, q: &[f64; FRI_JOINTS]) -> f64 {
        let now = robot.q_true();
        (0..FRI_JOINTS)
            .map(|i| now[i] - q[i])
            .fold(f64::MIN, f64::max)
    }

    /// The client ramps the joints, its replies stop for `gap` periods (late, so not taken),
    /// and its next command is where its ramp has got to, held from then on. Returns how far
    /// the robot ran past the command it held during the gap, and past that last command.
    fn ramp_with_a_gap(gap: u32) -> (f64, f64) {
        let mut fake = commanding_fake();
        let start = fake.robot.q_true();
        let ramp = |n: u32| -> [f64; FRI_JOINTS] {
            std::array::from_fn(|i| start[i] + RAMP_RAD_S * PERIOD_S * f64::from(n))
        };
        for n in 1..=40 {
            period(&mut fake, Some(ramp(n)));
        }
        let held = ramp(40);
        let mut past_held_rad = f64::MIN;
        for _ in 0..gap {
            period(&mut fake, None);
            past_held_rad = past_held_rad.max(past(&fake.robot, &held));
        }
        let last = ramp(41 + gap);
        let mut past_last_rad = f64::MIN;
        for _ in 0..100 {
            period(&mut fake, Some(last));
            past_last_rad = past_last_rad.max(past(&fake.robot, &last));
        }
        (past_held_rad, past_last_rad)
    }

    /// The ramp stopped by the client itself, with no gap, runs this far past its last command;
    /// a gap of missing replies must not make the robot run farther than that.
    #[test]
    fn missing_replies_hold_the_last_command_at_rest_and_the_catch_up_keeps_its_velocity() {
        let (_, stop_rad) = ramp_with_a_gap(0);
        let bound_rad = stop_rad + 0.002;
        for gap in [1, 5, 25] {
            let (past_held_rad, past_last_rad) = ramp_with_a_gap(gap);
            assert!(
                past_held_rad <= bound_rad && past_last_rad <= bound_rad,
                "gap {gap}: {past_held_rad} rad past the held command, {past_last_rad} rad past \
                 the last, against {stop_rad} rad for a stop without a gap"
            );
        }
    }
}
