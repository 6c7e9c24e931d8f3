//! One bridge cycle: receive a monitoring datagram, publish its joint state, wait (boundedly) for
//! rt-loop's command answering it, and reply. Nothing here allocates, except the one-time fault
//! report.

use std::io::ErrorKind;
use std::net::SocketAddr;

use ipc::clock::monotonic_ns;
use shm_types::{JointCommand, JointState, JointStateFlags};

use super::Bridge;
use super::recent::{Recent, ReplyKind};
use crate::decode::decode_monitor;
use crate::encode::encode_command;
use crate::messages::{Command, FRI_JOINTS, Joints, Monitor, Quality, SessionState};
use crate::session::{CommandMode, ReplyPlan, measured_position};
use crate::wire::DecodeError;
use crate::wire::framing::Framing;

/// What one cycle did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CycleEvent {
    /// No datagram within the receive timeout.
    Timeout,
    /// A datagram was rejected (counted); no reply.
    Rejected(DecodeError),
    /// A duplicate or reordered datagram was ignored (counted); no reply.
    Stale,
    /// A message was accepted and answered as said.
    Answered(ReplyKind),
    /// The socket failed.
    SocketError,
}

/// Longest wait for rt-loop's command when the send period is unknown or long (ns).
const MAX_REPLY_BUDGET_NS: u64 = 2_000_000;

impl Bridge {
    /// Runs one cycle.
    pub fn cycle(&mut self) -> CycleEvent {
        let (len, from) = match self.socket.recv_from(&mut self.rx[..]) {
            Ok(received) => received,
            Err(e) if e.kind() == ErrorKind::Interrupted => return CycleEvent::Timeout,
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                self.session.on_timeout();
                self.check_fault();
                return CycleEvent::Timeout;
            }
            Err(_) => {
                self.counters.socket_errors += 1;
                return CycleEvent::SocketError;
            }
        };
        let received_ns = monotonic_ns();
        self.counters.datagrams += 1;
        let event = match self.accept(len) {
            Ok(monitor) => self.answer(&monitor, from, received_ns),
            Err(event) => event,
        };
        self.check_fault();
        event
    }

    /// Unframes, decodes and hands the message to the session.
    fn accept(&mut self, len: usize) -> Result<Monitor, CycleEvent> {
        let framing = *self
            .framing
            .get_or_insert_with(|| Framing::detect(&self.rx[..len]));
        let monitor = framing
            .unframe(&self.rx[..len])
            .map_err(DecodeError::from)
            .and_then(decode_monitor)
            .map_err(|e| self.reject(e))?;
        Ok(monitor)
    }

    fn reject(&mut self, error: DecodeError) -> CycleEvent {
        self.counters.rejected += 1;
        if self.counters.rejected <= 10 {
            eprintln!("proprio-fri-bridge: rejected datagram: {error}");
        }
        CycleEvent::Rejected(error)
    }

    fn answer(&mut self, monitor: &Monitor, from: SocketAddr, received_ns: u64) -> CycleEvent {
        let plan = match self.session.on_monitor(monitor) {
            Ok(plan) => plan,
            Err(crate::session::Refusal::Missing(e)) => return self.reject(e),
            Err(crate::session::Refusal::Stale { .. }) => return CycleEvent::Stale,
        };
        self.remember(monitor, received_ns);
        let measured = measured_position(monitor).ok();
        if let Some(q) = &measured {
            self.publish_state(monitor, q, received_ns);
        }
        let (reply, kind) = self.reply_for(plan, measured.as_ref(), monitor, received_ns);
        self.recent.set_last_reply(kind);
        if let Some(reply) = reply {
            self.send(&reply, from, received_ns);
        }
        self.publish_health_sometimes();
        CycleEvent::Answered(kind)
    }

    fn remember(&mut self, monitor: &Monitor, received_ns: u64) {
        let connection = monitor.connection_info;
        let q = monitor
            .monitor_data
            .and_then(|d| d.measured_joint_position)
            .map_or([0.0; FRI_JOINTS], |j| j.values);
        self.recent.push(Recent {
            received_ns,
            seq: monitor.header.sequence_counter,
            state: connection.map_or(SessionState::Idle, |c| c.session_state),
            quality: connection.map_or(Quality::Poor, |c| c.quality),
            q_rad: q,
            reply: ReplyKind::None,
        });
        self.send_period_ms = connection
            .and_then(|c| c.send_period_ms)
            .filter(|&ms| ms > 0)
            .unwrap_or(self.send_period_ms);
        self.receive_multiplier = connection
            .and_then(|c| c.receive_multiplier)
            .unwrap_or(1)
            .max(1);
    }

    fn publish_state(&mut self, monitor: &Monitor, q: &Joints, received_ns: u64) {
        self.state_seq += 1;
        let tau = monitor
            .monitor_data
            .and_then(|d| d.measured_torque)
            .filter(Joints::is_complete_and_finite);
        let tau_slice = tau.as_ref().map(|t| t.as_slice());
        let Ok(mut state) =
            JointState::new(self.state_seq, received_ns, 1, q.as_slice(), tau_slice)
        else {
            return;
        };
        if self.holding {
            state.flags |= JointStateFlags::HOLDING_NO_COMMAND;
        }
        if self.ports.state.send_copy(state).is_err() || self.ports.state_ready.notify().is_err() {
            self.counters.send_failures += 1;
        }
    }

    /// The reply for `plan`; `None` when nothing is to be sent.
    fn reply_for(
        &mut self,
        plan: ReplyPlan,
        measured: Option<&Joints>,
        monitor: &Monitor,
        received_ns: u64,
    ) -> (Option<Command>, ReplyKind) {
        let header = self.session.reply_header();
        match plan {
            ReplyPlan::None => (None, ReplyKind::None),
            ReplyPlan::HeaderOnly => (Some(Command::header_only(header)), ReplyKind::HeaderOnly),
            ReplyPlan::Echo { q_rad, with_torque } => {
                self.holding = false;
                (
                    Some(self.position_reply(q_rad, with_torque)),
                    ReplyKind::Echo,
                )
            }
            ReplyPlan::Hold { .. } => {
                self.session.on_hold(false);
                (measured.map(|q| self.hold(q, monitor)), ReplyKind::Hold)
            }
            ReplyPlan::Command => self.command_reply(measured, monitor, received_ns),
        }
    }

    fn command_reply(
        &mut self,
        measured: Option<&Joints>,
        monitor: &Monitor,
        received_ns: u64,
    ) -> (Option<Command>, ReplyKind) {
        let Some(measured) = measured else {
            return (None, ReplyKind::None);
        };
        match self.await_command(received_ns) {
            Some(command) => match self.limited(&command, measured) {
                Some(reply) => {
                    self.session.on_fresh_command();
                    self.holding = false;
                    (Some(reply), ReplyKind::Command)
                }
                None => {
                    self.session.on_hold(true);
                    (Some(self.hold(measured, monitor)), ReplyKind::Hold)
                }
            },
            None => {
                self.session.on_hold(true);
                (Some(self.hold(measured, monitor)), ReplyKind::Hold)
            }
        }
    }

    /// Waits until rt-loop's command answering the newest state arrives, or the budget ends.
    /// Commands answering older states are dropped: a stale target never reaches the robot.
    ///
    /// It blocks on rt-loop's notification (with `ppoll`: iceoryx2's timed wait allocates)
    /// rather than polling: on a shared core, a bridge waking every few microseconds above
    /// rt-loop's priority would stretch rt-loop's cycle.
    fn await_command(&mut self, received_ns: u64) -> Option<JointCommand> {
        let deadline_ns = received_ns + self.reply_budget_ns();
        loop {
            if let Some(command) = self.drain_commands() {
                return Some(command);
            }
            let now_ns = monotonic_ns();
            if now_ns >= deadline_ns {
                return None;
            }
            if ipc::poll::wait_notified(&self.ports.command_ready, deadline_ns - now_ns) {
                let _ = self.ports.command_ready.try_wait_all(|_| {});
            }
        }
    }

    fn drain_commands(&mut self) -> Option<JointCommand> {
        let mut answer = None;
        while let Ok(Some(sample)) = self.ports.commands.receive() {
            let command = *sample.payload();
            if command.answers_seq == self.state_seq {
                answer = Some(command);
            } else {
                self.counters.stale_commands += 1;
            }
        }
        answer
    }

    fn reply_budget_ns(&self) -> u64 {
        match self.config.reply_budget_us {
            Some(us) => us * 1000,
            None => (u64::from(self.send_period_ms) * 1_000_000 / 2).min(MAX_REPLY_BUDGET_NS),
        }
    }

    /// rt-loop's set-point through the limits, as a command; `None` when refused.
    fn limited(&mut self, command: &JointCommand, measured: &Joints) -> Option<Command> {
        let previous = self.last_sent_q.unwrap_or(measured.values);
        let limited = match self.limits.apply(command, &previous, self.reply_period_s()) {
            Ok(limited) => limited,
            Err(rejection) => {
                self.counters.commands_refused += 1;
                if self.counters.commands_refused <= 10 {
                    eprintln!("proprio-fri-bridge: refused command: {rejection:?}");
                }
                return None;
            }
        };
        self.counters.position_clamped += u64::from(limited.position_clamped);
        self.counters.step_clamped += u64::from(limited.step_clamped);
        let mut reply = self.position_reply(Joints::full(limited.q_rad), false);
        if self.config.mode == CommandMode::Torque {
            reply.joint_torque = Some(Joints::full(self.feedforward(measured, command)));
        }
        Some(reply)
    }

    /// τ = M(q) q̈_d: the acceleration feed-forward of the paper's impedance law; the robot's
    /// joint impedance adds stiffness, damping and gravity.
    fn feedforward(&mut self, measured: &Joints, command: &JointCommand) -> [f64; FRI_JOINTS] {
        let q = self.robot.joint_vector(measured.as_slice());
        let mass = self.robot.mass_matrix(&self.robot.forward(&q));
        let qdd = self.robot.joint_vector(&command.qdd_d_rad_s2[..FRI_JOINTS]);
        let tau_full = mass * qdd;
        let mut tau = [0.0; FRI_JOINTS];
        tau.copy_from_slice(&tau_full.as_slice()[..FRI_JOINTS]);
        self.counters.torque_clamped += u64::from(self.limits.clamp_torque(&mut tau));
        tau
    }

    /// A hold at the measured position, in the robot's command mode.
    fn hold(&mut self, measured: &Joints, monitor: &Monitor) -> Command {
        self.holding = true;
        let torque = monitor
            .ipo_data
            .and_then(|i| i.client_command_mode)
            .map_or(self.config.mode == CommandMode::Torque, |m| {
                m == crate::messages::ClientCommandMode::Torque
            });
        self.position_reply(*measured, torque)
    }

    fn position_reply(&mut self, q_rad: Joints, with_torque: bool) -> Command {
        let mut reply = Command::header_only(self.session.reply_header());
        reply.joint_position = Some(q_rad);
        if with_torque {
            reply.joint_torque = Some(Joints::full([0.0; FRI_JOINTS]));
        }
        reply
    }

    fn reply_period_s(&self) -> f64 {
        f64::from(self.send_period_ms) * 1e-3 * f64::from(self.receive_multiplier)
    }

    /// Encodes and sends; a reply with a non-finite value is never sent.
    fn send(&mut self, reply: &Command, to: SocketAddr, received_ns: u64) {
        let finite = |j: &Option<Joints>| j.is_none_or(|j| j.is_complete_and_finite());
        if !(finite(&reply.joint_position) && finite(&reply.joint_torque)) {
            self.counters.non_finite_blocked += 1;
            return;
        }
        let framing = self.framing.unwrap_or(Framing::Bare);
        let Ok(len) = encode_command(reply, framing, &mut self.tx[..]) else {
            self.counters.send_failures += 1;
            return;
        };
        if self.socket.send_to(&self.tx[..len], to).is_err() {
            self.counters.send_failures += 1;
            return;
        }
        let latency_ns = monotonic_ns().saturating_sub(received_ns);
        ipc::histogram::record(&mut self.latency, latency_ns);
        if latency_ns > u64::from(self.send_period_ms) * 1_000_000 {
            self.counters.late_replies += 1;
        }
        if let Some(q) = &reply.joint_position {
            self.last_sent_q = Some(q.values);
        }
        self.session.on_sent();
    }
}
