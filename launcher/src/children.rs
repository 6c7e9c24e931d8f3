//! The processes of the system as children: started from the binaries beside this one, their
//! standard error written to log files, stopped in order with SIGTERM.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// Why a child could not be started or stopped cleanly.
#[derive(Debug, thiserror::Error)]
pub enum ChildError {
    /// The binary is not beside `proprio`.
    #[error("{0} is missing: build the whole workspace (`cargo build --release`)")]
    Missing(PathBuf),
    /// It could not be started, or its log not created.
    #[error("cannot start {name}: {source}")]
    Spawn {
        /// The process.
        name: String,
        /// The error.
        source: std::io::Error,
    },
    /// It exited on its own before it was asked to.
    #[error("{name} exited early ({status}); its log {log}:\n{tail}")]
    Early {
        /// The process.
        name: String,
        /// How it ended.
        status: ExitStatus,
        /// Its log file.
        log: PathBuf,
        /// The end of the log.
        tail: String,
    },
}

/// The folder of the running executable, where the workspace's other binaries are built.
pub fn binary_dir() -> PathBuf {
    std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| PathBuf::from("."))
}

/// One running process of the system.
pub struct Process {
    name: String,
    child: Option<Child>,
    log: PathBuf,
}

impl Process {
    /// Starts `name` from `dir` with `args`, its stderr (and stdout) into `logs/NAME.log`.
    pub fn start(dir: &Path, name: &str, args: &[String], logs: &Path) -> Result<Self, ChildError> {
        let binary = dir.join(name);
        if !binary.exists() {
            return Err(ChildError::Missing(binary));
        }
        let spawn_error = |source| ChildError::Spawn {
            name: name.into(),
            source,
        };
        let log = logs.join(format!("{name}.log"));
        let file = File::create(&log).map_err(spawn_error)?;
        let out = file.try_clone().map_err(spawn_error)?;
        let child = Command::new(&binary)
            .args(args)
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(file)
            .spawn()
            .map_err(spawn_error)?;
        Ok(Self {
            name: name.into(),
            child: Some(child),
            log,
        })
    }

    /// The process's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// An error if the process has exited although nobody asked it to.
    pub fn check_alive(&mut self) -> Result<(), ChildError> {
        let Some(child) = self.child.as_mut() else {
            return Ok(());
        };
        match child.try_wait() {
            Ok(Some(status)) => {
                self.child = None;
                Err(ChildError::Early {
                    name: self.name.clone(),
                    status,
                    log: self.log.clone(),
                    tail: tail(&self.log, 20),
                })
            }
            _ => Ok(()),
        }
    }

    /// SIGTERM, then up to `grace` for a clean exit, then SIGKILL. Returns whether it exited
    /// cleanly, and its log.
    pub fn stop(&mut self, grace: Duration) -> (bool, String) {
        let clean = match self.child.take() {
            None => false,
            Some(mut child) => {
                // SAFETY: kill with a child's pid and a valid signal has no memory-safety
                // preconditions.
                unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
                wait_or_kill(&mut child, grace)
            }
        };
        (
            clean,
            std::fs::read_to_string(&self.log).unwrap_or_default(),
        )
    }
}

fn wait_or_kill(child: &mut Child, grace: Duration) -> bool {
    let start = Instant::now();
    while start.elapsed() < grace {
        if let Ok(Some(status)) = child.try_wait() {
            return status.success();
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = child.kill();
    let _ = child.wait();
    false
}

impl Drop for Process {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            // SAFETY: as in `stop`.
            unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
            wait_or_kill(&mut child, Duration::from_secs(3));
        }
    }
}

/// The last `lines` lines of a log file.
pub fn tail(path: &Path, lines: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let all: Vec<&str> = text.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}
