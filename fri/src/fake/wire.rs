//! The fake controller's side of the wire: its log of sent messages (to check what each reply
//! answers) and its outbox, which injects the configured faults.

use std::net::{SocketAddr, UdpSocket};

use ipc::clock::monotonic_ns;

use super::config::Faults;
use super::report::FakeReport;
use crate::messages::{FRI_JOINTS, SessionState};
use crate::wire::framing::{FRAME_OVERHEAD_BYTES, Framing};

/// What the controller sent with one sequence counter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sent {
    /// Counter.
    pub seq: u32,
    /// Session state.
    pub state: SessionState,
    /// `commandedJointPosition` (1.x), which a monitoring reply may echo.
    pub commanded: Option<[f64; FRI_JOINTS]>,
    /// The ipo position.
    pub ipo: [f64; FRI_JOINTS],
}

const SENT_LOG: usize = 256;

/// The last [`SENT_LOG`] messages.
pub struct SentLog {
    entries: Vec<Option<Sent>>,
}

impl Default for SentLog {
    fn default() -> Self {
        Self {
            entries: vec![None; SENT_LOG],
        }
    }
}

impl SentLog {
    /// Records a message.
    pub fn push(
        &mut self,
        seq: u32,
        state: SessionState,
        commanded: Option<[f64; FRI_JOINTS]>,
        ipo: [f64; FRI_JOINTS],
    ) {
        self.entries[seq as usize % SENT_LOG] = Some(Sent {
            seq,
            state,
            commanded,
            ipo,
        });
    }

    /// The message with counter `seq`, if it is recent.
    pub fn find(&self, seq: u32) -> Option<Sent> {
        self.entries[seq as usize % SENT_LOG].filter(|s| s.seq == seq)
    }
}

/// Datagrams on their way out, with the faults applied.
pub struct Outbox {
    framing: Framing,
    delayed: Vec<(u64, Vec<u8>)>,
    held_for_reorder: Option<Vec<u8>>,
}

/// Whether message `index` (from 1) is an `every`-th one.
fn every(index: u64, n: Option<u64>) -> bool {
    n.is_some_and(|n| n > 0 && index.is_multiple_of(n))
}

impl Outbox {
    /// An empty outbox.
    pub fn new(framing: Framing) -> Self {
        Self {
            framing,
            delayed: Vec::new(),
            held_for_reorder: None,
        }
    }

    /// Frames `payload` and sends it, or drops, corrupts, cuts, duplicates, reorders or delays
    /// it as `faults` say for message `index`.
    pub fn send(
        &mut self,
        payload: &[u8],
        index: u64,
        faults: &Faults,
        report: &mut FakeReport,
        socket: &UdpSocket,
        to: SocketAddr,
    ) -> std::io::Result<()> {
        let in_burst = faults
            .drop_burst
            .is_some_and(|(at, len)| (at..at + len).contains(&index));
        if in_burst || every(index, faults.drop_every) {
            report.dropped += 1;
            return Ok(());
        }
        let mut datagram = self.frame(payload);
        if every(index, faults.corrupt_every) {
            let middle = datagram.len() / 2;
            datagram[middle] ^= 0xA5;
            report.corrupted += 1;
        }
        if every(index, faults.truncate_every) {
            datagram.truncate(datagram.len() * 2 / 3);
            report.truncated += 1;
        }
        if let Some((n, ms)) = faults.delay_every
            && every(index, Some(n))
        {
            report.delayed += 1;
            self.delayed
                .push((monotonic_ns() + ms * 1_000_000, datagram));
            return Ok(());
        }
        if every(index, faults.reorder_every) && self.held_for_reorder.is_none() {
            report.reordered += 1;
            self.held_for_reorder = Some(datagram);
            return Ok(());
        }
        socket.send_to(&datagram, to)?;
        if every(index, faults.duplicate_every) {
            report.duplicated += 1;
            socket.send_to(&datagram, to)?;
        }
        if let Some(held) = self.held_for_reorder.take() {
            socket.send_to(&held, to)?;
        }
        Ok(())
    }

    fn frame(&self, payload: &[u8]) -> Vec<u8> {
        let mut datagram = vec![0u8; payload.len() + FRAME_OVERHEAD_BYTES];
        let offset = self.framing.payload_offset();
        datagram[offset..offset + payload.len()].copy_from_slice(payload);
        let len = self
            .framing
            .finish(&mut datagram, payload.len())
            .expect("the buffer has room for the frame");
        datagram.truncate(len);
        datagram
    }

    /// Sends the delayed datagrams that are due.
    pub fn release_due(&mut self, socket: &UdpSocket, to: SocketAddr) -> std::io::Result<()> {
        let now = monotonic_ns();
        while let Some(i) = self.delayed.iter().position(|(due, _)| *due <= now) {
            let (_, datagram) = self.delayed.remove(i);
            socket.send_to(&datagram, to)?;
        }
        Ok(())
    }

    /// Nanoseconds until the next delayed datagram is due (`u64::MAX` when none).
    pub fn next_due_in_ns(&self, now_ns: u64) -> u64 {
        self.delayed
            .iter()
            .map(|(due, _)| due.saturating_sub(now_ns))
            .min()
            .unwrap_or(u64::MAX)
    }

    /// Sends everything still held.
    pub fn flush_all(&mut self, socket: &UdpSocket, to: SocketAddr) -> std::io::Result<()> {
        for (_, datagram) in self.delayed.drain(..) {
            socket.send_to(&datagram, to)?;
        }
        if let Some(held) = self.held_for_reorder.take() {
            socket.send_to(&held, to)?;
        }
        Ok(())
    }
}
