//! The client side of an FRI session, as pure logic: which reply each monitoring message gets,
//! the sequence counters, the receive multiplier, and the loss and miss counts that stop
//! commanding (libfranka's model: consecutive misses past a threshold are a named fault).
//!
//! | state | reply |
//! |---|---|
//! | IDLE | none |
//! | MONITORING_WAIT, MONITORING_READY | header only (2.x); 1.x echoes `commandedJointPosition` |
//! | COMMANDING_WAIT | echo of `ipoData.jointPosition` (plus zero torque in TORQUE mode) |
//! | COMMANDING_ACTIVE | the command, when quality ≥ GOOD, no safety stop and no fault; else a hold |

use crate::messages::{
    COMMAND_MESSAGE_ID, ClientCommandMode, Header, Joints, Monitor, Quality, SafetyState,
    SessionState,
};
use crate::wire::DecodeError;

/// What the client commands in COMMANDING_ACTIVE.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandMode {
    /// Joint positions; under the robot's joint impedance control this is the paper's set-point.
    JointPosition,
    /// Joint positions plus joint torques (needs joint impedance on the robot).
    Torque,
}

impl CommandMode {
    /// The FRI code the robot application announces for this mode.
    pub fn fri_mode(self) -> ClientCommandMode {
        match self {
            Self::JointPosition => ClientCommandMode::JointPosition,
            Self::Torque => ClientCommandMode::Torque,
        }
    }
}

/// What to answer a monitoring message with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReplyPlan {
    /// No reply: IDLE, or not this message's turn under the receive multiplier.
    None,
    /// Header only (2.x monitoring).
    HeaderOnly,
    /// `jointPosition` = these values: the 1.x monitoring echo, or the ipo echo in
    /// COMMANDING_WAIT. `with_torque` adds a zero `jointTorque` (TORQUE mode).
    Echo {
        /// The echoed positions.
        q_rad: Joints,
        /// Add a zero torque.
        with_torque: bool,
    },
    /// COMMANDING_ACTIVE and allowed: send the latest fresh command, or a hold when none came.
    Command,
    /// COMMANDING_ACTIVE but not allowed to command: hold at the measured position.
    Hold {
        /// Why.
        reason: HoldReason,
    },
}

/// Why the bridge holds instead of commanding in COMMANDING_ACTIVE.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HoldReason {
    /// Connection quality below GOOD.
    Quality(Quality),
    /// The robot reports a safety stop.
    SafetyStop(SafetyState),
    /// The session stopped commanding after a fault.
    Faulted(SessionFault),
}

/// A fault that stops commanding until the session leaves COMMANDING_ACTIVE and the bridge is
/// restarted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SessionFault {
    /// Too many consecutive cycles without a fresh command reaching the robot: lost monitoring
    /// messages, receive timeouts, or no command from rt-loop in time.
    #[error(
        "communication constraints violated: {consecutive_misses} consecutive misses (limit {limit})"
    )]
    CommunicationLost {
        /// Misses in a row when the fault was raised.
        consecutive_misses: u32,
        /// The configured limit.
        limit: u32,
    },
    /// The robot application expects another command mode than the bridge is configured for.
    #[error(
        "the robot application expects command mode {expected:?}, the bridge sends {configured:?}"
    )]
    ModeMismatch {
        /// Mode in `ipoData.clientCommandMode`.
        expected: ClientCommandMode,
        /// Mode of the bridge's configuration.
        configured: ClientCommandMode,
    },
}

/// A monitoring message the session refuses (counted, no reply).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// A required field for the bridge is missing.
    Missing(DecodeError),
    /// Its sequence counter is not newer than the last one: a duplicate or a reordered datagram.
    Stale {
        /// Its counter.
        seq: u32,
        /// The newest counter seen.
        newest: u32,
    },
}

/// What the session counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SessionCounters {
    /// Monitoring messages accepted.
    pub received: u64,
    /// Monitoring messages lost, from gaps in their sequence counter.
    pub lost: u64,
    /// Duplicated or reordered messages refused.
    pub stale: u64,
    /// Replies sent.
    pub replies: u64,
    /// COMMANDING_ACTIVE replies that carried a fresh command.
    pub fresh_commands: u64,
    /// COMMANDING_ACTIVE replies that held instead.
    pub holds: u64,
    /// Of those, the holds because commanding was not allowed (quality, safety stop, fault);
    /// the others held for want of a fresh command.
    pub holds_not_allowed: u64,
    /// Misses: lost messages, timeouts and holds for want of a command, while commanding.
    pub misses: u64,
    /// Session state changes.
    pub transitions: u64,
}

impl SessionCounters {
    /// Share of COMMANDING_ACTIVE replies with a fresh command (libfranka's success rate).
    pub fn command_success_rate(&self) -> f64 {
        let total = self.fresh_commands + self.holds;
        if total == 0 {
            1.0
        } else {
            self.fresh_commands as f64 / total as f64
        }
    }
}

/// The client's session.
pub struct Session {
    mode: CommandMode,
    miss_limit: u32,
    state: SessionState,
    newest_seq: Option<u32>,
    reply_seq: u32,
    turn: u64,
    consecutive_misses: u32,
    timeouts_since_message: u32,
    fault: Option<SessionFault>,
    counters: SessionCounters,
}

impl Session {
    /// A session that commands in `mode` and stops after `miss_limit` consecutive misses.
    pub fn new(mode: CommandMode, miss_limit: u32) -> Self {
        Self {
            mode,
            miss_limit: miss_limit.max(1),
            state: SessionState::Idle,
            newest_seq: None,
            reply_seq: 0,
            turn: 0,
            consecutive_misses: 0,
            timeouts_since_message: 0,
            fault: None,
            counters: SessionCounters::default(),
        }
    }

    /// The state of the last accepted message.
    pub fn state(&self) -> SessionState {
        self.state
    }

    /// The fault that stopped commanding, if any.
    pub fn fault(&self) -> Option<SessionFault> {
        self.fault
    }

    /// The counters.
    pub fn counters(&self) -> SessionCounters {
        self.counters
    }

    /// Misses in a row so far.
    pub fn consecutive_misses(&self) -> u32 {
        self.consecutive_misses
    }

    /// Takes in one decoded monitoring message and plans its reply.
    pub fn on_monitor(&mut self, monitor: &Monitor) -> Result<ReplyPlan, Refusal> {
        let connection =
            monitor
                .connection_info
                .ok_or(Refusal::Missing(DecodeError::MissingField {
                    field: "connectionInfo",
                }))?;
        let lost = self.check_sequence(monitor.header.sequence_counter)?;
        self.counters.received += 1;
        self.counters.lost += u64::from(lost);
        self.enter(connection.session_state);
        // Timeouts during the gap were already counted as misses.
        let unseen = lost.saturating_sub(self.timeouts_since_message);
        self.timeouts_since_message = 0;
        if self.state == SessionState::CommandingActive && unseen > 0 {
            self.miss(unseen);
        }
        let multiplier = u64::from(connection.receive_multiplier.unwrap_or(1).max(1));
        let my_turn = self.turn.is_multiple_of(multiplier);
        self.turn += 1;
        if !my_turn {
            return Ok(ReplyPlan::None);
        }
        self.plan(monitor, connection.quality)
    }

    /// A receive timeout: while commanding it is a miss. After a silence a counter that is not
    /// newer is taken as a new start (a restarted controller counts from the start again).
    pub fn on_timeout(&mut self) {
        self.timeouts_since_message = self.timeouts_since_message.saturating_add(1);
        if self.state == SessionState::CommandingActive {
            self.miss(1);
        }
    }

    /// The reply to the last accepted message carried a fresh command.
    pub fn on_fresh_command(&mut self) {
        self.counters.fresh_commands += 1;
        self.consecutive_misses = 0;
    }

    /// The reply to the last accepted message held; `for_want_of_command` when that is because
    /// no fresh command came in time (a miss), not because commanding is not allowed.
    pub fn on_hold(&mut self, for_want_of_command: bool) {
        self.counters.holds += 1;
        if for_want_of_command {
            self.miss(1);
        } else {
            self.counters.holds_not_allowed += 1;
        }
    }

    /// The header of the next reply, answering the last accepted message.
    pub fn reply_header(&self) -> Header {
        Header {
            message_identifier: COMMAND_MESSAGE_ID,
            sequence_counter: self.reply_seq,
            reflected_sequence_counter: self.newest_seq.unwrap_or(0),
        }
    }

    /// A reply was sent: the client counter goes up.
    pub fn on_sent(&mut self) {
        self.reply_seq = self.reply_seq.wrapping_add(1);
        self.counters.replies += 1;
    }

    /// Returns the number of messages lost before `seq`, or refuses an old one. Counters wrap.
    fn check_sequence(&mut self, seq: u32) -> Result<u32, Refusal> {
        let lost = match self.newest_seq {
            None => 0,
            Some(newest) => {
                let step = seq.wrapping_sub(newest);
                let newer = step != 0 && step <= u32::MAX / 2;
                match (newer, self.timeouts_since_message > 0) {
                    (true, _) => step - 1,
                    // After a silence: a restarted controller, counting from the start again.
                    (false, true) => 0,
                    (false, false) => {
                        self.counters.stale += 1;
                        return Err(Refusal::Stale { seq, newest });
                    }
                }
            }
        };
        self.newest_seq = Some(seq);
        Ok(lost)
    }

    fn enter(&mut self, state: SessionState) {
        if state == self.state {
            return;
        }
        self.counters.transitions += 1;
        if state == SessionState::CommandingActive {
            self.consecutive_misses = 0;
        }
        self.state = state;
    }

    fn miss(&mut self, count: u32) {
        self.counters.misses += u64::from(count);
        self.consecutive_misses = self.consecutive_misses.saturating_add(count);
        if self.fault.is_none() && self.consecutive_misses >= self.miss_limit {
            self.fault = Some(SessionFault::CommunicationLost {
                consecutive_misses: self.consecutive_misses,
                limit: self.miss_limit,
            });
        }
    }

    fn plan(&mut self, monitor: &Monitor, quality: Quality) -> Result<ReplyPlan, Refusal> {
        let with_torque = self.robot_mode(monitor) == ClientCommandMode::Torque;
        Ok(match self.state {
            SessionState::Idle => ReplyPlan::None,
            SessionState::MonitoringWait | SessionState::MonitoringReady => monitor
                .monitor_data
                .and_then(|d| d.commanded_joint_position)
                .map_or(ReplyPlan::HeaderOnly, |q_rad| ReplyPlan::Echo {
                    q_rad,
                    with_torque: false,
                }),
            SessionState::CommandingWait => ReplyPlan::Echo {
                q_rad: ipo_position(monitor)?,
                with_torque,
            },
            SessionState::CommandingActive => self.plan_active(monitor, quality)?,
        })
    }

    fn plan_active(&mut self, monitor: &Monitor, quality: Quality) -> Result<ReplyPlan, Refusal> {
        measured_position(monitor)?;
        self.check_mode(monitor);
        let safety = monitor
            .robot_info
            .and_then(|r| r.safety_state)
            .unwrap_or(SafetyState::Normal);
        let reason = if let Some(fault) = self.fault {
            Some(HoldReason::Faulted(fault))
        } else if safety != SafetyState::Normal {
            Some(HoldReason::SafetyStop(safety))
        } else if quality < Quality::Good {
            Some(HoldReason::Quality(quality))
        } else {
            None
        };
        Ok(reason.map_or(ReplyPlan::Command, |reason| ReplyPlan::Hold { reason }))
    }

    fn check_mode(&mut self, monitor: &Monitor) {
        let expected = self.robot_mode(monitor);
        let configured = self.mode.fri_mode();
        if expected != configured && self.fault.is_none() {
            self.fault = Some(SessionFault::ModeMismatch {
                expected,
                configured,
            });
        }
    }

    /// The mode the robot application announces, or the configured one when it says nothing.
    fn robot_mode(&self, monitor: &Monitor) -> ClientCommandMode {
        monitor
            .ipo_data
            .and_then(|ipo| ipo.client_command_mode)
            .unwrap_or(self.mode.fri_mode())
    }
}

/// `ipoData.jointPosition`, required in COMMANDING_WAIT.
fn ipo_position(monitor: &Monitor) -> Result<Joints, Refusal> {
    monitor
        .ipo_data
        .and_then(|ipo| ipo.joint_position)
        .filter(Joints::is_complete_and_finite)
        .ok_or(Refusal::Missing(DecodeError::MissingField {
            field: "ipoData.jointPosition",
        }))
}

/// `monitorData.measuredJointPosition` with all joints and finite, required to command.
pub fn measured_position(monitor: &Monitor) -> Result<Joints, Refusal> {
    monitor
        .monitor_data
        .and_then(|d| d.measured_joint_position)
        .filter(Joints::is_complete_and_finite)
        .ok_or(Refusal::Missing(DecodeError::MissingField {
            field: "monitorData.measuredJointPosition",
        }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::{ConnectionInfo, IpoData, MONITOR_MESSAGE_ID, MonitorData, RobotInfo};

    const Q: [f64; 7] = [0.1, 0.2, 0.3, -0.4, 0.5, 0.6, 0.7];

    fn message(seq: u32, state: SessionState, quality: Quality) -> Monitor {
        Monitor {
            header: Header {
                message_identifier: MONITOR_MESSAGE_ID,
                sequence_counter: seq,
                reflected_sequence_counter: 0,
            },
            robot_info: None,
            monitor_data: Some(MonitorData {
                measured_joint_position: Some(Joints::full(Q)),
                ..Default::default()
            }),
            connection_info: Some(ConnectionInfo {
                session_state: state,
                quality,
                send_period_ms: Some(5),
                receive_multiplier: Some(1),
            }),
            ipo_data: Some(IpoData {
                joint_position: Some(Joints::full(Q)),
                client_command_mode: Some(ClientCommandMode::JointPosition),
                ..Default::default()
            }),
        }
    }

    #[test]
    fn each_state_gets_its_reply() {
        let mut session = Session::new(CommandMode::JointPosition, 20);
        let plan = |s: &mut Session, seq, state, quality| {
            s.on_monitor(&message(seq, state, quality)).unwrap()
        };
        assert_eq!(
            plan(&mut session, 1, SessionState::Idle, Quality::Good),
            ReplyPlan::None
        );
        assert_eq!(
            plan(&mut session, 2, SessionState::MonitoringWait, Quality::Poor),
            ReplyPlan::HeaderOnly
        );
        assert_eq!(
            plan(&mut session, 3, SessionState::CommandingWait, Quality::Good),
            ReplyPlan::Echo {
                q_rad: Joints::full(Q),
                with_torque: false
            }
        );
        assert_eq!(
            plan(
                &mut session,
                4,
                SessionState::CommandingActive,
                Quality::Good
            ),
            ReplyPlan::Command
        );
        assert_eq!(
            plan(
                &mut session,
                5,
                SessionState::CommandingActive,
                Quality::Fair
            ),
            ReplyPlan::Hold {
                reason: HoldReason::Quality(Quality::Fair)
            }
        );
        let mut stopped = message(6, SessionState::CommandingActive, Quality::Excellent);
        stopped.robot_info = Some(RobotInfo {
            safety_state: Some(SafetyState::Stop1),
            ..Default::default()
        });
        assert_eq!(
            session.on_monitor(&stopped).unwrap(),
            ReplyPlan::Hold {
                reason: HoldReason::SafetyStop(SafetyState::Stop1)
            }
        );
        assert_eq!(session.counters().transitions, 3);
    }

    #[test]
    fn fri_1_monitoring_echoes_the_commanded_position() {
        let mut session = Session::new(CommandMode::JointPosition, 20);
        let mut m = message(1, SessionState::MonitoringReady, Quality::Good);
        m.monitor_data.as_mut().unwrap().commanded_joint_position = Some(Joints::full(Q));
        assert_eq!(
            session.on_monitor(&m).unwrap(),
            ReplyPlan::Echo {
                q_rad: Joints::full(Q),
                with_torque: false
            }
        );
    }

    #[test]
    fn the_receive_multiplier_skips_messages() {
        let mut session = Session::new(CommandMode::JointPosition, 20);
        let replies: Vec<bool> = (1..=9)
            .map(|seq| {
                let mut m = message(seq, SessionState::MonitoringReady, Quality::Good);
                m.connection_info.as_mut().unwrap().receive_multiplier = Some(3);
                session.on_monitor(&m).unwrap() != ReplyPlan::None
            })
            .collect();
        assert_eq!(
            replies,
            [true, false, false, true, false, false, true, false, false]
        );
    }

    #[test]
    fn gaps_are_lost_messages_and_too_many_misses_stop_commanding() {
        let mut session = Session::new(CommandMode::JointPosition, 5);
        let active = |seq| message(seq, SessionState::CommandingActive, Quality::Good);
        session.on_monitor(&active(10)).unwrap();
        session.on_fresh_command();
        session.on_monitor(&active(14)).unwrap();
        assert_eq!(session.counters().lost, 3);
        assert_eq!(session.consecutive_misses(), 3);
        assert_eq!(session.fault(), None);
        session.on_fresh_command();
        assert_eq!(session.consecutive_misses(), 0);
        assert_eq!(
            session.on_monitor(&active(20)).unwrap(),
            ReplyPlan::Hold {
                reason: HoldReason::Faulted(SessionFault::CommunicationLost {
                    consecutive_misses: 5,
                    limit: 5
                })
            }
        );
        // The fault stays after commanding resumes with good messages.
        session.on_monitor(&active(21)).unwrap();
        assert!(matches!(
            session.on_monitor(&active(22)).unwrap(),
            ReplyPlan::Hold {
                reason: HoldReason::Faulted(_)
            }
        ));
    }

    #[test]
    fn duplicates_and_reordered_messages_are_refused() {
        let mut session = Session::new(CommandMode::JointPosition, 20);
        let m = |seq| message(seq, SessionState::MonitoringReady, Quality::Good);
        session.on_monitor(&m(5)).unwrap();
        assert_eq!(
            session.on_monitor(&m(5)),
            Err(Refusal::Stale { seq: 5, newest: 5 })
        );
        session.on_monitor(&m(7)).unwrap();
        assert_eq!(
            session.on_monitor(&m(6)),
            Err(Refusal::Stale { seq: 6, newest: 7 })
        );
        // Counters wrap.
        session.on_monitor(&m(u32::MAX)).unwrap_err();
        let mut wrapping = Session::new(CommandMode::JointPosition, 20);
        wrapping.on_monitor(&m(u32::MAX)).unwrap();
        wrapping.on_monitor(&m(0)).unwrap();
        assert_eq!(wrapping.counters().lost, 0);
        assert_eq!(session.counters().stale, 3);
    }

    #[test]
    fn after_a_silence_a_restarted_counter_is_a_new_start() {
        let mut session = Session::new(CommandMode::JointPosition, 20);
        let m = |seq| message(seq, SessionState::MonitoringReady, Quality::Good);
        session.on_monitor(&m(500)).unwrap();
        session.on_timeout();
        assert_eq!(session.on_monitor(&m(1)).unwrap(), ReplyPlan::HeaderOnly);
        assert_eq!(session.on_monitor(&m(2)).unwrap(), ReplyPlan::HeaderOnly);
        assert_eq!(session.counters().stale, 0);
    }

    #[test]
    fn timeouts_in_a_gap_are_not_counted_twice() {
        let mut session = Session::new(CommandMode::JointPosition, 100);
        let active = |seq| message(seq, SessionState::CommandingActive, Quality::Good);
        session.on_monitor(&active(1)).unwrap();
        session.on_timeout();
        session.on_timeout();
        session.on_monitor(&active(12)).unwrap();
        assert_eq!(session.counters().lost, 10);
        assert_eq!(session.consecutive_misses(), 10);
    }

    #[test]
    fn a_mode_mismatch_stops_commanding() {
        let mut session = Session::new(CommandMode::JointPosition, 20);
        let mut m = message(1, SessionState::CommandingActive, Quality::Good);
        m.ipo_data.as_mut().unwrap().client_command_mode = Some(ClientCommandMode::Torque);
        assert!(matches!(
            session.on_monitor(&m).unwrap(),
            ReplyPlan::Hold {
                reason: HoldReason::Faulted(SessionFault::ModeMismatch { .. })
            }
        ));
    }

    #[test]
    fn commanding_without_a_measured_position_is_refused() {
        let mut session = Session::new(CommandMode::JointPosition, 20);
        let mut m = message(1, SessionState::CommandingActive, Quality::Good);
        m.monitor_data = None;
        assert!(matches!(session.on_monitor(&m), Err(Refusal::Missing(_))));
    }
}
