//! Who picks the active controller at each decision: uniformly at random (the paper's random
//! switching baseline and its first data set), greedily by a network under training (with an
//! ε of exploration), or by a deployed policy under tract.

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::network::QNetwork;
use crate::policy::{Policy, PolicyError};

/// What a chooser sees at a decision.
pub struct Decision<'a> {
    /// The observation's features, in the runner's layout.
    pub features: &'a [f32],
    /// Controllers to choose from.
    pub n_controllers: usize,
}

/// A high-level controller.
pub trait Chooser {
    /// The controller index for `decision`.
    fn choose(&mut self, decision: &Decision) -> Result<usize, PolicyError>;

    /// The Q-values behind the last choice, for choosers that have them (written to
    /// `proprio-eval --trace`).
    fn last_q_values(&self) -> Option<&[f32]> {
        None
    }
}

/// Uniformly random switching. With a hold of H > 1, each random controller is kept for a
/// uniformly drawn 1..=H decisions: temporally extended exploration (Dabney et al. 2021,
/// "Temporally-extended ε-greedy exploration"), so that a controller that needs more than one
/// decision period to reach its target gets there now and then. H = 1 is the paper's random
/// switching and draws exactly the same numbers as before holds existed.
pub struct RandomChooser<R: Rng> {
    rng: R,
    hold: Hold,
}

impl<R: Rng> RandomChooser<R> {
    /// A chooser drawing from `rng`, switching at every decision.
    pub fn new(rng: R) -> Self {
        Self::with_hold(rng, 1)
    }

    /// A chooser drawing from `rng` that keeps each controller for up to `hold_max` decisions.
    pub fn with_hold(rng: R, hold_max: u32) -> Self {
        Self {
            rng,
            hold: Hold::new(hold_max),
        }
    }
}

impl<R: Rng> Chooser for RandomChooser<R> {
    fn choose(&mut self, decision: &Decision) -> Result<usize, PolicyError> {
        Ok(match self.hold.next() {
            Some(action) => action,
            None => self.hold.draw(decision.n_controllers, &mut self.rng),
        })
    }
}

/// A random controller kept for a drawn number of decisions.
#[derive(Clone, Copy, Debug)]
struct Hold {
    max: u32,
    action: usize,
    left: u32,
}

impl Hold {
    fn new(max: u32) -> Self {
        Self {
            max: max.max(1),
            action: 0,
            left: 0,
        }
    }

    /// The held controller, if a hold is still running.
    fn next(&mut self) -> Option<usize> {
        if self.left == 0 {
            return None;
        }
        self.left -= 1;
        Some(self.action)
    }

    /// Draws a controller of `n` and holds it for 1..=max decisions, this one included; draws
    /// no length if max is 1.
    fn draw(&mut self, n: usize, rng: &mut impl Rng) -> usize {
        self.action = rng.random_range(0..n);
        let decisions = if self.max > 1 {
            rng.random_range(1..=self.max)
        } else {
            1
        };
        self.left = decisions - 1;
        self.action
    }
}

/// The argmax of a network's Q-values, or with probability ε a random controller (held as in
/// [`RandomChooser`]).
pub struct GreedyChooser<'a, R: Rng> {
    network: &'a QNetwork,
    exploration: Exploration,
    rng: R,
}

impl<'a, R: Rng> GreedyChooser<'a, R> {
    /// Greedy in `network` with exploration `epsilon`, each random controller kept for up to
    /// `hold_max` decisions.
    pub fn new(network: &'a QNetwork, epsilon: f64, hold_max: u32, rng: R) -> Self {
        Self {
            network,
            exploration: Exploration::new(epsilon, hold_max),
            rng,
        }
    }

    /// The same chooser with the greedy choice's hysteresis: see
    /// [`Exploration::with_switch_margin`].
    pub fn with_switch_margin(mut self, margin: f32) -> Self {
        self.exploration = self.exploration.with_switch_margin(margin);
        self
    }
}

impl<R: Rng> Chooser for GreedyChooser<'_, R> {
    fn choose(&mut self, decision: &Decision) -> Result<usize, PolicyError> {
        if let Some(action) = self.exploration.held() {
            return Ok(action);
        }
        let q = self.network.q_values_one(decision.features);
        Ok(self.exploration.fresh(&q, &mut self.rng))
    }
}

/// A deployed policy: tract on the exported model, greedy in its Q-values or, with an
/// exploration ε, ε-greedy (see [`Exploration`]).
pub struct PolicyChooser {
    policy: Policy,
    q: Vec<f32>,
    exploration: Exploration,
    rng: ChaCha8Rng,
}

impl PolicyChooser {
    /// Chooses greedily with `policy`.
    pub fn new(policy: Policy) -> Self {
        Self::with_exploration(policy, Exploration::greedy(), ChaCha8Rng::seed_from_u64(0))
    }

    /// Chooses with `policy`, exploring as `exploration` says with draws from `rng`.
    pub fn with_exploration(policy: Policy, exploration: Exploration, rng: ChaCha8Rng) -> Self {
        let n = policy.metadata().n_controllers;
        Self {
            policy,
            q: vec![0.0; n],
            exploration,
            rng,
        }
    }

    /// Draws the exploration from `rng` from now on (a new episode's stream), with no hold
    /// running.
    pub fn reseed(&mut self, rng: ChaCha8Rng) {
        self.rng = rng;
        self.exploration.drop_hold();
    }
}

impl Chooser for PolicyChooser {
    fn choose(&mut self, decision: &Decision) -> Result<usize, PolicyError> {
        // The values are computed during a hold too, so that a trace shows them.
        self.policy.q_values(decision.features, &mut self.q)?;
        Ok(self.exploration.choose(&self.q, &mut self.rng))
    }

    fn last_q_values(&self) -> Option<&[f32]> {
        Some(&self.q)
    }
}

/// The exploration ε the shipped models were evaluated with (`policy-host/models/*.eval.md`),
/// and the main job's default.
pub const SHIPPED_EPSILON: f64 = 0.1;

/// ε-greedy choices on Q-values: with probability ε a uniformly random controller, else the
/// argmax; ε = 0 is the greedy policy. A random controller is kept for a uniformly drawn
/// 1..=H decisions (H = 1: a new choice at every decision, which draws exactly what plain
/// ε-greedy draws).
///
/// A small ε is how DQN policies are commonly run (Mnih et al. 2015 evaluate with ε = 0.05),
/// and here it is more than a convention: the compressed belief does not tell apart every state
/// the filter's particles do, and a deterministic choice on such features can repeat one
/// controller whose target is already reached until the episode times out, where a random
/// action now and then moves on. A hold lets that action finish: a guarded approach takes about
/// five decision periods (decision 0012), and a random controller chosen for one period only
/// lifts the peg and is then abandoned.
///
/// A switch margin m > 0 adds hysteresis to the greedy choice: the controller chosen at the
/// decision before is kept unless another's value exceeds its own by at least m. With the
/// paper's reward of −1 per decision a Q-value counts decisions to go, so m is the number of
/// decisions a switch must be expected to save; m = 0 is the plain argmax.
#[derive(Clone, Copy, Debug)]
pub struct Exploration {
    epsilon: f64,
    hold: Hold,
    switch_margin: f32,
    last: Option<usize>,
}

impl Exploration {
    /// Exploration with probability `epsilon`, each random controller kept for up to
    /// `hold_max` decisions (0 counts as 1).
    pub fn new(epsilon: f64, hold_max: u32) -> Self {
        Self {
            epsilon,
            hold: Hold::new(hold_max),
            switch_margin: 0.0,
            last: None,
        }
    }

    /// The same exploration with a greedy choice that keeps the last controller unless another
    /// is better by `margin` (non-finite or negative margins count as 0).
    pub fn with_switch_margin(mut self, margin: f32) -> Self {
        self.switch_margin = if margin.is_finite() {
            margin.max(0.0)
        } else {
            0.0
        };
        self
    }

    /// No exploration: always the argmax.
    pub fn greedy() -> Self {
        Self::new(0.0, 1)
    }

    /// The choice on `q`: the held random controller while a hold runs, else ε-greedy.
    pub fn choose(&mut self, q: &[f32], rng: &mut impl Rng) -> usize {
        match self.held() {
            Some(action) => action,
            None => self.fresh(q, rng),
        }
    }

    /// The held random controller, if a hold is running (this decision counts against it).
    pub fn held(&mut self) -> Option<usize> {
        let action = self.hold.next();
        if action.is_some() {
            self.last = action;
        }
        action
    }

    /// A new ε-greedy choice on `q`, starting a hold if it explores.
    pub fn fresh(&mut self, q: &[f32], rng: &mut impl Rng) -> usize {
        let action = if explores(self.epsilon, rng) {
            self.hold.draw(q.len(), rng)
        } else {
            sticky_argmax(q, self.last, self.switch_margin)
        };
        self.last = Some(action);
        action
    }

    /// Ends a running hold and forgets the last choice (a new episode).
    pub fn drop_hold(&mut self) {
        self.hold.left = 0;
        self.last = None;
    }
}

/// Whether this decision explores: true with probability `epsilon`; draws nothing at ε = 0.
fn explores(epsilon: f64, rng: &mut impl Rng) -> bool {
    epsilon > 0.0 && rng.random::<f64>() < epsilon
}

/// The argmax of `values`, unless `last` is a valid index whose value is within `margin` of the
/// largest: then `last`. With `margin` = 0 it is [`argmax`].
fn sticky_argmax(values: &[f32], last: Option<usize>, margin: f32) -> usize {
    let best = argmax(values);
    match last {
        Some(kept)
            if margin > 0.0 && kept < values.len() && values[best] - values[kept] < margin =>
        {
            kept
        }
        _ => best,
    }
}

/// The index of the largest value (the first of equals).
pub fn argmax(values: &[f32]) -> usize {
    let mut best = 0;
    for (i, v) in values.iter().enumerate() {
        if *v > values[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exploration_picks_the_argmax_except_for_a_fraction_epsilon_of_decisions() {
        let q = [0.0, -1.0, 3.0, -2.0];
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut greedy = Exploration::greedy();
        assert!((0..1000).all(|_| greedy.choose(&q, &mut rng) == 2));
        let mut some = Exploration::new(0.1, 1);
        let others = (0..10_000)
            .filter(|_| some.choose(&q, &mut rng) != 2)
            .count();
        // A random pick is another controller 3 times in 4: 7.5% expected.
        assert!((600..900).contains(&others), "{others} of 10,000");
        let mut always = Exploration::new(1.0, 1);
        let mut seen = [0usize; 4];
        for _ in 0..4000 {
            seen[always.choose(&q, &mut rng)] += 1;
        }
        assert!(seen.iter().all(|n| (800..1200).contains(n)), "{seen:?}");
    }

    #[test]
    fn a_hold_of_one_draws_what_plain_epsilon_greedy_draws() {
        let q = [0.0, -1.0, 3.0, -2.0];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let plain: Vec<usize> = (0..2000)
            .map(|_| {
                if rng.random::<f64>() < 0.3 {
                    rng.random_range(0..q.len())
                } else {
                    2
                }
            })
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut exploration = Exploration::new(0.3, 1);
        let held: Vec<usize> = (0..2000)
            .map(|_| exploration.choose(&q, &mut rng))
            .collect();
        assert_eq!(held, plain);
    }

    #[test]
    fn a_held_exploration_keeps_its_random_controller_whatever_the_values() {
        // ε = 0.2 with holds of 1..=6 (3.5 on average): a share 0.2·3.5/(0.2·3.5 + 0.8) ≈ 47%
        // of the decisions is exploratory, against 20% without holds.
        let q = [0.0, 5.0, 0.0, 0.0, 0.0];
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut exploration = Exploration::new(0.2, 6);
        let chosen: Vec<usize> = (0..10_000)
            .map(|_| exploration.choose(&q, &mut rng))
            .collect();
        let not_argmax = chosen.iter().filter(|&&a| a != 1).count();
        // A random pick is another controller 4 times in 5: about 37% of the decisions.
        assert!(
            (3_300..4_100).contains(&not_argmax),
            "{not_argmax} of 10,000"
        );
        let runs = chosen
            .windows(2)
            .filter(|w| w[0] != 1 && w[0] == w[1])
            .count();
        assert!(runs > 2_000, "{runs} repeats of a random controller");
        exploration.drop_hold();
        assert_eq!(exploration.held(), None);
    }

    #[test]
    fn a_switch_margin_keeps_the_last_controller_until_another_is_better_by_the_margin() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut sticky = Exploration::greedy().with_switch_margin(0.5);
        assert_eq!(sticky.choose(&[0.0, -1.0, -2.0], &mut rng), 0);
        // Controller 1 better by 0.4: kept on 0; by 0.6: switched.
        assert_eq!(sticky.choose(&[0.0, 0.4, -2.0], &mut rng), 0);
        assert_eq!(sticky.choose(&[0.0, 0.6, -2.0], &mut rng), 1);
        // And now 1 is the one kept.
        assert_eq!(sticky.choose(&[0.3, 0.0, -2.0], &mut rng), 1);
        // A new episode forgets it: the plain argmax.
        sticky.drop_hold();
        assert_eq!(sticky.choose(&[0.3, 0.0, -2.0], &mut rng), 0);
        // A last controller beyond the values' length is ignored, not indexed.
        let mut wide = Exploration::greedy().with_switch_margin(0.5);
        assert_eq!(wide.choose(&[0.0, 0.0, 0.0, 1.0], &mut rng), 3);
        assert_eq!(wide.choose(&[0.0, 1.0], &mut rng), 1);
        // Negative and non-finite margins are the plain argmax.
        for margin in [-1.0, f32::NAN, f32::INFINITY] {
            let mut plain = Exploration::greedy().with_switch_margin(margin);
            assert_eq!(plain.choose(&[0.0, -1.0], &mut rng), 0);
            assert_eq!(plain.choose(&[0.0, 0.1], &mut rng), 1, "margin {margin}");
        }
    }

    #[test]
    fn a_zero_switch_margin_draws_and_chooses_what_plain_epsilon_greedy_does() {
        let values: Vec<[f32; 3]> = (0..500)
            .map(|i| [(i % 7) as f32 * 0.1, (i % 5) as f32 * 0.13, 0.3])
            .collect();
        let run = |exploration: &mut Exploration| {
            let mut rng = ChaCha8Rng::seed_from_u64(4);
            values
                .iter()
                .map(|q| exploration.choose(q, &mut rng))
                .collect::<Vec<_>>()
        };
        let plain = run(&mut Exploration::new(0.2, 3));
        assert_eq!(
            run(&mut Exploration::new(0.2, 3).with_switch_margin(0.0)),
            plain
        );
        // A margin makes the greedy choices switch less often.
        let sticky = run(&mut Exploration::new(0.2, 3).with_switch_margin(0.2));
        let switches = |c: &[usize]| c.windows(2).filter(|w| w[0] != w[1]).count();
        assert!(
            switches(&sticky) < switches(&plain),
            "{} against {}",
            switches(&sticky),
            switches(&plain)
        );
    }

    fn decisions(chooser: &mut dyn Chooser, n: usize) -> Vec<usize> {
        let decision = Decision {
            features: &[],
            n_controllers: 20,
        };
        (0..n).map(|_| chooser.choose(&decision).unwrap()).collect()
    }

    #[test]
    fn a_hold_of_one_is_plain_random_switching() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let plain: Vec<usize> = (0..500).map(|_| rng.random_range(0..20)).collect();
        let mut chooser = RandomChooser::new(ChaCha8Rng::seed_from_u64(9));
        assert_eq!(decisions(&mut chooser, 500), plain);
    }

    #[test]
    fn a_hold_keeps_random_controllers_for_several_decisions() {
        let mut chooser = RandomChooser::with_hold(ChaCha8Rng::seed_from_u64(9), 5);
        let chosen = decisions(&mut chooser, 10_000);
        let switches = chosen.windows(2).filter(|w| w[0] != w[1]).count();
        // Holds of 1..=5 decisions, 3 on average: about 3,333 draws, 95% of them a change.
        assert!((2_800..3_500).contains(&switches), "{switches} switches");
        assert!(chosen.iter().all(|&a| a < 20));
    }
}
