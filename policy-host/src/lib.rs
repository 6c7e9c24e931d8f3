//! policy-host: the high-level controller of the paper (IV-C), a dueling double DQN that picks
//! the active motion controller at 2 Hz from the compressed belief; and the pipeline that
//! trains it from simulated rollouts.
//!
//! Deployment:
//! - [`features`]: the belief as the network's input, one layout for training and inference;
//! - [`policy`]: a deployed policy, run by tract and checked at load;
//! - [`process`]: the `proprio-policy-host` process over iceoryx2.
//!
//! Training and evaluation, all in lockstep simulation:
//! - [`episode`]: one episode of the whole system (simulator, rt-loop's cycle, estimator, a
//!   chooser) in one thread; [`rollout`]: many of them in parallel;
//! - [`network`]: the Q-network, its backpropagation and Adam; [`dqn`]: double Q-learning;
//! - [`dataset`]: rollouts on disk and their transitions; [`train`]: the two-step scheme;
//! - [`onnx`]: export of a trained network; [`eval`]: the paper's comparison tables;
//!   [`compare`]: two evaluations of the same seeds, episode by episode;
//! - [`plot`], [`progress`]: the training curve as PNG, progress on long runs;
//! - [`cli`]: the command lines of the binaries.

pub mod augment;
pub mod cli;
pub mod compare;
pub mod dataset;
pub mod dqn;
pub mod episode;
pub mod eval;
pub mod features;
pub mod network;
pub mod onnx;
pub mod plot;
pub mod policy;
pub mod process;
pub mod progress;
pub mod rollout;
pub mod trace_csv;
pub mod train;
