//! HDR latency histograms, recorded without allocation, and written as standard `.hgrm`
//! percentile files (the HdrHistogram "percentile distribution" text format, values in µs).
//! Every process keeps its latencies this way.

use std::io::Write;
use std::path::Path;

use hdrhistogram::Histogram;

/// Largest value recorded (60 s); larger ones saturate, none is dropped.
const HIGHEST_NS: u64 = 60_000_000_000;

/// Significant decimal digits kept.
const SIGNIFICANT_DIGITS: u8 = 3;

/// Sub-buckets per bucket for 3 significant digits: the power of two ≥ 2 · 10³.
const SUB_BUCKETS: u32 = 2048;

/// An empty histogram of nanoseconds, 1 ns to 60 s, that never resizes (so never allocates)
/// while recording.
pub fn new_ns() -> Histogram<u64> {
    let mut h = Histogram::new_with_bounds(1, HIGHEST_NS, SIGNIFICANT_DIGITS)
        .expect("valid histogram bounds");
    h.auto(false);
    h
}

/// Records `value_ns`, saturating at the histogram's range. Allocation-free.
pub fn record(h: &mut Histogram<u64>, value_ns: u64) {
    h.saturating_record(value_ns.max(1));
}

/// p50, p99, p99.9, p99.99 and max of `h`, in µs.
pub fn percentiles_us(h: &Histogram<u64>) -> [f64; 5] {
    let us = |ns: u64| ns as f64 / 1e3;
    [
        us(h.value_at_quantile(0.5)),
        us(h.value_at_quantile(0.99)),
        us(h.value_at_quantile(0.999)),
        us(h.value_at_quantile(0.9999)),
        us(h.max()),
    ]
}

/// A one-line summary of `h`.
pub fn summary(name: &str, h: &Histogram<u64>) -> String {
    if h.is_empty() {
        return format!("{name}: no samples");
    }
    let [p50, p99, p999, p9999, max] = percentiles_us(h);
    format!(
        "{name}: n {} p50 {p50:.1} µs p99 {p99:.1} µs p99.9 {p999:.1} µs p99.99 {p9999:.1} µs max {max:.1} µs",
        h.len()
    )
}

/// Writes `h` as `<dir>/<file_name>`, creating `dir` first; returns the path written.
pub fn write_hgrm_in(
    dir: &Path,
    file_name: &str,
    h: &Histogram<u64>,
) -> std::io::Result<std::path::PathBuf> {
    std::fs::create_dir_all(dir)?;
    let path = dir.join(file_name);
    write_hgrm(&path, h)?;
    Ok(path)
}

/// [`write_hgrm_in`] at a process's exit: a failure is reported on stderr under `program`'s
/// name, and the process goes on to print its summary.
pub fn write_hgrm_or_report(program: &str, dir: &Path, file_name: &str, h: &Histogram<u64>) {
    if let Err(e) = write_hgrm_in(dir, file_name, h) {
        eprintln!(
            "{program}: cannot write {file_name} in {}: {e}",
            dir.display()
        );
    }
}

/// Writes `h` as a `.hgrm` percentile distribution, values in µs.
pub fn write_hgrm(path: &Path, h: &Histogram<u64>) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        out,
        "{:>12} {:>14} {:>10} {:>14}\n",
        "Value", "Percentile", "TotalCount", "1/(1-Percentile)"
    )?;
    let mut total = 0u64;
    if !h.is_empty() {
        for step in h.iter_quantiles(5) {
            total += step.count_since_last_iteration();
            let value_us = step.value_iterated_to() as f64 / 1e3;
            let quantile = step.quantile_iterated_to();
            if quantile < 1.0 {
                let inverse = 1.0 / (1.0 - quantile);
                writeln!(
                    out,
                    "{value_us:>12.3} {quantile:>14.12} {total:>10} {inverse:>14.2}"
                )?;
            } else {
                writeln!(out, "{value_us:>12.3} {quantile:>14.12} {total:>10}")?;
            }
        }
    }
    writeln!(
        out,
        "#[Mean    = {:>12.3}, StdDeviation   = {:>12.3}]",
        h.mean() / 1e3,
        h.stdev() / 1e3
    )?;
    writeln!(
        out,
        "#[Max     = {:>12.3}, Total count    = {:>12}]",
        h.max() as f64 / 1e3,
        h.len()
    )?;
    writeln!(
        out,
        "#[Buckets = {:>12}, SubBuckets     = {:>12}]",
        h.buckets(),
        SUB_BUCKETS
    )?;
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_hgrm_in_creates_the_folder_and_writes_the_distribution() {
        let root = std::env::temp_dir().join(format!("proprio-hgrm-{}", std::process::id()));
        let dir = root.join("nested/output");
        let mut h = new_ns();
        for v in [1_000, 2_000, 50_000] {
            record(&mut h, v);
        }
        let path = write_hgrm_in(&dir, "x.hgrm", &h).unwrap();
        assert_eq!(path, dir.join("x.hgrm"));
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("Percentile"), "{text}");
        assert!(text.contains("Total count    =            3]"), "{text}");
        // A file where the folder should be is an error, not a panic.
        let blocked = write_hgrm_in(&path, "y.hgrm", &h);
        assert!(blocked.is_err());
        std::fs::remove_dir_all(&root).unwrap();
    }
}
