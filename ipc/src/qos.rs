//! Quality of service of each channel: one table, so that every process opens a service with
//! the settings it was created with.

use shm_types::Channel;

/// Settings of one publish-subscribe service.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PubSubQos {
    /// Samples a subscriber buffers; with safe overflow, a full buffer drops its oldest sample.
    pub subscriber_buffer: usize,
    /// Samples a late subscriber receives on connection.
    pub history: usize,
    /// Publishers allowed.
    pub max_publishers: usize,
    /// Subscribers allowed.
    pub max_subscribers: usize,
}

/// The settings of `channel`.
pub const fn pub_sub(channel: Channel) -> PubSubQos {
    let (subscriber_buffer, history) = match channel {
        // rt-loop needs the newest state; a short buffer lets it notice skipped states.
        Channel::JointState | Channel::JointCommand => (4, 0),
        // The estimator processes every record it can and the newest when it falls behind.
        Channel::StepRecord => (16, 0),
        // Latest-value channels: a late joiner gets the current value.
        Channel::Belief | Channel::ControllerChoice | Channel::Health(_) => (2, 1),
        Channel::GroundTruth => (16, 0),
        Channel::SimControl => (4, 0),
        // Events are not publish-subscribe services; these values are never used.
        Channel::JointStateReady | Channel::JointCommandReady => (1, 0),
    };
    PubSubQos {
        subscriber_buffer,
        history,
        max_publishers: 2,
        max_subscribers: 8,
    }
}
