//! EM for the diagonal QGMM, seeded by k-medoids.
//!
//! The E-step expresses every sample's orientation in every component's tangent space; the
//! M-step reuses those tangents for the component's new mean orientation (one fixed-point step
//! of the Riemannian mean from the current one: a generalised M-step, which still raises the
//! likelihood, and at EM's convergence the mean is a fixed point too) and for its variance.

use nalgebra::{UnitQuaternion, Vector3};

use super::kmedoids::KMedoids;
use super::quaternion::{from_tangent, riemannian_mean_and_variance, tangent};
use super::{Component, Gmm, Linear, Prepared, Sample, VARIANCE_FLOOR, log_sum_exp};

/// Settings of a fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmSettings {
    /// Components N_G.
    pub components: usize,
    /// Iteration limit.
    pub max_iterations: usize,
    /// Stop when the average log-likelihood improves by less than this (nat per sample).
    /// 10⁻⁴ (scikit-learn uses 10⁻³): on the benchmark's particle sets it stops after 7.6
    /// iterations on average instead of 13.3 at 10⁻⁶, and the fits are as close to the fully
    /// converged ones in the worst case (that worst case is set by `max_iterations`).
    pub tolerance: f64,
}

impl Default for EmSettings {
    fn default() -> Self {
        Self {
            components: 2,
            max_iterations: 25,
            tolerance: 1e-4,
        }
    }
}

/// A reusable fitter: its buffers persist between fits.
#[derive(Default)]
pub struct EmFitter {
    kmedoids: KMedoids,
    /// r_ij, row-major (sample i, component j).
    responsibilities: Vec<f64>,
    /// Sample i's orientation in component j's tangent space, row-major.
    tangents: Vec<Vector3<f64>>,
    /// w_i r_ij of the component being updated.
    weights: Vec<f64>,
}

impl EmFitter {
    /// Fits a mixture of `settings.components` Gaussians to `samples`, whose linear part has
    /// `n_linear` dimensions, seeded by k-medoids. `samples` must not be empty.
    pub fn fit(&mut self, samples: &[Sample], n_linear: usize, settings: &EmSettings) -> Gmm {
        let k = settings.components.min(samples.len()).max(1);
        let (medoids, assignment) = self.kmedoids.fit(samples, n_linear, k);
        self.resize(samples.len(), k);
        self.responsibilities.fill(0.0);
        for (i, slot) in assignment.iter().enumerate() {
            self.responsibilities[i * k + slot] = 1.0;
        }
        let components: Vec<Component> = (0..k)
            .map(|j| self.seed_component(samples, n_linear, k, j, &samples[medoids[j]].orientation))
            .collect();
        self.iterate(samples, n_linear, settings, components)
    }

    /// Refines `start` by EM on `samples`: the previous step's mixture is a good start when the
    /// particles moved little.
    pub fn refine(&mut self, samples: &[Sample], start: &Gmm, settings: &EmSettings) -> Gmm {
        self.resize(samples.len(), start.components.len());
        self.iterate(samples, start.n_linear, settings, start.components.clone())
    }

    fn resize(&mut self, n: usize, k: usize) {
        self.responsibilities.resize(n * k, 0.0);
        self.tangents.resize(n * k, Vector3::zeros());
    }

    fn iterate(
        &mut self,
        samples: &[Sample],
        n_linear: usize,
        settings: &EmSettings,
        mut components: Vec<Component>,
    ) -> Gmm {
        let mut previous = f64::NEG_INFINITY;
        let mut iterations = 0;
        let mut log_likelihood = previous;
        let k = components.len();
        while iterations < settings.max_iterations {
            iterations += 1;
            log_likelihood = self.e_step(samples, n_linear, &components);
            for (j, c) in components.iter_mut().enumerate() {
                *c = self.m_step(samples, n_linear, k, j, c);
            }
            if (log_likelihood - previous).abs() < settings.tolerance {
                break;
            }
            previous = log_likelihood;
        }
        Gmm {
            n_linear,
            components,
            log_likelihood,
            iterations,
        }
    }

    /// Responsibilities and tangents of every component for every sample; returns the weighted
    /// average log-likelihood.
    fn e_step(&mut self, samples: &[Sample], n_linear: usize, components: &[Component]) -> f64 {
        let k = components.len();
        let prepared: Vec<(f64, Prepared)> = components
            .iter()
            .map(|c| (c.heft.ln(), Prepared::of(c, n_linear)))
            .collect();
        let (mut total, mut weight_sum) = (0.0, 0.0);
        for (i, sample) in samples.iter().enumerate() {
            let row = &mut self.responsibilities[i * k..(i + 1) * k];
            let tangents = &mut self.tangents[i * k..(i + 1) * k];
            for ((r, v), (log_heft, c)) in row.iter_mut().zip(tangents.iter_mut()).zip(&prepared) {
                *v = tangent(&sample.orientation, &c.mean_orientation());
                *r = if log_heft.is_finite() {
                    log_heft + c.log_density_at(sample, v)
                } else {
                    f64::NEG_INFINITY
                };
            }
            let norm = log_sum_exp(row.iter().copied());
            for r in row.iter_mut() {
                *r = (*r - norm).exp();
            }
            total += sample.weight * norm;
            weight_sum += sample.weight;
        }
        total / weight_sum.max(f64::MIN_POSITIVE)
    }

    /// The weights w_i r_ij of component `j` into `self.weights`; returns their sum.
    fn component_weights(&mut self, samples: &[Sample], k: usize, j: usize) -> f64 {
        self.weights.clear();
        self.weights.extend(
            samples
                .iter()
                .enumerate()
                .map(|(i, s)| s.weight * self.responsibilities[i * k + j]),
        );
        self.weights.iter().sum()
    }

    /// Component `j` from hard assignments: its Riemannian mean iterated to convergence from
    /// the chordal mean (seeded at the medoid's orientation).
    fn seed_component(
        &mut self,
        samples: &[Sample],
        n_linear: usize,
        k: usize,
        j: usize,
        seed: &UnitQuaternion<f64>,
    ) -> Component {
        let mass = self.component_weights(samples, k, j);
        let weights = &self.weights;
        let rotations = samples
            .iter()
            .zip(weights)
            .map(|(s, w)| (s.orientation, *w));
        let (mean, var) = riemannian_mean_and_variance(rotations, seed, true);
        linear_moments(
            samples,
            weights,
            n_linear,
            mass,
            total_weight(samples),
            mean,
            var,
        )
    }

    /// Component `j` that raises the expected log-likelihood under the responsibilities, its
    /// orientation moved one fixed-point step along the E-step's tangents.
    fn m_step(
        &mut self,
        samples: &[Sample],
        n_linear: usize,
        k: usize,
        j: usize,
        current: &Component,
    ) -> Component {
        let mass = self.component_weights(samples, k, j);
        if mass <= f64::MIN_POSITIVE {
            return empty_component(current.mean_orientation);
        }
        let (mut sum, mut squares) = (Vector3::zeros(), Vector3::zeros());
        for (i, w) in self.weights.iter().enumerate() {
            let v = self.tangents[i * k + j];
            sum += v * *w;
            squares += v.component_mul(&v) * *w;
        }
        let step = sum / mass;
        let variance = (squares / mass - step.component_mul(&step)).map(|v| v.max(0.0));
        let mean = from_tangent(&step, &current.mean_orientation);
        linear_moments(
            samples,
            &self.weights,
            n_linear,
            mass,
            total_weight(samples),
            mean,
            variance,
        )
    }
}

fn total_weight(samples: &[Sample]) -> f64 {
    samples
        .iter()
        .map(|s| s.weight)
        .sum::<f64>()
        .max(f64::MIN_POSITIVE)
}

fn empty_component(orientation: UnitQuaternion<f64>) -> Component {
    Component {
        heft: 0.0,
        mean_linear: Linear::zeros(),
        var_linear: Linear::repeat(1.0),
        mean_orientation: orientation,
        var_orientation: Vector3::repeat(1.0),
    }
}

/// The component with the given orientation moments and the weighted linear moments.
fn linear_moments(
    samples: &[Sample],
    weights: &[f64],
    n_linear: usize,
    mass: f64,
    total: f64,
    mean_orientation: UnitQuaternion<f64>,
    var_orientation: Vector3<f64>,
) -> Component {
    if mass <= f64::MIN_POSITIVE {
        return empty_component(mean_orientation);
    }
    let mut mean_linear = Linear::zeros();
    for (s, w) in samples.iter().zip(weights) {
        mean_linear += s.linear * *w;
    }
    mean_linear /= mass;
    let mut var_linear = Linear::zeros();
    for (s, w) in samples.iter().zip(weights) {
        let diff = s.linear - mean_linear;
        var_linear += diff.component_mul(&diff) * *w;
    }
    var_linear /= mass;
    for d in 0..var_linear.len() {
        var_linear[d] = if d < n_linear {
            var_linear[d] + VARIANCE_FLOOR
        } else {
            1.0
        };
    }
    Component {
        heft: mass / total,
        mean_linear,
        var_linear,
        mean_orientation,
        var_orientation: var_orientation.map(|v| v + VARIANCE_FLOOR),
    }
}
