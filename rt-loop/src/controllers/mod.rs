//! The motion controllers of the paper (IV-B, eqs. (6)–(7)) and the safe controllers.
//!
//! * [`cartesian`]: the goal-directed Cartesian controller's QP cost for one target.
//! * [`limits`]: the joint limit rows every controller obeys.
//! * [`grid`]: the N_C = n · N_G targets, placed relative to the belief's object modes.
//! * [`safe`]: hold and retract, analytic so that they work when the QP does not.

pub mod cartesian;
pub mod grid;
pub mod limits;
pub mod safe;
