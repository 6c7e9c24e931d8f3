//! The baseline: cyclictest from Debian's rt-tests, pinned like rt-loop, at rt-loop's period,
//! under the same load. Its latency histogram (µs buckets) becomes an HDR histogram.

use std::process::Command;

use hdrhistogram::Histogram;

/// Largest latency cyclictest's histogram keeps, in µs; longer ones count in its overflow.
const HISTOGRAM_US: u32 = 100_000;

/// Runs cyclictest for `seconds` on `core` at SCHED_FIFO `priority` with `interval_us`.
pub fn run(
    seconds: u64,
    core: usize,
    priority: i32,
    interval_us: u64,
) -> Result<(Histogram<u64>, String), String> {
    let args = [
        "-m".to_string(),
        "-q".to_string(),
        format!("-a{core}"),
        "-t1".to_string(),
        format!("-p{priority}"),
        format!("-i{interval_us}"),
        format!("-D{seconds}"),
        format!("-h{HISTOGRAM_US}"),
    ];
    let command = format!("cyclictest {}", args.join(" "));
    let out = Command::new("cyclictest")
        .args(&args)
        .output()
        .map_err(|e| format!("cannot run cyclictest ({e}): install Debian's rt-tests"))?;
    if !out.status.success() {
        return Err(format!(
            "{command} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    Ok((parse(&String::from_utf8_lossy(&out.stdout))?, command))
}

/// Reads cyclictest's `-h` output: lines `latency_us count` for thread 0, then summary lines
/// starting with `#` (including `# Histogram Overflows`).
pub fn parse(output: &str) -> Result<Histogram<u64>, String> {
    let mut histogram = ipc::histogram::new_ns();
    let mut buckets = 0;
    for line in output.lines() {
        if line.starts_with('#') {
            if let Some(rest) = line.strip_prefix("# Max Latencies:") {
                // Overflows are recorded at their maximum so the tail is not lost.
                let overflows = overflow_count(output);
                if overflows > 0
                    && let Some(max) = rest
                        .split_whitespace()
                        .next()
                        .and_then(|v| v.parse::<u64>().ok())
                {
                    histogram.saturating_record_n(max * 1000, overflows);
                }
            }
            continue;
        }
        let mut fields = line.split_whitespace();
        let (Some(latency), Some(count)) = (fields.next(), fields.next()) else {
            continue;
        };
        let (Ok(latency_us), Ok(count)) = (latency.parse::<u64>(), count.parse::<u64>()) else {
            continue;
        };
        buckets += 1;
        if count > 0 {
            histogram.saturating_record_n(latency_us.max(1) * 1000, count);
        }
    }
    if buckets == 0 {
        return Err("cyclictest printed no histogram".to_string());
    }
    Ok(histogram)
}

fn overflow_count(output: &str) -> u64 {
    output
        .lines()
        .find_map(|l| l.strip_prefix("# Histogram Overflows:"))
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_histogram_and_its_overflows() {
        let output = "000000 000000\n000001 000010\n000002 000005\n000050 000001\n\
                      # Total: 000000017\n# Min Latencies: 00001\n# Avg Latencies: 00002\n\
                      # Max Latencies: 200000\n# Histogram Overflows: 00001\n";
        let h = parse(output).unwrap();
        assert_eq!(h.len(), 17);
        assert_eq!(h.value_at_quantile(0.5) / 1000, 1);
        assert!(h.max() >= 199_000_000 && h.max() <= 201_000_000);
    }

    #[test]
    fn output_without_a_histogram_is_an_error() {
        assert!(parse("# nothing\n").is_err());
    }
}
