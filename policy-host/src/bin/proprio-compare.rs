//! `proprio-compare`: two evaluations of the same seeds compared episode by episode.

use std::path::Path;
use std::process::ExitCode;

use policy_host::cli::compare::CompareCli;
use policy_host::compare::{Evaluation, report};

fn main() -> ExitCode {
    policy_host::cli::main_of("proprio-compare", CompareCli::parse, run)
}

fn run(cli: CompareCli) -> Result<(), String> {
    let baseline = read(&cli.baseline, cli.baseline_method.as_deref())?;
    let candidate = read(&cli.candidate, cli.candidate_method.as_deref())?;
    let names = [&cli.baseline, &cli.candidate].map(|p| p.display().to_string());
    let text = report(&baseline, &candidate, [&names[0], &names[1]]);
    if let Some(path) = &cli.out {
        std::fs::write(path, &text).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    print!("{text}");
    Ok(())
}

fn read(path: &Path, method: Option<&str>) -> Result<Evaluation, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Evaluation::from_trace(&text, method).map_err(|e| format!("{}: {e}", path.display()))
}
