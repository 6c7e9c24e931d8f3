//! Adam (Kingma and Ba 2015) with the paper's L2 kernel regularisation coupled into the
//! gradient: the loss gains λ Σ w² over every weight matrix (not the biases), as Keras's
//! `kernel_regularizer=l2(λ)` adds it, so each weight's gradient gains 2λw before the moments.

use super::{Dense, Gradients, QNetwork};

/// Adam's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdamSettings {
    /// Learning rate (the paper: 1e-4).
    pub learning_rate: f32,
    /// First-moment decay.
    pub beta1: f32,
    /// Second-moment decay.
    pub beta2: f32,
    /// Added to the root of the second moment.
    pub epsilon: f32,
    /// λ of the L2 kernel regularisation (the paper: 0.01).
    pub l2: f32,
}

impl Default for AdamSettings {
    fn default() -> Self {
        Self {
            learning_rate: 1e-4,
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-7,
            l2: 0.01,
        }
    }
}

/// Adam's state for one network.
pub struct Adam {
    settings: AdamSettings,
    first: QNetwork,
    second: QNetwork,
    steps: i32,
}

impl Adam {
    /// Zero moments for `net`.
    pub fn new(net: &QNetwork, settings: AdamSettings) -> Self {
        Self {
            settings,
            first: net.zeros_like(),
            second: net.zeros_like(),
            steps: 0,
        }
    }

    /// Steps taken.
    pub fn steps(&self) -> i32 {
        self.steps
    }

    /// One update of `net` along `grads` (of the loss without the L2 term).
    pub fn step(&mut self, net: &mut QNetwork, grads: &Gradients) {
        self.steps += 1;
        let s = self.settings;
        let t = self.steps;
        let rate = s.learning_rate * (1.0 - s.beta2.powi(t)).sqrt() / (1.0 - s.beta1.powi(t));
        let layers = net.layers_mut().into_iter().zip(grads.layers()).zip(
            self.first
                .layers_mut()
                .into_iter()
                .zip(self.second.layers_mut()),
        );
        for ((layer, grad), (m, v)) in layers {
            update(&s, rate, layer, grad, m, v);
        }
    }

    /// The L2 term λ Σ w² of `net`.
    pub fn l2_penalty(&self, net: &QNetwork) -> f32 {
        let squares: f32 = net.layers().iter().map(|l| l.w.norm_squared()).sum();
        self.settings.l2 * squares
    }
}

fn update(
    s: &AdamSettings,
    rate: f32,
    layer: &mut Dense,
    grad: &Dense,
    m: &mut Dense,
    v: &mut Dense,
) {
    let params = layer
        .w
        .iter_mut()
        .zip(grad.w.iter())
        .map(|(p, g)| (p, *g, true));
    let biases = layer
        .b
        .iter_mut()
        .zip(grad.b.iter())
        .map(|(p, g)| (p, *g, false));
    let moments =
        m.w.iter_mut()
            .chain(m.b.iter_mut())
            .zip(v.w.iter_mut().chain(v.b.iter_mut()));
    for ((p, g, kernel), (m, v)) in params.chain(biases).zip(moments) {
        let g = if kernel { g + 2.0 * s.l2 * *p } else { g };
        *m = s.beta1 * *m + (1.0 - s.beta1) * g;
        *v = s.beta2 * *v + (1.0 - s.beta2) * g * g;
        *p -= rate * *m / (v.sqrt() + s.epsilon);
    }
}
