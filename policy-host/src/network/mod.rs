//! The paper's Q-network (V-A): Dense(64), four residual blocks of two Dense(64) layers with
//! ELU, and a dueling head. Our own implementation in f32, for training; the deployed policy
//! runs the same network exported to ONNX under tract ([`crate::onnx`], [`crate::policy`]).
//!
//! ```text
//! h₀ = elu(W₀ x + b₀)
//! hₖ = elu(hₖ₋₁ + W₂ₖ elu(W₁ₖ hₖ₋₁ + b₁ₖ) + b₂ₖ)      k = 1..4
//! V = W_v h₄ + b_v,   A = W_a h₄ + b_a,   Q = V + A − mean(A)
//! ```
//!
//! Activations are column-major matrices with one column per sample, so a batch is one matrix
//! product per layer.

use nalgebra::{DMatrix, DVector};
use rand::{Rng, RngExt};

mod adam;
mod tape;

pub use adam::{Adam, AdamSettings};
pub use tape::{Gradients, Tape};

/// The shape of a network.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Architecture {
    /// Input features.
    pub inputs: usize,
    /// Width of every hidden layer (64 in the paper).
    pub hidden: usize,
    /// Residual blocks (4 in the paper).
    pub blocks: usize,
    /// Actions: one Q-value each.
    pub actions: usize,
}

impl Architecture {
    /// The paper's network for `inputs` features and `actions` controllers.
    pub fn paper(inputs: usize, actions: usize) -> Self {
        Self {
            inputs,
            hidden: 64,
            blocks: 4,
            actions,
        }
    }
}

/// A fully connected layer y = W x + b.
#[derive(Clone, Debug, PartialEq)]
pub struct Dense {
    /// Weights, outputs × inputs.
    pub w: DMatrix<f32>,
    /// Biases.
    pub b: DVector<f32>,
}

impl Dense {
    /// Glorot-uniform weights (Keras's default) and zero biases.
    fn glorot(outputs: usize, inputs: usize, rng: &mut impl Rng) -> Self {
        let limit = (6.0 / (inputs + outputs) as f32).sqrt();
        Self {
            w: DMatrix::from_fn(outputs, inputs, |_, _| rng.random_range(-limit..limit)),
            b: DVector::zeros(outputs),
        }
    }

    fn zeros_like(&self) -> Self {
        Self {
            w: DMatrix::zeros(self.w.nrows(), self.w.ncols()),
            b: DVector::zeros(self.b.len()),
        }
    }

    /// W x + b for every column of `x`.
    pub fn apply(&self, x: &DMatrix<f32>) -> DMatrix<f32> {
        let mut y = &self.w * x;
        for mut column in y.column_iter_mut() {
            column += &self.b;
        }
        y
    }
}

/// One residual block: two dense layers.
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    /// The first layer, followed by ELU.
    pub first: Dense,
    /// The second layer, added to the block's input before ELU.
    pub second: Dense,
}

/// The Q-network's parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct QNetwork {
    /// Its shape.
    pub architecture: Architecture,
    /// Input layer.
    pub input: Dense,
    /// Residual blocks.
    pub blocks: Vec<Block>,
    /// State-value head V (one output).
    pub value: Dense,
    /// Advantage head A (one output per action).
    pub advantage: Dense,
}

/// ELU with α = 1.
pub fn elu(x: f32) -> f32 {
    if x > 0.0 { x } else { x.exp_m1() }
}

/// Its derivative, from the input and the output.
fn elu_slope(x: f32, y: f32) -> f32 {
    if x > 0.0 { 1.0 } else { y + 1.0 }
}

impl QNetwork {
    /// A freshly initialised network.
    pub fn new(architecture: Architecture, rng: &mut impl Rng) -> Self {
        let h = architecture.hidden;
        let blocks = (0..architecture.blocks)
            .map(|_| Block {
                first: Dense::glorot(h, h, rng),
                second: Dense::glorot(h, h, rng),
            })
            .collect();
        Self {
            architecture,
            input: Dense::glorot(h, architecture.inputs, rng),
            blocks,
            value: Dense::glorot(1, h, rng),
            advantage: Dense::glorot(architecture.actions, h, rng),
        }
    }

    /// A network of the same shape with every parameter zero (for gradients and moments).
    pub fn zeros_like(&self) -> Self {
        Self {
            architecture: self.architecture,
            input: self.input.zeros_like(),
            blocks: self
                .blocks
                .iter()
                .map(|b| Block {
                    first: b.first.zeros_like(),
                    second: b.second.zeros_like(),
                })
                .collect(),
            value: self.value.zeros_like(),
            advantage: self.advantage.zeros_like(),
        }
    }

    /// Q-values (actions × batch) of the feature columns `x` (inputs × batch).
    pub fn q_values(&self, x: &DMatrix<f32>) -> DMatrix<f32> {
        Tape::record(self, x).q
    }

    /// Q-values of one feature vector.
    pub fn q_values_one(&self, features: &[f32]) -> Vec<f32> {
        let x = DMatrix::from_column_slice(features.len(), 1, features);
        self.q_values(&x).as_slice().to_vec()
    }

    /// Every layer, in a fixed order.
    pub fn layers(&self) -> Vec<&Dense> {
        let mut layers = vec![&self.input];
        for b in &self.blocks {
            layers.push(&b.first);
            layers.push(&b.second);
        }
        layers.push(&self.value);
        layers.push(&self.advantage);
        layers
    }

    /// Every layer, mutably, in the order of [`Self::layers`].
    pub fn layers_mut(&mut self) -> Vec<&mut Dense> {
        let mut layers = vec![&mut self.input];
        for b in &mut self.blocks {
            layers.push(&mut b.first);
            layers.push(&mut b.second);
        }
        layers.push(&mut self.value);
        layers.push(&mut self.advantage);
        layers
    }

    /// Number of parameters.
    pub fn parameter_count(&self) -> usize {
        self.layers().iter().map(|l| l.w.len() + l.b.len()).sum()
    }

    /// Whether every parameter is finite.
    pub fn is_finite(&self) -> bool {
        self.layers()
            .iter()
            .all(|l| l.w.iter().chain(l.b.iter()).all(|v| v.is_finite()))
    }

    /// Sets every parameter to `(1 − rate) · own + rate · other` (rate 1 copies `other`).
    pub fn blend_from(&mut self, other: &QNetwork, rate: f32) {
        for (mine, theirs) in self.layers_mut().into_iter().zip(other.layers()) {
            mine.w.zip_apply(&theirs.w, |a, b| *a += rate * (b - *a));
            mine.b.zip_apply(&theirs.b, |a, b| *a += rate * (b - *a));
        }
    }
}
