//! What the `proprio` end-to-end tests share: running the binary from the repository root and
//! picking a free UDP port for the FRI bridge.

use std::path::{Path, PathBuf};
use std::process::Command;

/// A UDP port on loopback nobody is bound to at the moment.
pub fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("a free UDP port")
        .port()
}

/// Runs `proprio ARGS --output-dir OUTPUT` from the repository root (the other process binaries
/// are built beside it by `cargo test --workspace`); panics with both streams unless it
/// succeeds, else returns its standard output.
pub fn run_proprio(args: &[&str], output: &Path) -> String {
    let repo_root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let run = Command::new(env!("CARGO_BIN_EXE_proprio"))
        .current_dir(repo_root)
        .args(args)
        .arg("--output-dir")
        .arg(output)
        .output()
        .expect("proprio starts");
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    assert!(
        run.status.success(),
        "proprio {} failed:\n{stdout}\n{}",
        args.join(" "),
        String::from_utf8_lossy(&run.stderr)
    );
    stdout
}
