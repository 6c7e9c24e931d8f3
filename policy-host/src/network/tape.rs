//! The forward pass with its intermediate values kept, and backpropagation through it.

use nalgebra::DMatrix;

use super::{Dense, QNetwork, elu, elu_slope};

/// One layer's input to the nonlinearity and its output.
struct Activation {
    pre: DMatrix<f32>,
    post: DMatrix<f32>,
}

impl Activation {
    fn of(pre: DMatrix<f32>) -> Self {
        let post = pre.map(elu);
        Self { pre, post }
    }

    /// The gradient at `pre` from the gradient at `post`.
    fn back(&self, d_post: &DMatrix<f32>) -> DMatrix<f32> {
        let mut d = d_post.clone();
        for ((d, x), y) in d.iter_mut().zip(self.pre.iter()).zip(self.post.iter()) {
            *d *= elu_slope(*x, *y);
        }
        d
    }
}

/// A residual block's activations: the inner layer's, and the block output's.
struct BlockTape {
    inner: Activation,
    out: Activation,
}

/// A forward pass over a batch, kept for backpropagation.
pub struct Tape {
    x: DMatrix<f32>,
    input: Activation,
    blocks: Vec<BlockTape>,
    /// Q-values, actions × batch.
    pub q: DMatrix<f32>,
}

/// Gradients of a loss with respect to every parameter, in the network's own shape.
pub type Gradients = QNetwork;

impl Tape {
    /// Runs `net` on the columns of `x`.
    pub fn record(net: &QNetwork, x: &DMatrix<f32>) -> Self {
        let input = Activation::of(net.input.apply(x));
        let mut blocks: Vec<BlockTape> = Vec::with_capacity(net.blocks.len());
        for block in &net.blocks {
            let h = blocks.last().map_or(&input.post, |b| &b.out.post);
            let inner = Activation::of(block.first.apply(h));
            let out = Activation::of(block.second.apply(&inner.post) + h);
            blocks.push(BlockTape { inner, out });
        }
        let h = blocks.last().map_or(&input.post, |b| &b.out.post);
        let value = net.value.apply(h);
        let mut q = net.advantage.apply(h);
        for (mut column, v) in q.column_iter_mut().zip(value.iter()) {
            let mean = column.mean();
            column.add_scalar_mut(v - mean);
        }
        Self {
            x: x.clone(),
            input,
            blocks,
            q,
        }
    }

    /// The gradients of a loss whose gradient with respect to the Q-values is `d_q`
    /// (actions × batch), added into `grads`.
    pub fn backward(&self, net: &QNetwork, d_q: &DMatrix<f32>, grads: &mut Gradients) {
        let h = self.blocks.last().map_or(&self.input.post, |b| &b.out.post);
        // Q = V + A − mean(A): dV = Σₐ dQ, dA = dQ − mean(dQ) per sample.
        let d_value = DMatrix::from_fn(1, d_q.ncols(), |_, j| d_q.column(j).sum());
        let mut d_advantage = d_q.clone();
        for mut column in d_advantage.column_iter_mut() {
            let mean = column.mean();
            column.add_scalar_mut(-mean);
        }
        let mut d_h = dense_back(&net.value, h, &d_value, &mut grads.value)
            + dense_back(&net.advantage, h, &d_advantage, &mut grads.advantage);
        for (k, block) in net.blocks.iter().enumerate().rev() {
            let tape = &self.blocks[k];
            let h_in = if k == 0 {
                &self.input.post
            } else {
                &self.blocks[k - 1].out.post
            };
            let d_sum = tape.out.back(&d_h);
            let grad = &mut grads.blocks[k];
            let d_inner = dense_back(&block.second, &tape.inner.post, &d_sum, &mut grad.second);
            let d_inner_pre = tape.inner.back(&d_inner);
            d_h = d_sum + dense_back(&block.first, h_in, &d_inner_pre, &mut grad.first);
        }
        let d_input_pre = self.input.back(&d_h);
        dense_back(&net.input, &self.x, &d_input_pre, &mut grads.input);
    }
}

/// Backpropagation through y = W x + b: adds dW = dy xᵀ and db = Σ dy into `grad`, returns
/// dx = Wᵀ dy.
fn dense_back(
    layer: &Dense,
    x: &DMatrix<f32>,
    d_y: &DMatrix<f32>,
    grad: &mut Dense,
) -> DMatrix<f32> {
    grad.w.gemm(1.0, d_y, &x.transpose(), 1.0);
    for column in d_y.column_iter() {
        grad.b += column;
    }
    layer.w.tr_mul(d_y)
}
