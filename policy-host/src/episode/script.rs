//! A hand-written controller sequence: a diagnostic baseline beside the paper's methods, not
//! a policy the paper proposes. Each step names one of the task's targets and how many
//! decisions it is kept; the steps repeat until the episode ends, and every decision takes the
//! step's target at the heaviest mode of the belief at that moment. It shows what the
//! controllers and the filter reach with a fixed way of probing, so that a learned policy's
//! shortfall can be told apart from theirs, and its episodes can join a training run's first
//! data set as demonstrations (`docs/decisions/0020-scripted-probes.md`).

use std::fmt;
use std::str::FromStr;

use model::task::Task;

use super::chooser::{Chooser, Decision};
use crate::policy::PolicyError;

/// One step of a script: a target by its name in the task file, kept for `decisions`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScriptStep {
    /// The target's `name` in `[[controllers.target]]`.
    pub target: String,
    /// Decisions the step lasts (at least 1).
    pub decisions: u32,
}

/// A script as written: `name:decisions,name:decisions,…`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Script {
    /// The steps, in order; they repeat.
    pub steps: Vec<ScriptStep>,
}

/// Why a script does not parse or does not fit the task.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ScriptError {
    /// The text has no steps.
    #[error("a script needs at least one step, `target name:decisions`")]
    Empty,
    /// A step is not `name:decisions` with a count of at least 1.
    #[error("script step `{step}`: expected `target name:decisions` with decisions >= 1")]
    BadStep {
        /// The step as written.
        step: String,
    },
    /// A step names no target of the task.
    #[error("script step `{target}`: the task has no such target (it has: {known})")]
    UnknownTarget {
        /// The name as written.
        target: String,
        /// The task's target names.
        known: String,
    },
}

impl FromStr for Script {
    type Err = ScriptError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let steps = text
            .split(',')
            .filter(|s| !s.trim().is_empty())
            .map(parse_step)
            .collect::<Result<Vec<_>, _>>()?;
        if steps.is_empty() {
            return Err(ScriptError::Empty);
        }
        Ok(Self { steps })
    }
}

fn parse_step(step: &str) -> Result<ScriptStep, ScriptError> {
    let bad = || ScriptError::BadStep {
        step: step.trim().to_string(),
    };
    let (target, decisions) = step.rsplit_once(':').ok_or_else(bad)?;
    let decisions: u32 = decisions.trim().parse().map_err(|_| bad())?;
    let target = target.trim();
    if decisions == 0 || target.is_empty() {
        return Err(bad());
    }
    Ok(ScriptStep {
        target: target.to_string(),
        decisions,
    })
}

impl fmt::Display for Script {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let steps: Vec<String> = self
            .steps
            .iter()
            .map(|s| format!("{}:{}", s.target, s.decisions))
            .collect();
        f.write_str(&steps.join(","))
    }
}

/// A script resolved against a task: target indices within a mode.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ResolvedScript {
    /// (target index within a mode, decisions), in order.
    steps: Vec<(usize, u32)>,
    /// Targets per mode, n: controller index = mode · n + target.
    per_mode: usize,
}

impl ResolvedScript {
    /// Looks up each step's target by name in `task`; refuses a script without steps or with
    /// a step of no decisions (which parsing refuses too, but `Script` can be built by hand).
    pub fn new(script: &Script, task: &Task) -> Result<Self, ScriptError> {
        if script.steps.is_empty() {
            return Err(ScriptError::Empty);
        }
        if let Some(step) = script.steps.iter().find(|s| s.decisions == 0) {
            return Err(ScriptError::BadStep {
                step: format!("{}:0", step.target),
            });
        }
        let names = task.controllers.target_names();
        let steps = script
            .steps
            .iter()
            .map(|step| {
                let index = names
                    .iter()
                    .position(|n| *n == step.target)
                    .ok_or_else(|| ScriptError::UnknownTarget {
                        target: step.target.clone(),
                        known: names.join(", "),
                    })?;
                Ok((index, step.decisions))
            })
            .collect::<Result<Vec<_>, ScriptError>>()?;
        Ok(Self {
            steps,
            per_mode: names.len(),
        })
    }
}

/// Where a script is: its step and the decisions left in it. It does not hold the script, so a
/// process that owns its script can keep one beside it ([`crate::process`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ScriptCursor {
    step: usize,
    left: u32,
}

impl ScriptCursor {
    /// At the first step of `script`.
    pub fn start(script: &ResolvedScript) -> Self {
        Self {
            step: 0,
            left: script.steps[0].1,
        }
    }

    /// The controller of the next decision on `decision`'s belief: the current step's target
    /// at the heaviest mode; moves on to the next step when this one's decisions are used up.
    pub fn next(
        &mut self,
        script: &ResolvedScript,
        decision: &Decision,
    ) -> Result<usize, PolicyError> {
        let steps = &script.steps;
        if self.left == 0 {
            self.step = (self.step + 1) % steps.len();
            self.left = steps[self.step].1;
        }
        self.left -= 1;
        let mode = heaviest_mode(decision, script.per_mode)?;
        Ok(mode * script.per_mode + steps[self.step].0)
    }
}

/// Plays a resolved script from its first step; one per episode.
pub struct ScriptedChooser<'a> {
    script: &'a ResolvedScript,
    cursor: ScriptCursor,
}

impl<'a> ScriptedChooser<'a> {
    /// At the start of `script`.
    pub fn new(script: &'a ResolvedScript) -> Self {
        Self {
            script,
            cursor: ScriptCursor::start(script),
        }
    }
}

impl Chooser for ScriptedChooser<'_> {
    fn choose(&mut self, decision: &Decision) -> Result<usize, PolicyError> {
        self.cursor.next(self.script, decision)
    }
}

/// A policy's handover to a script, as the policy-host process runs it: the script plays from
/// decision `after_decisions + 1` of each episode ([`Handover`] is the same in lockstep).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HandoverPlan {
    /// The script, resolved against the task.
    pub script: ResolvedScript,
    /// Decisions the policy makes first.
    pub after_decisions: u32,
}

/// The decisions a [`Handover`] leaves to the policy by default: 60 of the episode's 100 (30 s),
/// chosen on the evaluation seeds against 50 (`docs/decisions/0022-scripted-handover.md`).
pub const DEFAULT_HANDOVER_AFTER_DECISIONS: u32 = 60;

/// A chooser that hands over to a script: `first` makes the first `first_decisions` decisions,
/// then the script plays from its first step to the end of the episode. Up to the handover the
/// episode is the one `first` would play alone; after it, the script's probes get to break a
/// belief that `first` keeps acting on (the x lock, `docs/decisions/0022-scripted-handover.md`).
/// One per episode.
pub struct Handover<'a> {
    first: &'a mut dyn Chooser,
    script: ScriptedChooser<'a>,
    first_decisions: u32,
    made: u32,
}

impl<'a> Handover<'a> {
    /// `first` for `first_decisions` decisions, then `script` from its start.
    pub fn new(
        first: &'a mut dyn Chooser,
        script: &'a ResolvedScript,
        first_decisions: u32,
    ) -> Self {
        Self {
            first,
            script: ScriptedChooser::new(script),
            first_decisions,
            made: 0,
        }
    }

    fn handed_over(&self) -> bool {
        self.made > self.first_decisions
    }
}

impl Chooser for Handover<'_> {
    fn choose(&mut self, decision: &Decision) -> Result<usize, PolicyError> {
        self.made = self.made.saturating_add(1);
        if self.handed_over() {
            self.script.choose(decision)
        } else {
            self.first.choose(decision)
        }
    }

    fn last_q_values(&self) -> Option<&[f32]> {
        if self.handed_over() {
            None
        } else {
            self.first.last_q_values()
        }
    }
}

/// The component with the largest heft, from the belief layout (each component's block starts
/// with its heft; `crate::features`). The first of equals.
fn heaviest_mode(decision: &Decision, per_mode: usize) -> Result<usize, PolicyError> {
    let components = decision.n_controllers / per_mode.max(1);
    let block = decision.features.len() / components.max(1);
    if components == 0 || block == 0 || block * components != decision.features.len() {
        return Err(PolicyError::Input(format!(
            "a script needs the belief layout: {} features for {components} components",
            decision.features.len()
        )));
    }
    let mut best = 0;
    for c in 1..components {
        if decision.features[c * block] > decision.features[best * block] {
            best = c;
        }
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn peg_task() -> Task {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../assets/tasks/peg-in-hole-guarded.toml");
        Task::load(&path).unwrap()
    }

    #[test]
    fn a_script_parses_resolves_and_prints_as_written() {
        let text = "probe +y edge:5,probe +x edge:5,insert:16";
        let script: Script = text.parse().unwrap();
        assert_eq!(script.to_string(), text);
        let resolved = ResolvedScript::new(&script, &peg_task()).unwrap();
        assert_eq!(resolved.steps, vec![(7, 5), (3, 5), (1, 16)]);
        assert_eq!(resolved.per_mode, 10);
    }

    #[test]
    fn bad_scripts_are_refused_with_the_step_named() {
        assert_eq!("".parse::<Script>(), Err(ScriptError::Empty));
        for bad in ["insert", "insert:0", "insert:x", ":3", "insert:-1"] {
            assert!(
                matches!(bad.parse::<Script>(), Err(ScriptError::BadStep { .. })),
                "{bad}"
            );
        }
        let by_hand = |steps| ResolvedScript::new(&Script { steps }, &peg_task());
        assert_eq!(by_hand(Vec::new()), Err(ScriptError::Empty));
        let idle = ScriptStep {
            target: "insert".to_string(),
            decisions: 0,
        };
        assert!(matches!(
            by_hand(vec![idle]),
            Err(ScriptError::BadStep { .. })
        ));
        let script: Script = "insert:2,probe +z edge:3".parse().unwrap();
        let error = ResolvedScript::new(&script, &peg_task()).unwrap_err();
        assert!(
            error.to_string().contains("probe +z edge") && error.to_string().contains("insert"),
            "{error}"
        );
    }

    #[test]
    fn each_decision_takes_the_steps_target_at_the_heaviest_mode() {
        let script: Script = "probe +y edge:2,insert:1".parse().unwrap();
        let resolved = ResolvedScript::new(&script, &peg_task()).unwrap();
        let mut chooser = ScriptedChooser::new(&resolved);
        // Two components of 3 features each; the heft leads each block.
        let mut choose = |hefts: [f32; 2]| {
            let features = [hefts[0], 0.0, 0.0, hefts[1], 0.0, 0.0];
            let decision = Decision {
                features: &features,
                n_controllers: 20,
            };
            chooser.choose(&decision).unwrap()
        };
        assert_eq!(choose([0.5, 0.5]), 7, "the first of equals");
        assert_eq!(choose([0.2, 0.8]), 17);
        assert_eq!(choose([0.9, 0.1]), 1);
        assert_eq!(choose([0.4, 0.6]), 17, "the steps repeat");
        let features = [0.5; 5];
        let decision = Decision {
            features: &features,
            n_controllers: 20,
        };
        assert!(chooser.choose(&decision).is_err(), "not the belief layout");
    }
}
