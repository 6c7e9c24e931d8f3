//! The flight recorder: the last [`RECORDER_CYCLES`] cycles, preallocated, overwritten in place.
//!
//! On a fault the RT thread copies the ring into a [`DumpSlot`] (a memcpy, no allocation, no
//! lock) and a writer thread outside the cycle turns it into a file.

use std::cell::UnsafeCell;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};

use model::JointVector;
use nalgebra::Vector6;

use crate::setpoint::Reference;
use crate::tick::{Active, Fallback};

/// Cycles the recorder keeps: two seconds at 200 Hz.
pub const RECORDER_CYCLES: usize = 400;

/// One cycle, as recorded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CycleRecord {
    /// Sequence number of the state.
    pub state_seq: u64,
    /// Its stamp (ns).
    pub stamp_ns: u64,
    /// The controller that produced the set-point.
    pub active: Active,
    /// Why a safe controller was active, if it was.
    pub fallback: Option<Fallback>,
    /// Measured joint positions.
    pub q_measured: JointVector,
    /// The reference sent.
    pub reference: Reference,
    /// The Cartesian error e (zero under a safe controller).
    pub task_error: Vector6<f64>,
    /// QP solve time (ns).
    pub qp_ns: u64,
    /// Cycle compute time, state received to command ready (ns).
    pub compute_ns: u64,
}

impl CycleRecord {
    fn empty() -> Self {
        Self {
            state_seq: 0,
            stamp_ns: 0,
            active: Active::Hold,
            fallback: None,
            q_measured: JointVector::zeros(),
            reference: Reference::at_rest(&JointVector::zeros()),
            task_error: Vector6::zeros(),
            qp_ns: 0,
            compute_ns: 0,
        }
    }
}

/// The ring of the last cycles.
pub struct FlightRecorder {
    records: Box<[CycleRecord; RECORDER_CYCLES]>,
    next: usize,
    len: usize,
}

impl Default for FlightRecorder {
    fn default() -> Self {
        Self::new()
    }
}

impl FlightRecorder {
    /// An empty recorder (allocates its ring once).
    pub fn new() -> Self {
        Self {
            records: Box::new([CycleRecord::empty(); RECORDER_CYCLES]),
            next: 0,
            len: 0,
        }
    }

    /// Records a cycle, overwriting the oldest.
    pub fn push(&mut self, record: CycleRecord) {
        self.records[self.next] = record;
        self.next = (self.next + 1) % RECORDER_CYCLES;
        self.len = (self.len + 1).min(RECORDER_CYCLES);
    }

    /// The newest record, to complete with timings measured after the command went out.
    pub fn last_mut(&mut self) -> Option<&mut CycleRecord> {
        if self.len == 0 {
            return None;
        }
        Some(&mut self.records[(self.next + RECORDER_CYCLES - 1) % RECORDER_CYCLES])
    }

    /// Number of records held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing was recorded yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Copies the records, oldest first, into `out`; returns how many.
    pub fn copy_ordered(&self, out: &mut [CycleRecord; RECORDER_CYCLES]) -> usize {
        let start = (self.next + RECORDER_CYCLES - self.len) % RECORDER_CYCLES;
        for (i, slot) in out.iter_mut().take(self.len).enumerate() {
            *slot = self.records[(start + i) % RECORDER_CYCLES];
        }
        self.len
    }
}

const IDLE: u8 = 0;
const FILLING: u8 = 1;
const READY: u8 = 2;

/// A one-deep mailbox from the RT thread to the dump writer.
pub struct DumpSlot {
    state: AtomicU8,
    contents: UnsafeCell<DumpContents>,
}

struct DumpContents {
    records: Box<[CycleRecord; RECORDER_CYCLES]>,
    len: usize,
    reason: Option<Fallback>,
}

// SAFETY: `contents` is written only by the thread that moved `state` from IDLE to FILLING and
// read only by the thread that observed READY; the acquire/release pairs on `state` order those
// accesses, so no two threads ever touch `contents` at once.
unsafe impl Sync for DumpSlot {}

impl DumpSlot {
    /// An empty slot (allocates its buffer once).
    pub fn new() -> Arc<Self> {
        Arc::new(Self {
            state: AtomicU8::new(IDLE),
            contents: UnsafeCell::new(DumpContents {
                records: Box::new([CycleRecord::empty(); RECORDER_CYCLES]),
                len: 0,
                reason: None,
            }),
        })
    }

    /// RT side: hands the recorder over if the writer is idle. Returns whether it did.
    pub fn offer(&self, recorder: &FlightRecorder, reason: Option<Fallback>) -> bool {
        if self
            .state
            .compare_exchange(IDLE, FILLING, Ordering::Acquire, Ordering::Relaxed)
            .is_err()
        {
            return false;
        }
        // SAFETY: this thread owns `contents` between the IDLE→FILLING exchange and the
        // release store of READY (see the `Sync` impl).
        let contents = unsafe { &mut *self.contents.get() };
        contents.len = recorder.copy_ordered(&mut contents.records);
        contents.reason = reason;
        self.state.store(READY, Ordering::Release);
        true
    }

    /// Writer side: takes a ready dump, if any.
    pub fn take(&self) -> Option<(Vec<CycleRecord>, Option<Fallback>)> {
        if self.state.load(Ordering::Acquire) != READY {
            return None;
        }
        // SAFETY: READY was observed with acquire ordering and only this writer moves the slot
        // out of READY, so the RT thread does not touch `contents` until the IDLE store below.
        let contents = unsafe { &*self.contents.get() };
        let records = contents.records[..contents.len].to_vec();
        let reason = contents.reason;
        self.state.store(IDLE, Ordering::Release);
        Some((records, reason))
    }
}

/// Writes a dump as CSV, one cycle per line; returns the file written.
pub fn write_dump(
    dir: &Path,
    records: &[CycleRecord],
    reason: Option<Fallback>,
) -> std::io::Result<PathBuf> {
    let seq = records.last().map_or(0, |r| r.state_seq);
    let path = dir.join(format!("rt-loop-fault-{seq}.csv"));
    let mut out = std::io::BufWriter::new(std::fs::File::create(&path)?);
    writeln!(
        out,
        "# rt-loop flight recorder, fault: {reason:?}, {} cycles",
        records.len()
    )?;
    writeln!(
        out,
        "state_seq,stamp_ns,active,fallback,qp_ns,compute_ns,q_measured,q_d,qd_d,qdd_d,task_error"
    )?;
    let joined = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.6}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    for r in records {
        writeln!(
            out,
            "{},{},{:?},{:?},{},{},{},{},{},{},{}",
            r.state_seq,
            r.stamp_ns,
            r.active,
            r.fallback,
            r.qp_ns,
            r.compute_ns,
            joined(r.q_measured.as_slice()),
            joined(r.reference.q_rad.as_slice()),
            joined(r.reference.qd_rad_s.as_slice()),
            joined(r.reference.qdd_rad_s2.as_slice()),
            joined(r.task_error.as_slice()),
        )?;
    }
    out.flush()?;
    Ok(path)
}
