//! Sustained inconsistency: whether the measurements have lately fitted every hypothesis worse
//! than they used to, in the spirit of augmented MCL (Thrun, Burgard and Fox, *Probabilistic
//! Robotics*, 8.3.5), which compares a short-term and a long-term average of the measurement
//! likelihood.
//!
//! A belief with no particle near the truth need not show it in one step: a peg resting on the
//! table 15 mm below the floor every particle predicts is about 1° off at the joints, a χ² per
//! step of a few units against the 41 of `degenerate_chi2`. Sustained over two seconds, the
//! same excess is unmistakable. The monitor keeps a fast and a slow running mean of the best
//! particle's χ² over the joints and fires when the fast one rises `rise_chi2` above the slow
//! one. The slow mean stands for what a consistent hypothesis scores, whatever the encoders'
//! real noise (in simulation it is the task's σ, a χ² near the joints' count; on a robot far
//! less), so no expected value is assumed. The price: a misfit present from the first step is
//! part of the baseline and is never told.

/// The monitor's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConsistencySettings {
    /// How far the fast mean must rise above the slow one to fire (χ² units).
    pub rise_chi2: f64,
    /// The fast mean's window (steps).
    pub fast_steps: u32,
    /// The slow mean's window (steps).
    pub slow_steps: u32,
    /// Each step's χ² is clipped to this before it is averaged, so that one degenerate step
    /// (handled on its own) does not count as a lasting inconsistency.
    pub clip_chi2: f64,
}

/// The two running means.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ConsistencyMonitor {
    fast_chi2: f64,
    slow_chi2: f64,
    steps: u64,
}

impl ConsistencyMonitor {
    /// Forgets the history (a new episode, a re-initialised particle set).
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// The fast mean's rise above the slow one.
    pub fn rise_chi2(&self) -> f64 {
        self.fast_chi2 - self.slow_chi2
    }

    /// Adds one step's best χ²; true when the fast mean has risen `rise_chi2` above the slow
    /// one. It then restarts at the slow mean, so that it fires again only if the excess lasts
    /// another fast window. Each mean is the plain mean of the steps so far until they fill
    /// its window: until the fast window is full the two are the same, and nothing fires.
    pub fn observe(&mut self, best_chi2: f64, settings: &ConsistencySettings) -> bool {
        let chi2 = if best_chi2.is_nan() {
            settings.clip_chi2
        } else {
            best_chi2.min(settings.clip_chi2)
        };
        self.steps += 1;
        let update = |mean: &mut f64, window: u32| {
            let n = self.steps.min(u64::from(window.max(1))) as f64;
            *mean += (chi2 - *mean) / n;
        };
        update(&mut self.fast_chi2, settings.fast_steps);
        update(&mut self.slow_chi2, settings.slow_steps);
        let fired = self.rise_chi2() > settings.rise_chi2;
        if fired {
            self.fast_chi2 = self.slow_chi2;
        }
        fired
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{ChiSquared, Distribution};

    /// The estimator's defaults.
    fn settings() -> ConsistencySettings {
        crate::EstimatorConfig::default().consistency()
    }

    /// χ² draws for 7 joints, shifted by `excess`.
    fn draws(rng: &mut ChaCha8Rng, excess: f64, n: usize) -> Vec<f64> {
        let chi2 = ChiSquared::new(7.0).unwrap();
        (0..n).map(|_| chi2.sample(rng) + excess).collect()
    }

    fn fired_at(monitor: &mut ConsistencyMonitor, chi2: &[f64]) -> Vec<usize> {
        chi2.iter()
            .enumerate()
            .filter(|(_, c)| monitor.observe(**c, &settings()))
            .map(|(i, _)| i)
            .collect()
    }

    #[test]
    fn consistent_measurements_never_fire() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut monitor = ConsistencyMonitor::default();
        // 10 minutes at 200 Hz of a hypothesis that is right.
        assert_eq!(
            fired_at(&mut monitor, &draws(&mut rng, 0.0, 120_000)),
            Vec::<usize>::new()
        );
    }

    #[test]
    fn a_lasting_excess_of_two_fires_within_three_seconds_and_again_while_it_lasts() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut monitor = ConsistencyMonitor::default();
        assert!(fired_at(&mut monitor, &draws(&mut rng, 0.0, 8000)).is_empty());
        let fired = fired_at(&mut monitor, &draws(&mut rng, 2.0, 2000));
        assert!(!fired.is_empty() && fired[0] < 600, "fired at {fired:?}");
        assert!(fired.len() >= 2, "fired once only, at {fired:?}");
    }

    #[test]
    fn one_degenerate_step_alone_does_not_fire() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut monitor = ConsistencyMonitor::default();
        let mut chi2 = draws(&mut rng, 0.0, 8000);
        chi2[6000] = 1e6;
        chi2[6001] = f64::NAN;
        assert!(fired_at(&mut monitor, &chi2).is_empty());
    }

    #[test]
    fn a_misfit_from_the_first_step_is_the_baseline_and_never_fires() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let mut monitor = ConsistencyMonitor::default();
        assert!(fired_at(&mut monitor, &draws(&mut rng, 3.0, 8000)).is_empty());
    }
}
