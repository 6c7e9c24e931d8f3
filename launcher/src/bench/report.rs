//! The benchmark's outputs: percentiles read back from the `.hgrm` files, the standard
//! HdrHistogram latency-by-percentile plots as PNG, the host facts, and the Markdown report.

use std::path::{Path, PathBuf};

use policy_host::plot::{Chart, Scale, Series};

/// Percentiles of one histogram file (µs).
#[derive(Clone, Debug, PartialEq)]
pub struct Percentiles {
    /// Samples.
    pub count: u64,
    /// p50, p99, p99.9, p99.99.
    pub p: [f64; 4],
    /// Maximum.
    pub max: f64,
    /// (1 / (1 − percentile), value) of every line, for the plot.
    pub curve: Vec<(f64, f64)>,
}

/// Reads a `.hgrm` percentile distribution as written by `ipc::histogram::write_hgrm`.
pub fn read_hgrm(path: &Path) -> Result<Percentiles, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut rows = Vec::new();
    let (mut max, mut count) = (f64::NAN, 0);
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("#[Max") {
            let field = |name: &str| {
                rest.split(',')
                    .find(|f| f.contains(name))
                    .and_then(|f| f.split('=').nth(1))
                    .map(|v| v.trim().trim_end_matches(']').trim().to_string())
            };
            max = field("=").and_then(|v| v.parse().ok()).unwrap_or(f64::NAN);
            count = field("Total count")
                .and_then(|v| v.parse().ok())
                .unwrap_or(0);
            continue;
        }
        let fields: Vec<f64> = line
            .split_whitespace()
            .filter_map(|f| f.parse().ok())
            .collect();
        if fields.len() >= 3 {
            rows.push((fields[1], fields[0]));
        }
    }
    if rows.is_empty() {
        return Err(format!("{}: no samples", path.display()));
    }
    let at = |q: f64| {
        rows.iter()
            .find(|(quantile, _)| *quantile >= q)
            .map_or(max, |r| r.1)
    };
    let curve = rows
        .iter()
        .filter(|(q, _)| *q < 1.0)
        .map(|&(q, v)| (1.0 / (1.0 - q), v))
        .collect();
    Ok(Percentiles {
        count,
        p: [at(0.5), at(0.99), at(0.999), at(0.9999)],
        max,
        curve,
    })
}

/// Writes the latency-by-percentile plot of `series` (name, percentiles) to `path`.
pub fn plot(path: &Path, title: &str, series: &[(&str, &Percentiles)]) -> Result<(), String> {
    let chart = Chart {
        title: title.to_string(),
        x_label: "percentile: 10 = p90, 100 = p99, 1000 = p99.9".to_string(),
        y_label: "latency (us)".to_string(),
        x_scale: Scale::Log,
        y_scale: Scale::Linear,
        series: series
            .iter()
            .map(|(name, p)| Series {
                name: name.to_string(),
                points: p.curve.clone(),
            })
            .collect(),
    };
    chart.save(path).map_err(|e| e.to_string())
}

/// What the host is.
#[derive(Clone, Debug)]
pub struct HostFacts {
    /// `uname -r`.
    pub kernel: String,
    /// PREEMPT_RT or not.
    pub real_time: bool,
    /// The isolation parameters on the kernel command line, or "none".
    pub isolation: String,
    /// CPU model and core count.
    pub cpu: String,
}

impl HostFacts {
    /// Reads them from /proc and /sys.
    pub fn read() -> Self {
        let read = |p: &str| std::fs::read_to_string(p).unwrap_or_default();
        let cmdline = read("/proc/cmdline");
        let isolation: Vec<&str> = cmdline
            .split_whitespace()
            .filter(|w| {
                ["isolcpus=", "nohz_full=", "rcu_nocbs=", "irqaffinity="]
                    .iter()
                    .any(|k| w.starts_with(k))
            })
            .collect();
        let model = read("/proc/cpuinfo")
            .lines()
            .find_map(|l| {
                l.strip_prefix("model name")
                    .map(|m| m.trim_start_matches([' ', '\t', ':']).to_string())
            })
            .unwrap_or_else(|| "unknown CPU".to_string());
        Self {
            kernel: read("/proc/sys/kernel/osrelease").trim().to_string(),
            real_time: read("/sys/kernel/realtime").trim() == "1"
                || read("/proc/sys/kernel/version").contains("PREEMPT_RT"),
            isolation: if isolation.is_empty() {
                "none".to_string()
            } else {
                isolation.join(" ")
            },
            cpu: format!("{model}, {} cores", super::load::num_cores()),
        }
    }
}

/// One row of the report.
pub struct Row {
    /// What was measured.
    pub name: String,
    /// Its file.
    pub file: PathBuf,
    /// Its percentiles.
    pub percentiles: Percentiles,
}

/// Everything the report says.
pub struct Report<'a> {
    /// The rows.
    pub rows: &'a [Row],
    /// Host facts.
    pub host: &'a HostFacts,
    /// How the run was set up (duration, load, pinning).
    pub setup: &'a [String],
    /// rt-loop's and the bridge's summary lines (deadline misses, counters).
    pub summaries: &'a [String],
    /// Period jitter / cyclictest: (p99 ratio, p99.9 ratio, max ratio).
    pub ratio: Option<(f64, f64, f64)>,
}

/// The Markdown report.
pub fn markdown(r: &Report<'_>) -> String {
    let mut out = String::from("# proprio latency benchmark\n\n## Host\n\n");
    out += &format!(
        "- kernel: {} ({})\n- isolation: {}\n- CPU: {}\n",
        r.host.kernel,
        if r.host.real_time {
            "PREEMPT_RT"
        } else {
            "not real-time"
        },
        r.host.isolation,
        r.host.cpu
    );
    out += "\n## Setup\n\n";
    for line in r.setup {
        out += &format!("- {line}\n");
    }
    out += "\n## Latencies (µs)\n\n| histogram | samples | p50 | p99 | p99.9 | p99.99 | max | file |\n|---|---|---|---|---|---|---|---|\n";
    for row in r.rows {
        let p = &row.percentiles;
        out += &format!(
            "| {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | `{}` |\n",
            row.name,
            p.count,
            p.p[0],
            p.p[1],
            p.p[2],
            p.p[3],
            p.max,
            row.file
                .file_name()
                .map_or_else(String::new, |f| f.to_string_lossy().to_string())
        );
    }
    out += "\n## rt-loop's period jitter against cyclictest\n\n";
    match r.ratio {
        Some((p99, p999, max)) => {
            out += &format!(
                "proprio / cyclictest: p99 {p99:.2}×, p99.9 {p999:.2}×, max {max:.2}×. cyclictest's \
                 figure is the wake-up latency of a thread pinned and prioritised like rt-loop at the \
                 same period; rt-loop's is the deviation of its cycle start from the period.\n"
            );
        }
        None => out += "not measured\n",
    }
    out += "\n## Deadline misses and counters\n\n";
    for line in r.summaries {
        out += &format!("    {line}\n");
    }
    out
}
