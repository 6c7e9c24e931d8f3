//! `proprio-compare`: two evaluations of the same seeds, episode by episode.

use std::path::PathBuf;

use super::Flags;

/// Command-line help.
pub const USAGE: &str = "usage: proprio-compare --baseline TRACE --candidate TRACE [options]

Compares two evaluations from their decision traces (proprio-eval --trace): each side's
success rate with its 95% Wilson interval; on the seeds both ran, the seeds gained and lost and
the exact McNemar test; the unpaired two-proportion z. Traces of runs split over seeds may be
concatenated first (cat a.csv b.csv > all.csv): repeated header lines are skipped, a seed that
appears twice is refused.

options:
  --baseline FILE            the trace to compare against, required
  --candidate FILE           the trace of the change, required
  --baseline-method NAME     the method to read from the baseline: proposed, DQN+MLE,
                             \"random controllers\", \"scripted sequence\" or
                             \"proposed then script\" [its only one]
  --candidate-method NAME    the method to read from the candidate [its only one]
  --out FILE                 write the comparison here as well as to standard output";

/// What the command line says.
pub struct CompareCli {
    /// The baseline's trace.
    pub baseline: PathBuf,
    /// The candidate's trace.
    pub candidate: PathBuf,
    /// The baseline's method, if the trace holds several.
    pub baseline_method: Option<String>,
    /// The candidate's method, if the trace holds several.
    pub candidate_method: Option<String>,
    /// Where the comparison goes.
    pub out: Option<PathBuf>,
}

impl CompareCli {
    /// Parses the arguments (without the program name).
    pub fn parse(args: &[String]) -> Result<Self, String> {
        let flags = Flags::parse(
            args,
            &[
                "--baseline",
                "--candidate",
                "--baseline-method",
                "--candidate-method",
                "--out",
            ],
            USAGE,
        )?;
        Ok(Self {
            baseline: flags.required_path("--baseline")?,
            candidate: flags.required_path("--candidate")?,
            baseline_method: flags.optional("--baseline-method")?,
            candidate_method: flags.optional("--candidate-method")?,
            out: flags.optional("--out")?,
        })
    }
}
