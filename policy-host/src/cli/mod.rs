//! The command lines of the policy-host binaries: `proprio-policy-host` (the process),
//! `proprio-train`, `proprio-eval` and `proprio-compare`. Every option takes one value
//! (`--flag VALUE`); an unknown option, a missing value or a value of the wrong kind is an
//! error that names the option and prints the usage.

pub mod compare;
pub mod eval;
pub mod host;
pub mod train;

use std::path::PathBuf;
use std::process::ExitCode;
use std::str::FromStr;

use crate::episode::script::{DEFAULT_HANDOVER_AFTER_DECISIONS, Script};

/// The `main` of each binary: parses the arguments (without the program name) with `parse`,
/// then runs; a usage error prints the message and exits with 2, a failure prints
/// `program: message` and exits with 1.
pub fn main_of<C>(
    program: &str,
    parse: impl FnOnce(&[String]) -> Result<C, String>,
    run: impl FnOnce(C) -> Result<(), String>,
) -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cli = match parse(&args) {
        Ok(cli) => cli,
        Err(message) => {
            eprintln!("{message}");
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("{program}: {message}");
            ExitCode::FAILURE
        }
    }
}

/// Parsed `--flag value` pairs, checked against the options a binary knows.
pub struct Flags {
    pairs: Vec<(String, String)>,
    usage: &'static str,
}

impl Flags {
    /// Splits `args` into pairs; `known` lists the accepted flags.
    pub fn parse(args: &[String], known: &[&str], usage: &'static str) -> Result<Self, String> {
        let mut pairs = Vec::new();
        let mut rest = args.iter();
        while let Some(flag) = rest.next() {
            if flag == "--help" || flag == "-h" {
                return Err(usage.to_string());
            }
            if !known.contains(&flag.as_str()) {
                return Err(format!("unknown option {flag}\n\n{usage}"));
            }
            let value = rest
                .next()
                .ok_or_else(|| format!("{flag} needs a value\n\n{usage}"))?;
            pairs.push((flag.clone(), value.clone()));
        }
        Ok(Self { pairs, usage })
    }

    /// The last value given for `flag`.
    pub fn text(&self, flag: &str) -> Option<&str> {
        self.pairs
            .iter()
            .rev()
            .find(|(f, _)| f == flag)
            .map(|(_, v)| v.as_str())
    }

    /// Every value given for `flag`, in the order given (for a flag that may repeat).
    pub fn all(&self, flag: &str) -> Vec<&str> {
        self.pairs
            .iter()
            .filter(|(f, _)| f == flag)
            .map(|(_, v)| v.as_str())
            .collect()
    }

    /// The value of `flag` parsed as `T`, or `default` if it is absent.
    pub fn get<T: FromStr>(&self, flag: &str, default: T) -> Result<T, String> {
        Ok(self.optional(flag)?.unwrap_or(default))
    }

    /// The value of `flag` parsed as `T`, if given.
    pub fn optional<T: FromStr>(&self, flag: &str) -> Result<Option<T>, String> {
        let Some(v) = self.text(flag) else {
            return Ok(None);
        };
        v.parse().map(Some).map_err(|_| {
            let kind = std::any::type_name::<T>()
                .rsplit("::")
                .next()
                .unwrap_or("value");
            format!("{flag}: `{v}` is not a valid {kind}\n\n{}", self.usage)
        })
    }

    /// The value of `flag` as a fraction in [0, 1], or `default` if it is absent.
    pub fn fraction<T>(&self, flag: &str, default: T) -> Result<T, String>
    where
        T: FromStr + PartialOrd + From<u8> + std::fmt::Display,
    {
        let value = self.get(flag, default)?;
        if !(T::from(0u8)..=T::from(1u8)).contains(&value) {
            return Err(format!("{flag}: {value} is not in [0, 1]"));
        }
        Ok(value)
    }

    /// An optional angle in degrees that must be finite and not negative.
    pub fn optional_sigma_deg(&self, flag: &str) -> Result<Option<f64>, String> {
        let value: Option<f64> = self.optional(flag)?;
        match value {
            Some(v) if !(v.is_finite() && v >= 0.0) => Err(format!(
                "{flag}: {v} must be a finite angle of 0 deg or more"
            )),
            _ => Ok(value),
        }
    }

    /// `--encoder-sigma-scale`: the factor on the task's encoder sigma (the filter's and the
    /// simulated encoders'), 1 if absent; it must be finite and positive.
    pub fn encoder_sigma_scale(&self) -> Result<f64, String> {
        let scale: f64 = self.get("--encoder-sigma-scale", 1.0)?;
        if !(scale.is_finite() && scale > 0.0) {
            return Err(format!(
                "--encoder-sigma-scale: {scale} is not a finite number above 0"
            ));
        }
        Ok(scale)
    }

    /// What the estimator changes of its defaults: `--filter-substeps`, `--roughening`,
    /// `--roughening-shrinks`, `--roughening-contact-wait`, `--inconsistency-rise`. Their ranges
    /// are the estimator's: see [`checked_estimator`].
    pub fn filter_overrides(&self) -> Result<crate::eval::FilterOverrides, String> {
        Ok(crate::eval::FilterOverrides {
            substeps: self.optional("--filter-substeps")?,
            roughening: self.optional("--roughening")?,
            roughening_shrinks: self.optional("--roughening-shrinks")?,
            roughening_contact_wait_s: self.optional("--roughening-contact-wait")?,
            inconsistency_rise_chi2: self.optional("--inconsistency-rise")?,
        })
    }

    /// `--switch-margin`: the greedy choice's hysteresis in Q-value units, finite and not
    /// negative [0: the plain argmax].
    pub fn switch_margin(&self) -> Result<f32, String> {
        let margin: f32 = self.get("--switch-margin", 0.0)?;
        if !(margin.is_finite() && margin >= 0.0) {
            return Err(format!(
                "--switch-margin: {margin} must be a finite number, 0 or more"
            ));
        }
        Ok(margin)
    }

    /// `--handover-script STEPS` and `--handover-after N`: the script a policy hands over to and
    /// the decisions it makes first (at least 1) [`DEFAULT_HANDOVER_AFTER_DECISIONS`]; `None`
    /// without a script, and an error for `--handover-after` alone.
    ///
    /// [`DEFAULT_HANDOVER_AFTER_DECISIONS`]: crate::episode::script::DEFAULT_HANDOVER_AFTER_DECISIONS
    pub fn handover(&self) -> Result<Option<(Script, u32)>, String> {
        let after = self.optional::<u32>("--handover-after")?;
        let Some(text) = self.text("--handover-script") else {
            return match after {
                Some(_) => Err("--handover-after needs --handover-script".to_string()),
                None => Ok(None),
            };
        };
        let script = text
            .parse()
            .map_err(|e| format!("--handover-script: {e}"))?;
        let after_decisions = after.unwrap_or(DEFAULT_HANDOVER_AFTER_DECISIONS);
        if after_decisions == 0 {
            return Err("--handover-after must be at least 1 (0 is --script)".to_string());
        }
        Ok(Some((script, after_decisions)))
    }

    /// A path that must be given.
    pub fn required_path(&self, flag: &str) -> Result<PathBuf, String> {
        self.text(flag)
            .map(PathBuf::from)
            .ok_or_else(|| format!("{flag} is required\n\n{}", self.usage))
    }
}

/// `config` if the estimator accepts it (`EstimatorConfig::check`, the rules a config file
/// meets); otherwise an error that names the flag which set the field out of range.
pub fn checked_estimator(
    config: estimator::EstimatorConfig,
) -> Result<estimator::EstimatorConfig, String> {
    config.check().map_err(|e| {
        let flag = match e.field {
            "particles" => "--particles",
            "solver_iterations" => "--filter-substeps",
            "roughening" => "--roughening",
            "roughening_contact_wait_s" => "--roughening-contact-wait",
            "inconsistency_rise_chi2" => "--inconsistency-rise",
            _ => return e.to_string(),
        };
        format!("{flag}: expected {}", e.expected)
    })?;
    Ok(config)
}
