//! A particle: one hypothesis of the world's state.

use sim::WorldState;

/// One hypothesis: the world's compact state and its weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle {
    /// Arm joints, object pose and twist, the object's OU wrench.
    pub state: WorldState,
    /// Log of the (unnormalised) weight.
    pub log_weight: f64,
    /// The arm is the shared free-space arm: no contact has deflected it since it last was.
    pub shared_arm: bool,
    /// Consecutive steps the object has moved slower than the rest speeds.
    pub rest_steps: u32,
    /// A copy made by resampling whose object has not been roughened yet: it is once its arm
    /// is free and its object at rest.
    pub awaits_roughening: bool,
    /// Consecutive steps its arm has been its own (deflected by a contact and not yet back on
    /// the shared arm), a re-anchoring after lost records not counting as a break; 0 once a
    /// step finds it free.
    pub own_arm_steps: u32,
}

impl Particle {
    /// A particle of `state` with log-weight 0, its arm shared.
    pub fn new(state: WorldState) -> Self {
        Self {
            state,
            log_weight: 0.0,
            shared_arm: true,
            rest_steps: 0,
            awaits_roughening: false,
            own_arm_steps: 0,
        }
    }
}
