//! The Q-network's backpropagation against finite differences, and Adam on a problem with a
//! known answer.

use nalgebra::DMatrix;
use policy_host::network::{Adam, AdamSettings, Architecture, QNetwork, Tape};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn small() -> (QNetwork, DMatrix<f32>, DMatrix<f32>) {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let architecture = Architecture {
        inputs: 5,
        hidden: 8,
        blocks: 2,
        actions: 3,
    };
    let net = QNetwork::new(architecture, &mut rng);
    let x = DMatrix::from_fn(5, 4, |_, _| rng.random_range(-1.5f32..1.5));
    let weights = DMatrix::from_fn(3, 4, |_, _| rng.random_range(-1.0f32..1.0));
    (net, x, weights)
}

/// A loss with a known gradient in Q: L = Σ c ⊙ Q, so dL/dQ = c.
fn loss(net: &QNetwork, x: &DMatrix<f32>, c: &DMatrix<f32>) -> f64 {
    let q = net.q_values(x);
    q.iter()
        .zip(c.iter())
        .map(|(q, c)| (*q as f64) * (*c as f64))
        .sum()
}

#[test]
fn backpropagation_matches_finite_differences() {
    let (net, x, c) = small();
    let tape = Tape::record(&net, &x);
    let mut grads = net.zeros_like();
    tape.backward(&net, &c, &mut grads);
    let h = 1e-2f32;
    let mut worst = 0.0f64;
    let layer_count = net.layers().len();
    for layer in 0..layer_count {
        let n_params = net.layers()[layer].w.len() + net.layers()[layer].b.len();
        for p in 0..n_params {
            let nudge = |delta: f32| {
                let mut moved = net.clone();
                let l = &mut moved.layers_mut()[layer];
                let n_w = l.w.len();
                if p < n_w {
                    l.w[p] += delta
                } else {
                    l.b[p - n_w] += delta
                }
                loss(&moved, &x, &c)
            };
            let numeric = (nudge(h) - nudge(-h)) / (2.0 * h as f64);
            let l = &grads.layers()[layer];
            let n_w = l.w.len();
            let analytic = if p < n_w { l.w[p] } else { l.b[p - n_w] } as f64;
            let error = (numeric - analytic).abs() / (1.0 + numeric.abs());
            worst = worst.max(error);
            assert!(
                error < 2e-2,
                "layer {layer} parameter {p}: analytic {analytic}, numeric {numeric}"
            );
        }
    }
    println!("worst relative gradient error {worst:.2e}");
}

#[test]
fn the_dueling_head_centres_the_advantages() {
    let (net, x, _) = small();
    let q = net.q_values(&x);
    // Q − V = A − mean(A) sums to zero over the actions, so a loss on Σₐ Q sees only V.
    let tape = Tape::record(&net, &x);
    let mut ones = DMatrix::zeros(3, 4);
    ones.fill(1.0);
    let mut grads = net.zeros_like();
    tape.backward(&net, &ones, &mut grads);
    let advantage_grad: f32 = grads.advantage.w.iter().map(|g| g.abs()).sum();
    assert!(advantage_grad < 1e-5, "advantage gradient {advantage_grad}");
    assert!(q.iter().all(|v| v.is_finite()));
}

#[test]
fn adam_fits_a_constant_target() {
    // Drive every Q-value of every sample to −10: a loss ½ Σ (Q + 10)², no regularisation.
    let (mut net, x, _) = small();
    let settings = AdamSettings {
        learning_rate: 1e-2,
        l2: 0.0,
        ..AdamSettings::default()
    };
    let mut adam = Adam::new(&net, settings);
    let error = |net: &QNetwork| {
        let q = net.q_values(&x);
        q.iter().map(|q| (q + 10.0).abs()).fold(0.0f32, f32::max)
    };
    let before = error(&net);
    for _ in 0..2000 {
        let tape = Tape::record(&net, &x);
        let d_q = tape.q.map(|q| q + 10.0);
        let mut grads = net.zeros_like();
        tape.backward(&net, &d_q, &mut grads);
        adam.step(&mut net, &grads);
    }
    let after = error(&net);
    assert!(after < 0.05, "error {before} -> {after}");
    assert_eq!(adam.steps(), 2000);
}

#[test]
fn l2_regularisation_shrinks_unused_weights() {
    // With a zero loss gradient, only the L2 term acts: the weights shrink, the biases do not.
    let (mut net, _, _) = small();
    let settings = AdamSettings {
        learning_rate: 1e-3,
        l2: 0.01,
        ..AdamSettings::default()
    };
    let mut adam = Adam::new(&net, settings);
    let before = adam.l2_penalty(&net);
    let zero = net.zeros_like();
    net.value.b[0] = 0.5;
    for _ in 0..200 {
        adam.step(&mut net, &zero);
    }
    assert!(
        adam.l2_penalty(&net) < before,
        "penalty {before} -> {}",
        adam.l2_penalty(&net)
    );
    assert_eq!(net.value.b[0], 0.5);
}
