//! KUKA's Fast Robot Interface (FRI), written from the wire facts in
//! `../shared/reference/fri-protocol.md`; no KUKA SDK code.
//!
//! * [`wire`], [`messages`], [`decode`], [`encode`]: the project's own allocation-free codec:
//!   monitoring messages in, command messages out, both framings (≤ 2.5 bare, 2.7 length + CRC).
//! * [`schema`]: the same schema as prost messages, for the fake controller and as the reference
//!   the codec is tested against.
//! * [`session`]: the client's session state machine: which reply each state gets, the sequence
//!   counters, the receive multiplier, the loss and miss counters.
//! * [`limits`]: what the bridge lets through to the robot.
//! * [`bridge`]: the hardware process: FRI ↔ iceoryx2 (`proprio-fri-bridge`).
//! * [`fake`]: a fake KUKA controller over loopback UDP, moving a simulated robot
//!   (`proprio-fake-kuka`), with injected faults.

pub mod bridge;
pub mod decode;
pub mod encode;
pub mod fake;
pub mod limits;
pub mod messages;
pub mod schema;
pub mod session;
pub mod shape;
pub mod wire;
