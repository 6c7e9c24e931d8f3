//! k-medoids to seed EM: exact PAM (BUILD, then SWAP until no swap lowers the cost, each swap
//! priced in O(N) from every sample's nearest and second-nearest medoid, as in FastPAM). The
//! paper uses CLARANS, a randomised search for the same objective. Exact PAM on all 300
//! particles costs about 1 ms here, more than the whole fit may; so above [`PAM_SAMPLES`]
//! samples it runs on a systematic, weight-proportional subsample of that size (CLARA, Kaufman
//! and Rousseeuw), and every sample then joins its nearest medoid.
//!
//! Distances are Euclidean after scaling each linear dimension by its standard deviation over
//! the samples, plus the chordal distance between orientations, 2 sin(θ/2) for a rotation θ
//! between them, scaled by its RMS spread; no dimension dominates by its units.

use super::{MAX_LINEAR, Sample};

/// Largest set PAM runs on exactly.
pub const PAM_SAMPLES: usize = 64;

/// Scratch space, reused between fits.
#[derive(Default)]
pub struct KMedoids {
    distances: Vec<f64>,
    nearest: Vec<(usize, f64)>,
    second: Vec<f64>,
    subset: Vec<Sample>,
    subset_index: Vec<usize>,
    n: usize,
}

impl KMedoids {
    /// The indices of `k` medoids of `samples`, and each sample's medoid (position in the
    /// returned list).
    pub fn fit(
        &mut self,
        samples: &[Sample],
        n_linear: usize,
        k: usize,
    ) -> (Vec<usize>, Vec<usize>) {
        let metric = Metric::of(samples, n_linear);
        self.choose_subset(samples);
        let subset = std::mem::take(&mut self.subset);
        self.n = subset.len();
        let k = k.min(self.n).max(1);
        self.fill_distances(&subset, &metric);
        let mut local = self.build(&subset, k);
        self.update_nearest(&local);
        while self.best_swap(&subset, &mut local) {
            self.update_nearest(&local);
        }
        self.subset = subset;
        let medoids: Vec<usize> = local.iter().map(|&m| self.subset_index[m]).collect();
        let assignment = samples
            .iter()
            .map(|s| {
                let distances = medoids.iter().map(|&m| metric.distance(s, &samples[m]));
                distances
                    .enumerate()
                    .fold(
                        (0, f64::INFINITY),
                        |b, (slot, d)| if d < b.1 { (slot, d) } else { b },
                    )
                    .0
            })
            .collect();
        (medoids, assignment)
    }

    /// All samples if few, else a systematic subsample in proportion to the weights, each
    /// taken once (with weight 1, since the selection already followed the weights).
    fn choose_subset(&mut self, samples: &[Sample]) {
        self.subset.clear();
        self.subset_index.clear();
        if samples.len() <= PAM_SAMPLES {
            self.subset.extend_from_slice(samples);
            self.subset_index.extend(0..samples.len());
            return;
        }
        let total: f64 = samples.iter().map(|s| s.weight).sum();
        let step = total / PAM_SAMPLES as f64;
        let (mut pointer, mut cumulative) = (0.5 * step, 0.0);
        for (i, s) in samples.iter().enumerate() {
            cumulative += s.weight;
            if cumulative > pointer {
                self.subset.push(Sample { weight: 1.0, ..*s });
                self.subset_index.push(i);
                while cumulative > pointer {
                    pointer += step;
                }
            }
        }
    }

    #[inline]
    fn d(&self, i: usize, j: usize) -> f64 {
        self.distances[i * self.n + j]
    }

    fn fill_distances(&mut self, samples: &[Sample], metric: &Metric) {
        let n = self.n;
        self.distances.clear();
        self.distances.resize(n * n, 0.0);
        for i in 0..n {
            for j in (i + 1)..n {
                let distance = metric.distance(&samples[i], &samples[j]);
                self.distances[i * n + j] = distance;
                self.distances[j * n + i] = distance;
            }
        }
    }

    /// BUILD: the medoid of least total distance, then greedily the one that lowers the cost
    /// most.
    fn build(&mut self, samples: &[Sample], k: usize) -> Vec<usize> {
        let n = self.n;
        let mut medoids = Vec::with_capacity(k);
        let mut current = vec![f64::INFINITY; n];
        for _ in 0..k {
            let mut best = (0, f64::INFINITY);
            for c in (0..n).filter(|c| !medoids.contains(c)) {
                let cost: f64 = (0..n)
                    .map(|i| samples[i].weight * current[i].min(self.d(i, c)))
                    .sum();
                if cost < best.1 {
                    best = (c, cost);
                }
            }
            medoids.push(best.0);
            for (i, d) in current.iter_mut().enumerate() {
                *d = d.min(self.d(i, best.0));
            }
        }
        medoids
    }

    /// Every sample's nearest medoid (slot, distance) and second-nearest distance.
    fn update_nearest(&mut self, medoids: &[usize]) {
        self.nearest.clear();
        self.second.clear();
        for i in 0..self.n {
            let (mut first, mut second) = ((0, f64::INFINITY), f64::INFINITY);
            for (slot, &m) in medoids.iter().enumerate() {
                let d = self.d(i, m);
                if d < first.1 {
                    second = first.1;
                    first = (slot, d);
                } else if d < second {
                    second = d;
                }
            }
            self.nearest.push(first);
            self.second.push(second);
        }
    }

    /// SWAP: performs the medoid/non-medoid exchange that lowers the cost most, if any.
    fn best_swap(&self, samples: &[Sample], medoids: &mut [usize]) -> bool {
        let mut best: Option<(usize, usize, f64)> = None;
        for c in (0..self.n).filter(|c| !medoids.contains(c)) {
            for slot in 0..medoids.len() {
                let delta: f64 = (0..self.n)
                    .map(|i| {
                        let (nearest_slot, d1) = self.nearest[i];
                        let dc = self.d(i, c);
                        let new = if nearest_slot == slot {
                            self.second[i].min(dc)
                        } else {
                            d1.min(dc)
                        };
                        samples[i].weight * (new - d1)
                    })
                    .sum();
                if delta < -1e-12 && best.is_none_or(|b| delta < b.2) {
                    best = Some((slot, c, delta));
                }
            }
        }
        match best {
            Some((slot, c, _)) => {
                medoids[slot] = c;
                true
            }
            None => false,
        }
    }
}

/// The scaled distance between samples.
struct Metric {
    n_linear: usize,
    inverse_scale: [f64; MAX_LINEAR],
    inverse_chord_scale: f64,
}

impl Metric {
    fn of(samples: &[Sample], n_linear: usize) -> Self {
        Self {
            n_linear,
            inverse_scale: linear_scales(samples, n_linear).map(|s| 1.0 / s),
            inverse_chord_scale: 1.0 / chord_scale(samples),
        }
    }

    fn distance(&self, a: &Sample, b: &Sample) -> f64 {
        let mut d2 = 0.0;
        for d in 0..self.n_linear {
            let diff = (a.linear[d] - b.linear[d]) * self.inverse_scale[d];
            d2 += diff * diff;
        }
        let dot = a.orientation.coords.dot(&b.orientation.coords);
        let chord = 2.0 * (1.0 - dot * dot).max(0.0).sqrt() * self.inverse_chord_scale;
        (d2 + chord * chord).sqrt()
    }
}

fn linear_scales(samples: &[Sample], n_linear: usize) -> [f64; MAX_LINEAR] {
    let total: f64 = samples
        .iter()
        .map(|s| s.weight)
        .sum::<f64>()
        .max(f64::MIN_POSITIVE);
    let mut scale = [1.0; MAX_LINEAR];
    for (d, s) in scale.iter_mut().enumerate().take(n_linear) {
        let mean = samples.iter().map(|x| x.weight * x.linear[d]).sum::<f64>() / total;
        let var = samples
            .iter()
            .map(|x| x.weight * (x.linear[d] - mean).powi(2))
            .sum::<f64>()
            / total;
        *s = var.sqrt().max(1e-6);
    }
    scale
}

/// RMS chordal distance of the orientations to the first one.
fn chord_scale(samples: &[Sample]) -> f64 {
    let reference = samples[0].orientation;
    let total: f64 = samples
        .iter()
        .map(|s| s.weight)
        .sum::<f64>()
        .max(f64::MIN_POSITIVE);
    let mean_square = samples
        .iter()
        .map(|s| {
            let dot = s.orientation.coords.dot(&reference.coords);
            s.weight * 4.0 * (1.0 - dot * dot).max(0.0)
        })
        .sum::<f64>()
        / total;
    mean_square.sqrt().max(1e-3)
}
