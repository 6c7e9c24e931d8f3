//! The last states the bridge saw and what it answered: a fixed ring, dumped when commanding
//! stops on a fault (libfranka keeps such a log for its error reports).

use std::fmt::Write as _;

use crate::messages::{FRI_JOINTS, Quality, SessionState};

/// Entries kept.
pub const RECENT_CAPACITY: usize = 32;

/// What the bridge replied.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReplyKind {
    /// Nothing.
    None,
    /// Header only.
    HeaderOnly,
    /// An echo (1.x monitoring, or the ipo position in COMMANDING_WAIT).
    Echo,
    /// rt-loop's command, after the limits.
    Command,
    /// A hold at the measured position.
    Hold,
}

/// One received state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Recent {
    /// Receive time (monotonic ns).
    pub received_ns: u64,
    /// Controller sequence counter.
    pub seq: u32,
    /// Session state.
    pub state: SessionState,
    /// Connection quality.
    pub quality: Quality,
    /// Measured joint positions (rad), zero when absent.
    pub q_rad: [f64; FRI_JOINTS],
    /// The reply.
    pub reply: ReplyKind,
}

/// The ring.
pub struct RecentStates {
    entries: [Option<Recent>; RECENT_CAPACITY],
    next: usize,
}

impl Default for RecentStates {
    fn default() -> Self {
        Self {
            entries: [None; RECENT_CAPACITY],
            next: 0,
        }
    }
}

impl RecentStates {
    /// Adds an entry, overwriting the oldest.
    pub fn push(&mut self, entry: Recent) {
        self.entries[self.next] = Some(entry);
        self.next = (self.next + 1) % RECENT_CAPACITY;
    }

    /// Sets the reply of the newest entry.
    pub fn set_last_reply(&mut self, reply: ReplyKind) {
        let last = (self.next + RECENT_CAPACITY - 1) % RECENT_CAPACITY;
        if let Some(entry) = &mut self.entries[last] {
            entry.reply = reply;
        }
    }

    /// Oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &Recent> {
        (0..RECENT_CAPACITY)
            .filter_map(move |i| self.entries[(self.next + i) % RECENT_CAPACITY].as_ref())
    }

    /// A readable dump, oldest first, times relative to the newest entry. Allocates: fault path.
    pub fn dump(&self) -> String {
        let newest_ns = self.iter().last().map_or(0, |e| e.received_ns);
        let mut out = String::from("recent states (oldest first):\n");
        for e in self.iter() {
            let age_ms = (newest_ns - e.received_ns.min(newest_ns)) as f64 * 1e-6;
            let _ = writeln!(
                out,
                "  -{age_ms:8.3} ms  seq {:>10}  {:?}/{:?}  reply {:?}  q_rad {:.4?}",
                e.seq, e.state, e.quality, e.reply, e.q_rad
            );
        }
        out
    }
}
