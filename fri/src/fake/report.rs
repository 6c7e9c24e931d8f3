//! What the fake controller observed of the client: the checks the tests assert on.

use crate::messages::SessionState;

/// Counts per session state (indexed by the state's code).
pub type PerState = [u64; 5];

/// What the controller saw.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FakeReport {
    /// Monitoring messages generated (sent or dropped), per state.
    pub messages: PerState,
    /// Monitoring messages dropped on purpose.
    pub dropped: u64,
    /// Sent twice on purpose.
    pub duplicated: u64,
    /// Sent out of order on purpose.
    pub reordered: u64,
    /// Held back on purpose.
    pub delayed: u64,
    /// Corrupted on purpose (a flipped byte).
    pub corrupted: u64,
    /// Cut short on purpose.
    pub truncated: u64,
    /// Replies received, by the state of the message they answer.
    pub replies: PerState,
    /// Replies that could not be decoded (bad CRC, bad protobuf, wrong identifier).
    pub bad_replies: u64,
    /// Replies whose reflected counter names no message the controller sent.
    pub unknown_reflections: u64,
    /// Replies that arrived after the next message had been sent.
    pub late_replies: u64,
    /// Client counters that did not go up by one.
    pub client_counter_gaps: u64,
    /// Replies carrying command data where only the header, an echo or the ipo echo is right:
    /// a command outside COMMANDING_ACTIVE.
    pub commands_outside_active: u64,
    /// Replies in IDLE (there should be none).
    pub replies_in_idle: u64,
    /// Non-finite values in any reply.
    pub non_finite_values: u64,
    /// Replies in COMMANDING_ACTIVE with the command the mode needs.
    pub commands_in_active: u64,
    /// Replies in COMMANDING_ACTIVE without the joint torque TORQUE mode needs.
    pub missing_torque: u64,
    /// Longest run of COMMANDING_ACTIVE messages without an on-time reply.
    pub max_missing_run: u64,
    /// Commanding was aborted by the supervision.
    pub supervision_aborts: u64,
    /// Commanding was aborted by the injected safety stop.
    pub safety_stops: u64,
    /// Largest distance of any joint from the held ipo position while commanding (rad): shows
    /// that the client's commands moved the robot.
    pub max_excursion_rad: f64,
}

impl FakeReport {
    /// Messages of `state`.
    pub fn messages_in(&self, state: SessionState) -> u64 {
        self.messages[state.code() as usize]
    }

    /// Replies to messages of `state`.
    pub fn replies_to(&self, state: SessionState) -> u64 {
        self.replies[state.code() as usize]
    }
}
