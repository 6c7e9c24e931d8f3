//! The estimator's command line.

use std::path::PathBuf;

use crate::config::EstimatorConfig;

/// What the command line says.
#[derive(Clone, Debug, PartialEq)]
pub struct Cli {
    /// The task file.
    pub task: PathBuf,
    /// The configuration file (its `[estimator]` table).
    pub config: Option<PathBuf>,
    /// Service prefix.
    pub prefix: String,
    /// Overrides.
    pub particles: Option<usize>,
    /// Likelihood σ as a multiple of the task's encoder σ.
    pub sigma_multiplier: Option<f64>,
    /// Threads stepping the particles.
    pub threads: Option<usize>,
    /// Filter seed.
    pub seed: Option<u64>,
    /// Stop after this many beliefs.
    pub max_steps: Option<u64>,
    /// Folder for histograms.
    pub output_dir: Option<PathBuf>,
}

/// Command-line help.
pub const USAGE: &str = "usage: proprio-estimator --task FILE [options]

The particle filter: turns each StepRecord (joint state and the command that answered it) into a
Belief, a Gaussian mixture over the robot's joints and the object's pose.

options:
  --task FILE               task file (TOML), required
  --config FILE             configuration file; its [estimator] table is read
  --prefix NAME             service name prefix [proprio]
  --particles N             number of particles [300]
  --sigma-multiplier X      likelihood sigma as a multiple of the task's encoder sigma [1]
  --threads N               threads stepping the particles, each on its own share [1]
  --seed N                  seed of the filter [1]
  --steps N                 stop after N beliefs [run until SIGINT/SIGTERM]
  --output-dir DIR          folder for the step-time histogram";

impl Cli {
    /// Parses the arguments (without the program name).
    pub fn parse(args: &[String]) -> Result<Self, String> {
        let mut cli = Self {
            task: PathBuf::new(),
            config: None,
            prefix: shm_types::DEFAULT_PREFIX.to_string(),
            particles: None,
            sigma_multiplier: None,
            threads: None,
            seed: None,
            max_steps: None,
            output_dir: None,
        };
        let mut task = None;
        let mut rest = args.iter();
        while let Some(flag) = rest.next() {
            if flag == "--help" || flag == "-h" {
                return Err(USAGE.to_string());
            }
            let value = rest
                .next()
                .ok_or_else(|| format!("{flag} needs a value\n\n{USAGE}"))?;
            let number = |what: &str| format!("{flag}: `{value}` is not {what}");
            match flag.as_str() {
                "--task" => task = Some(PathBuf::from(value)),
                "--config" => cli.config = Some(PathBuf::from(value)),
                "--prefix" => cli.prefix = value.clone(),
                "--particles" => {
                    cli.particles = Some(value.parse().map_err(|_| number("a count"))?)
                }
                "--sigma-multiplier" => {
                    cli.sigma_multiplier = Some(value.parse().map_err(|_| number("a number"))?)
                }
                "--threads" => cli.threads = Some(value.parse().map_err(|_| number("a count"))?),
                "--seed" => cli.seed = Some(value.parse().map_err(|_| number("a seed"))?),
                "--steps" => cli.max_steps = Some(value.parse().map_err(|_| number("a count"))?),
                "--output-dir" => cli.output_dir = Some(PathBuf::from(value)),
                _ => return Err(format!("unknown option {flag}\n\n{USAGE}")),
            }
        }
        cli.task = task.ok_or_else(|| format!("--task is required\n\n{USAGE}"))?;
        shm_types::validate_prefix(&cli.prefix).map_err(|e| format!("--prefix: {e}"))?;
        Ok(cli)
    }

    /// Applies the overrides to `config`.
    pub fn apply(&self, config: &mut EstimatorConfig) {
        if let Some(n) = self.particles {
            config.particles = n;
        }
        if let Some(m) = self.sigma_multiplier {
            config.sigma_multiplier = m;
        }
        if let Some(n) = self.threads {
            config.threads = n;
        }
        if let Some(seed) = self.seed {
            config.seed = seed;
        }
        if let Some(dir) = &self.output_dir {
            config.output_dir = dir.clone();
        }
    }

    /// Checks `config` after [`Self::apply`] by the estimator's own rules
    /// ([`EstimatorConfig::check`]). A field out of range that one of the flags set is named by
    /// that flag and its value; any other is named as its `[estimator]` field, in the
    /// configuration file if there is one.
    pub fn check(&self, config: &EstimatorConfig) -> Result<(), String> {
        let Err(e) = config.check() else {
            return Ok(());
        };
        let given = match e.field {
            "particles" => self.particles.map(|n| ("--particles", n.to_string())),
            "sigma_multiplier" => self
                .sigma_multiplier
                .map(|m| ("--sigma-multiplier", m.to_string())),
            "threads" => self.threads.map(|n| ("--threads", n.to_string())),
            _ => None,
        };
        Err(match (given, &self.config) {
            (Some((flag, value)), _) => format!("{flag} {value}: expected {}", e.expected),
            (None, Some(file)) => format!("{}: {e}", file.display()),
            (None, None) => e.to_string(),
        })
    }
}
