//! `proprio-eval`: the methods of the paper's tables on fixed seeds.

use std::path::PathBuf;

use super::{Flags, checked_estimator};
use crate::episode::TruthModel;
use crate::eval::{EvalPlan, Method};

/// Command-line help.
pub const USAGE: &str = "usage: proprio-eval --task FILE [options]

Runs each method on the same fixed seeds in lockstep simulation and writes a Markdown table in
the layout of the paper's Tables I and II (success rate, mean time to goal of the successes).

options:
  --task FILE                task file (TOML), required
  --policy FILE              the proposed policy (ONNX); its row is skipped without it
  --mle-policy FILE          the DQN+MLE baseline (ONNX, trained with full observability)
  --no-random BOOL           leave out random switching [false]
  --script STEPS             also run a hand-written sequence, a diagnostic baseline: steps
                             `target name:decisions` separated by commas, repeated until the
                             episode ends, each at the heaviest mode of the belief (for
                             example \"probe +y edge:5,probe +x edge:5,insert:16\")
  --handover-script STEPS    also run the proposed policy for --handover-after decisions, then
                             this script (as --script) to the end of the episode: not one of
                             the paper's methods; needs --policy
  --handover-after N         decisions of the policy before the handover [60]
  --no-proposed BOOL         leave out the proposed policy's own row (with --handover-script,
                             to run the handover alone) [false]
  --episodes N               episodes per method [100]
  --first-episode K          start at the K-th evaluation seed, to split one evaluation
                             across runs [0: seed 10000000]
  --particles N              the estimator's particles [300]
  --filter-substeps N        solver substeps of the estimator's worlds with the arm; the
                             simulated truth uses the task's [the estimator's default, 1]
  --roughening X             the filter's roughening bandwidth: resampled copies are jittered
                             by X times their mixture component's spread [the estimator's]
  --roughening-shrinks BOOL  pull each copy towards its component's mean first (Liu-West),
                             so the jitter keeps the component's spread [the estimator's]
  --roughening-contact-wait S
                             jitter copies whose arm has been in contact for S seconds too,
                             where that does not push the object into the arm; inf waits
                             for the arm to be free [the estimator's]
  --inconsistency-rise X     re-seed part of the filter's particles when the best particle's
                             chi^2, averaged over 2 s, rises X above its 60 s average; inf
                             turns the check off [the estimator's]
  --encoder-sigma-scale X    multiply the task's encoder sigma (2 for the paper's 2 sigma_nom) [1]
  --threads N                worker threads [2]
  --measurement-sigma-deg X  noise of the simulated encoders (deg); the filter still assumes
                             the task's encoder sigma [the task's encoder sigma]
  --truth-friction-scale X   multiply every friction coefficient of the simulated world (the
                             robot's, the fixtures', the object's), while the filter and the
                             controllers keep the task file's: a model error [1]
  --truth-mass-scale X       multiply the simulated object's mass likewise [1]
  --seed N                   seed of the random method and of the policies' exploration [1]
  --epsilon X                the policies' exploration: a random controller with probability
                             X at each decision; 0 is greedy [0]
  --exploration-hold N       keep each random controller for 1..=N decisions, drawn
                             uniformly, so that a guarded approach (about 5 decisions) can
                             finish [1: a new choice at each decision]
  --switch-margin Q          keep the controller chosen before unless another's Q-value is
                             higher by Q, i.e. saves Q decisions: hysteresis, so that a move
                             is not abandoned for a tenth of a decision [0: the argmax]
  --out FILE                 write the table here as well as to standard output; it is
                             rewritten after each method, so an interrupted run keeps the
                             methods it finished
  --trace FILE               write every decision of every episode as CSV (true object pose,
                             the modes, the controller chosen), each episode as it ends, so
                             an interrupted run keeps its episodes: see policy_host::trace_csv
  --particle-trace FILE      write every particle of the filter at every decision as CSV
                             (object pose, weight, its arm's tool height): large, meant for
                             one episode at a time; see policy_host::trace_csv";

/// What the command line says.
pub struct EvalCli {
    /// The task file.
    pub task: PathBuf,
    /// The methods, in the table's order.
    pub methods: Vec<Method>,
    /// Episodes, particles, threads.
    pub plan: EvalPlan,
    /// Scale of the encoder noise.
    pub encoder_sigma_scale: f64,
    /// Where the table goes.
    pub out: Option<PathBuf>,
    /// Where the decision traces go.
    pub trace: Option<PathBuf>,
    /// Where the particle traces go.
    pub particle_trace: Option<PathBuf>,
}

impl EvalCli {
    /// Parses the arguments (without the program name).
    pub fn parse(args: &[String]) -> Result<Self, String> {
        let flags = Flags::parse(
            args,
            &[
                "--task",
                "--policy",
                "--mle-policy",
                "--no-random",
                "--script",
                "--handover-script",
                "--handover-after",
                "--no-proposed",
                "--episodes",
                "--first-episode",
                "--particles",
                "--encoder-sigma-scale",
                "--threads",
                "--seed",
                "--epsilon",
                "--exploration-hold",
                "--switch-margin",
                "--out",
                "--trace",
                "--particle-trace",
                "--measurement-sigma-deg",
                "--truth-friction-scale",
                "--truth-mass-scale",
                "--filter-substeps",
                "--roughening",
                "--roughening-shrinks",
                "--roughening-contact-wait",
                "--inconsistency-rise",
            ],
            USAGE,
        )?;
        let mut methods = Vec::new();
        let policy = flags.optional::<PathBuf>("--policy")?;
        if let Some(policy) = &policy
            && !flags.get("--no-proposed", false)?
        {
            methods.push(Method::Proposed {
                policy: policy.clone(),
            });
        }
        if let Some(policy) = flags.optional::<PathBuf>("--mle-policy")? {
            methods.push(Method::DqnMle { policy });
        }
        if !flags.get("--no-random", false)? {
            methods.push(Method::Random);
        }
        if let Some(text) = flags.optional::<String>("--script")? {
            let script = text.parse().map_err(|e| format!("--script: {e}"))?;
            methods.push(Method::Scripted { script });
        }
        if let Some(method) = handover(&flags, policy.as_ref())? {
            methods.push(method);
        }
        if methods.is_empty() {
            return Err(format!("nothing to evaluate\n\n{USAGE}"));
        }
        let plan = EvalPlan {
            episodes: flags.get("--episodes", 100)?,
            first_episode: flags.get("--first-episode", 0)?,
            particles: flags.get("--particles", 300)?,
            threads: flags.get("--threads", 2)?,
            seed: flags.get("--seed", 1)?,
            epsilon: flags.fraction("--epsilon", 0.0)?,
            exploration_hold: flags.get("--exploration-hold", 1)?,
            switch_margin: flags.switch_margin()?,
            measurement_sigma_deg: flags.optional_sigma_deg("--measurement-sigma-deg")?,
            truth: TruthModel::new(
                flags.get("--truth-friction-scale", 1.0)?,
                flags.get("--truth-mass-scale", 1.0)?,
            )
            .map_err(|e| e.to_string())?,
            filter: flags.filter_overrides()?,
            trace_particles: flags.text("--particle-trace").is_some(),
        };
        checked_estimator(plan.estimator_config())?;
        let encoder_sigma_scale = flags.encoder_sigma_scale()?;
        if plan.episodes == 0
            || plan.particles < 2
            || plan.threads == 0
            || plan.exploration_hold == 0
        {
            return Err(
                "--episodes, --threads and --exploration-hold must be at least 1, --particles at \
                 least 2"
                    .into(),
            );
        }
        Ok(Self {
            task: flags.required_path("--task")?,
            methods,
            plan,
            encoder_sigma_scale,
            out: flags.optional("--out")?,
            trace: flags.optional("--trace")?,
            particle_trace: flags.optional("--particle-trace")?,
        })
    }
}

/// The handover method of `--handover-script`, which needs the policy it hands over from.
fn handover(flags: &Flags, policy: Option<&PathBuf>) -> Result<Option<Method>, String> {
    let Some((script, after_decisions)) = flags.handover()? else {
        return Ok(None);
    };
    let policy = policy.ok_or("--handover-script needs --policy, the policy it hands over from")?;
    Ok(Some(Method::ProposedThenScript {
        policy: policy.clone(),
        script,
        after_decisions,
    }))
}
