//! policy-host: the high-level controller of the paper (IV-C), a dueling double DQN that picks
//! the active motion controller at 2 Hz from the compressed belief; and the pipeline that
//! trains it from simulated rollouts.
//!
//! - [`features`]: the belief as the network's input, one layout for training and inference;
//! - [`network`]: the Q-network, its backpropagation and Adam, for training;
//! - [`onnx`]: export of a trained network as ONNX;
//! - [`policy`]: a deployed policy, run by tract and checked at load.

pub mod episode;
pub mod features;
pub mod network;
pub mod onnx;
pub mod policy;
