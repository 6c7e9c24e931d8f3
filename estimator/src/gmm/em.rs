//! EM for the diagonal QGMM, seeded by k-medoids.

use nalgebra::Vector3;

use super::kmedoids::KMedoids;
use super::quaternion::riemannian_mean_and_variance;
use super::{Component, Gmm, Linear, Prepared, Sample, VARIANCE_FLOOR, log_sum_exp};

/// Settings of a fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmSettings {
    /// Components N_G.
    pub components: usize,
    /// Iteration limit.
    pub max_iterations: usize,
    /// Stop when the average log-likelihood improves by less than this.
    pub tolerance: f64,
}

impl Default for EmSettings {
    fn default() -> Self {
        Self {
            components: 2,
            max_iterations: 25,
            tolerance: 1e-6,
        }
    }
}

/// A reusable fitter: its buffers persist between fits.
#[derive(Default)]
pub struct EmFitter {
    kmedoids: KMedoids,
    responsibilities: Vec<f64>,
}

impl EmFitter {
    /// Fits a mixture of `settings.components` Gaussians to `samples`, whose linear part has
    /// `n_linear` dimensions. `samples` must not be empty.
    pub fn fit(&mut self, samples: &[Sample], n_linear: usize, settings: &EmSettings) -> Gmm {
        let k = settings.components.min(samples.len()).max(1);
        let (medoids, assignment) = self.kmedoids.fit(samples, n_linear, k);
        self.responsibilities.clear();
        self.responsibilities.resize(samples.len() * k, 0.0);
        for (i, slot) in assignment.iter().enumerate() {
            self.responsibilities[i * k + slot] = 1.0;
        }
        let seeds: Vec<_> = medoids.iter().map(|&m| samples[m].orientation).collect();
        let components: Vec<Component> = (0..k)
            .map(|j| {
                m_step(
                    samples,
                    n_linear,
                    &self.responsibilities,
                    k,
                    j,
                    &seeds[j],
                    true,
                )
            })
            .collect();
        self.iterate(samples, n_linear, settings, components)
    }

    /// Refines `start` by EM on `samples`: the previous step's mixture is a good start when the
    /// particles moved little.
    pub fn refine(&mut self, samples: &[Sample], start: &Gmm, settings: &EmSettings) -> Gmm {
        let k = start.components.len();
        self.responsibilities.clear();
        self.responsibilities.resize(samples.len() * k, 0.0);
        self.iterate(samples, start.n_linear, settings, start.components.clone())
    }

    fn iterate(
        &mut self,
        samples: &[Sample],
        n_linear: usize,
        settings: &EmSettings,
        mut components: Vec<Component>,
    ) -> Gmm {
        let k = components.len();
        let mut previous = f64::NEG_INFINITY;
        let mut iterations = 0;
        let mut log_likelihood = previous;
        while iterations < settings.max_iterations {
            iterations += 1;
            log_likelihood = self.e_step(samples, n_linear, &components);
            for (j, c) in components.iter_mut().enumerate() {
                let start = c.mean_orientation;
                *c = m_step(
                    samples,
                    n_linear,
                    &self.responsibilities,
                    k,
                    j,
                    &start,
                    false,
                );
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

    /// Responsibilities of every component for every sample; returns the weighted average
    /// log-likelihood.
    fn e_step(&mut self, samples: &[Sample], n_linear: usize, components: &[Component]) -> f64 {
        let k = components.len();
        let prepared: Vec<(f64, Prepared)> = components
            .iter()
            .map(|c| (c.heft.ln(), Prepared::of(c, n_linear)))
            .collect();
        let (mut total, mut weight_sum) = (0.0, 0.0);
        for (i, sample) in samples.iter().enumerate() {
            let row = &mut self.responsibilities[i * k..(i + 1) * k];
            for (r, (log_heft, c)) in row.iter_mut().zip(&prepared) {
                *r = if log_heft.is_finite() {
                    log_heft + c.log_density(sample)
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
}

/// The component `j` that maximises the expected log-likelihood under `responsibilities`. Its
/// mean orientation is searched from the chordal mean (`from_chordal`, for the first step from
/// hard assignments) or from `orientation_start` (the previous iteration's mean, which is close).
fn m_step(
    samples: &[Sample],
    n_linear: usize,
    responsibilities: &[f64],
    k: usize,
    j: usize,
    orientation_start: &nalgebra::UnitQuaternion<f64>,
    from_chordal: bool,
) -> Component {
    let weight = |i: usize| samples[i].weight * responsibilities[i * k + j];
    let total_weight: f64 = samples
        .iter()
        .map(|s| s.weight)
        .sum::<f64>()
        .max(f64::MIN_POSITIVE);
    let mass: f64 = (0..samples.len()).map(weight).sum();
    if mass <= f64::MIN_POSITIVE {
        return Component {
            heft: 0.0,
            mean_linear: Linear::zeros(),
            var_linear: Linear::repeat(1.0),
            mean_orientation: *orientation_start,
            var_orientation: Vector3::repeat(1.0),
        };
    }
    let mut mean_linear = Linear::zeros();
    for (i, s) in samples.iter().enumerate() {
        mean_linear += s.linear * weight(i);
    }
    mean_linear /= mass;
    let rotations = samples
        .iter()
        .enumerate()
        .map(|(i, s)| (s.orientation, weight(i)));
    let (mean_orientation, mut var_orientation) =
        riemannian_mean_and_variance(rotations, orientation_start, from_chordal);
    let mut var_linear = Linear::zeros();
    for (i, s) in samples.iter().enumerate() {
        let diff = s.linear - mean_linear;
        var_linear += diff.component_mul(&diff) * weight(i);
    }
    var_linear /= mass;
    for d in 0..var_linear.len() {
        var_linear[d] = if d < n_linear {
            var_linear[d] + VARIANCE_FLOOR
        } else {
            1.0
        };
    }
    var_orientation.apply(|v| *v += VARIANCE_FLOOR);
    Component {
        heft: mass / total_weight,
        mean_linear,
        var_linear,
        mean_orientation,
        var_orientation,
    }
}
