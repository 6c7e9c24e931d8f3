//! `proprio doctor`: checks a host for what proprio needs and says what is missing: the
//! real-time kernel, core isolation, limits, permissions, the installation and its
//! configuration, and shared memory left behind by dead processes.
//!
//! Each check reads the system and reports; none changes anything (`deploy/setup-host.sh
//! --apply` and `deploy/install.sh` make the changes).

use std::path::{Path, PathBuf};

/// The outcome of one check.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// In place.
    Ok,
    /// Works, but not as a real-time deployment wants it.
    Warn,
    /// Missing: proprio will not run as deployed.
    Missing,
}

/// One line of the report.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Check {
    /// What was checked.
    pub what: &'static str,
    /// Its outcome.
    pub status: Status,
    /// What was found, and what to do.
    pub detail: String,
}

fn check(what: &'static str, status: Status, detail: impl Into<String>) -> Check {
    Check {
        what,
        status,
        detail: detail.into(),
    }
}

/// Where to look: `/` on a live host, a scratch root in tests.
#[derive(Clone, Debug)]
pub struct Host {
    /// Root of the installation's files (`/opt/proprio`, `/etc/proprio`, units).
    pub root: PathBuf,
    /// Service prefix whose shared memory is checked.
    pub prefix: String,
}

impl Host {
    fn path(&self, absolute: &str) -> PathBuf {
        self.root.join(absolute.trim_start_matches('/'))
    }
}

/// Runs every check.
pub fn examine(host: &Host) -> Vec<Check> {
    let mut checks = vec![kernel(), limit_rtprio(), limit_memlock()];
    checks.extend(isolation(&read("/proc/cmdline")));
    checks.extend([
        user(),
        writable("/dev/cpu_dma_latency", "permissions: /dev/cpu_dma_latency"),
        writable("/dev/shm", "permissions: /dev/shm"),
        writable("/tmp/iceoryx2", "permissions: iceoryx2 root /tmp/iceoryx2"),
        installation(host),
        configuration(host),
        stale_shared_memory(&host.prefix),
    ]);
    checks
}

fn read(path: &str) -> String {
    std::fs::read_to_string(path).unwrap_or_default()
}

fn kernel() -> Check {
    let release = read("/proc/sys/kernel/osrelease").trim().to_string();
    let rt = read("/sys/kernel/realtime").trim() == "1"
        || read("/proc/sys/kernel/version").contains("PREEMPT_RT");
    if rt {
        check("kernel", Status::Ok, format!("PREEMPT_RT ({release})"))
    } else {
        check(
            "kernel",
            Status::Missing,
            format!(
                "{release} is not PREEMPT_RT: install a real-time kernel (Debian: linux-image-rt-amd64)"
            ),
        )
    }
}

/// The isolation parameters on the kernel command line `cmdline`.
pub fn isolation(cmdline: &str) -> Vec<Check> {
    ["isolcpus", "nohz_full", "rcu_nocbs", "irqaffinity"]
        .into_iter()
        .map(|key| {
            let value = cmdline
                .split_whitespace()
                .find_map(|w| w.strip_prefix(key).and_then(|r| r.strip_prefix('=')));
            match value {
                Some(cores) => check("isolation", Status::Ok, format!("{key}={cores}")),
                None => check(
                    "isolation",
                    Status::Missing,
                    format!("no {key}= on the kernel command line: deploy/setup-host.sh --apply, then reboot"),
                ),
            }
        })
        .collect()
}

fn rlimit(resource: libc::__rlimit_resource_t) -> libc::rlim_t {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: `limit` is a valid, writable rlimit.
    unsafe { libc::getrlimit(resource, &mut limit) };
    limit.rlim_cur
}

fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions.
    unsafe { libc::geteuid() == 0 }
}

fn limit_rtprio() -> Check {
    let rtprio = rlimit(libc::RLIMIT_RTPRIO);
    if is_root() || rtprio >= 80 {
        check(
            "limits: rtprio",
            Status::Ok,
            format!("{rtprio}{}", if is_root() { " (root)" } else { "" }),
        )
    } else {
        check(
            "limits: rtprio",
            Status::Missing,
            format!(
                "{rtprio} for this user, SCHED_FIFO 80 needs 80 (the units set LimitRTPRIO=; for shells: deploy/setup-host.sh --apply)"
            ),
        )
    }
}

fn limit_memlock() -> Check {
    let memlock = rlimit(libc::RLIMIT_MEMLOCK);
    if is_root() || memlock == libc::RLIM_INFINITY {
        check("limits: memlock", Status::Ok, "unlimited")
    } else {
        check(
            "limits: memlock",
            Status::Missing,
            format!(
                "{memlock} bytes; mlockall needs unlimited (LimitMEMLOCK=infinity in the units)"
            ),
        )
    }
}

fn user() -> Check {
    if read("/etc/passwd")
        .lines()
        .any(|l| l.starts_with("proprio:"))
    {
        check("user", Status::Ok, "proprio")
    } else {
        check(
            "user",
            Status::Missing,
            "no system user proprio: deploy/setup-host.sh --apply",
        )
    }
}

fn writable(path: &str, what: &'static str) -> Check {
    let c_path = std::ffi::CString::new(path).expect("no NUL in the path");
    // SAFETY: a valid NUL-terminated path.
    let ok = unsafe { libc::access(c_path.as_ptr(), libc::W_OK) } == 0;
    if ok {
        check(what, Status::Ok, "writable")
    } else if Path::new(path).exists() {
        check(
            what,
            Status::Missing,
            format!("{path} is not writable by this user: deploy/setup-host.sh --apply"),
        )
    } else {
        check(
            what,
            Status::Missing,
            format!("{path} does not exist: deploy/setup-host.sh --apply"),
        )
    }
}

const BINARIES: [&str; 6] = [
    "proprio-sim",
    "proprio-fri-bridge",
    "proprio-rt-loop",
    "proprio-estimator",
    "proprio-policy-host",
    "proprio",
];

const UNITS: [&str; 7] = [
    "proprio-sim.service",
    "proprio-fri-bridge.service",
    "proprio-rt-loop.service",
    "proprio-estimator.service",
    "proprio-policy-host.service",
    "proprio-hardware.target",
    "proprio-sim.target",
];

fn installation(host: &Host) -> Check {
    let missing: Vec<String> = BINARIES
        .iter()
        .map(|b| format!("/opt/proprio/bin/{b}"))
        .chain(UNITS.iter().map(|u| format!("/etc/systemd/system/{u}")))
        .filter(|p| !host.path(p).exists())
        .collect();
    if missing.is_empty() {
        check("installation", Status::Ok, "binaries and units in place")
    } else {
        check(
            "installation",
            Status::Missing,
            format!(
                "{} missing (first: {}): deploy/install.sh",
                missing.len(),
                missing[0]
            ),
        )
    }
}

fn configuration(host: &Host) -> Check {
    let file = host.path("/etc/proprio/proprio.toml");
    if !file.exists() {
        return check(
            "configuration",
            Status::Missing,
            format!("{} missing: deploy/install.sh", file.display()),
        );
    }
    match validate_configuration(&file) {
        Ok(()) => check(
            "configuration",
            Status::Ok,
            format!("{} is valid", file.display()),
        ),
        Err(e) => check("configuration", Status::Missing, e),
    }
}

/// Every process's reading of the file: rt-loop's and the estimator's tables, and the options
/// the other processes' tables give, through their own parsers.
fn validate_configuration(file: &Path) -> Result<(), String> {
    rt_loop::config::RtConfig::load(file).map_err(|e| e.to_string())?;
    estimator::config::EstimatorConfig::load(file).map_err(|e| e.to_string())?;
    let config = ["--config".to_string(), file.to_string_lossy().to_string()];
    let options = |table: &str| ipc::options::expand(&config, &["system", table], false);
    let first_line = |table: &'static str| {
        move |e: String| format!("[{table}]: {}", e.lines().next().unwrap_or_default())
    };
    sim::process::SimConfig::from_args(&options("sim")?).map_err(first_line("sim"))?;
    fri::bridge::BridgeConfig::from_args(&options("fri_bridge")?)
        .map_err(first_line("fri_bridge"))?;
    policy_host::cli::host::HostCli::parse(&options("policy_host")?)
        .map_err(first_line("policy_host"))?;
    Ok(())
}

fn stale_shared_memory(prefix: &str) -> Check {
    let dead = ipc::inventory::dead_nodes();
    let services = ipc::inventory::services_under(prefix);
    match (dead, services) {
        (Ok(dead), _) if !dead.is_empty() => check(
            "stale shared memory",
            Status::Missing,
            format!(
                "{} dead iceoryx2 node(s) left by crashed processes ({}); start any proprio process to clean them up, or remove /tmp/iceoryx2 and /dev/shm/iox2_* with the stack stopped",
                dead.len(),
                dead.join(", ")
            ),
        ),
        (Ok(_), Ok(services)) if !services.is_empty() => check(
            "stale shared memory",
            Status::Warn,
            format!(
                "{} service(s) under `{prefix}` exist: fine while the stack runs, stale otherwise",
                services.len()
            ),
        ),
        (Ok(_), Ok(_)) => check(
            "stale shared memory",
            Status::Ok,
            "no dead nodes, no services",
        ),
        (Err(e), _) | (_, Err(e)) => check(
            "stale shared memory",
            Status::Missing,
            format!("cannot list iceoryx2 state: {e}"),
        ),
    }
}

/// The report as text, one line per check, and whether anything is missing.
pub fn report(checks: &[Check]) -> (String, bool) {
    let mut text = String::new();
    for c in checks {
        let tag = match c.status {
            Status::Ok => "ok     ",
            Status::Warn => "warn   ",
            Status::Missing => "MISSING",
        };
        text.push_str(&format!("{tag} {}: {}\n", c.what, c.detail));
    }
    let missing = checks.iter().any(|c| c.status == Status::Missing);
    (text, missing)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isolation_parameters_are_read_from_the_command_line() {
        let checks = isolation("BOOT_IMAGE=/vmlinuz ro isolcpus=2,3 nohz_full=2,3 quiet");
        let status: Vec<Status> = checks.iter().map(|c| c.status).collect();
        assert_eq!(
            status,
            [Status::Ok, Status::Ok, Status::Missing, Status::Missing]
        );
        assert_eq!(checks[0].detail, "isolcpus=2,3");
        assert!(checks[3].detail.contains("irqaffinity"));
    }

    #[test]
    fn an_empty_root_misses_the_installation_and_the_configuration() {
        let root =
            std::env::temp_dir().join(format!("proprio-doctor-empty-{}", std::process::id()));
        std::fs::create_dir_all(&root).unwrap();
        let host = Host {
            root: root.clone(),
            prefix: "doctortest".into(),
        };
        assert_eq!(installation(&host).status, Status::Missing);
        assert_eq!(configuration(&host).status, Status::Missing);
        std::fs::create_dir_all(root.join("etc/proprio")).unwrap();
        std::fs::write(
            root.join("etc/proprio/proprio.toml"),
            "[rt_loop]\nfifo_priority = 500\n",
        )
        .unwrap();
        let bad = configuration(&host);
        assert_eq!(bad.status, Status::Missing);
        assert!(bad.detail.contains("fifo_priority"), "{}", bad.detail);
        let _ = std::fs::remove_dir_all(&root);
    }
}
