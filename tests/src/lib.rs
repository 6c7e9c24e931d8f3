//! Helpers for the cross-process tests: finding the process binaries, isolating each test's
//! services under its own prefix, and stopping children when a test ends.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

/// The repository root.
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A shipped task file.
pub fn task_path(name: &str) -> PathBuf {
    repo_root().join("assets/tasks").join(name)
}

/// A process binary of the workspace, built by the same `cargo test --workspace` run: it sits in
/// the profile folder, one level above the test executable's `deps` folder. `cargo test -p
/// system-tests` alone does not build it, and finds whatever an earlier build left there: after
/// changing a process, run `cargo build --workspace` (or the whole suite) first.
pub fn binary(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("the test knows its own path");
    let profile_dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("test executables live in <target>/<profile>/deps");
    let path = profile_dir.join(name);
    assert!(
        path.exists(),
        "{} is missing: run the tests with `cargo test --workspace`, which builds every binary",
        path.display()
    );
    path
}

/// Runs `deploy/install.sh` into the scratch root `root` with the binaries of this build; panics
/// with its output when it fails, else returns its standard output.
pub fn install_into(root: &Path) -> String {
    let bin_dir = binary("proprio-rt-loop")
        .parent()
        .expect("binaries live in a folder")
        .to_path_buf();
    let out = Command::new("bash")
        .arg(repo_root().join("deploy/install.sh"))
        .arg("--root")
        .arg(root)
        .arg("--bin-dir")
        .arg(bin_dir)
        .output()
        .expect("bash runs");
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "install.sh failed:\n{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// A service prefix no other test (or running system) uses.
pub fn unique_prefix(label: &str) -> String {
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let prefix = format!("t{}x{n}{label}", std::process::id());
    prefix.chars().take(shm_types::MAX_PREFIX_LEN).collect()
}

/// A child process that is killed if the test ends before it exits.
pub struct ChildGuard {
    child: Option<Child>,
    name: String,
}

impl ChildGuard {
    /// Starts `binary` with `args`, its stderr captured.
    pub fn spawn(binary: &Path, args: &[&str]) -> Self {
        Self::spawn_in(binary, args, Path::new("."))
    }

    /// Starts `binary` with `args` in the working directory `dir`, its stderr captured.
    pub fn spawn_in(binary: &Path, args: &[&str], dir: &Path) -> Self {
        let child = Command::new(binary)
            .args(args)
            .current_dir(dir)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", binary.display()));
        Self {
            child: Some(child),
            name: binary.display().to_string(),
        }
    }

    /// Sends SIGTERM (a clean stop) and waits up to `timeout`; returns success and stderr.
    pub fn terminate(self, timeout: Duration) -> (bool, String) {
        if let Some(child) = &self.child {
            // SAFETY: kill with a valid pid and signal has no memory-safety preconditions.
            unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
        }
        self.wait(timeout)
    }

    /// Waits up to `timeout` for the child to exit; returns its success and its stderr.
    pub fn wait(mut self, timeout: Duration) -> (bool, String) {
        let mut child = self.child.take().expect("waited once");
        let start = Instant::now();
        loop {
            if let Some(status) = child.try_wait().expect("child status") {
                let output = child.wait_with_output().expect("child output");
                let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
                return (status.success(), stderr);
            }
            if start.elapsed() > timeout {
                let _ = child.kill();
                let output = child.wait_with_output().expect("child output");
                panic!(
                    "{} did not exit within {timeout:?}; stderr:\n{}",
                    self.name,
                    String::from_utf8_lossy(&output.stderr)
                );
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(child) = &mut self.child {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Polls `f` until it returns `Some`, or panics after `timeout` naming `what`.
pub fn poll_until<T>(timeout: Duration, what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let start = Instant::now();
    loop {
        if let Some(value) = f() {
            return value;
        }
        assert!(start.elapsed() < timeout, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_micros(100));
    }
}
