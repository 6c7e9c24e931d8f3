//! The deployment: `deploy/install.sh` into a scratch root, and every systemd unit through
//! `systemd-analyze verify` against that root (so the binaries the units name must really be
//! there). Needs systemd-analyze (Debian's `systemd` package; `.ci/run` installs it if missing).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use system_tests::{install_into, repo_root};

fn scratch_root(label: &str) -> PathBuf {
    let root = std::env::temp_dir().join(format!("proprio-deploy-{label}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    root
}

fn verify(root: &Path, unit: &str) -> Output {
    Command::new("systemd-analyze")
        .arg("verify")
        .arg(format!("--root={}", root.display()))
        .arg(unit)
        .output()
        .expect("systemd-analyze is installed (Debian package `systemd`)")
}

fn units() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(repo_root().join("deploy/systemd"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".service") || n.ends_with(".target"))
        .collect();
    names.sort();
    names
}

#[test]
fn every_unit_passes_systemd_analyze_verify() {
    let root = scratch_root("verify");
    install_into(&root);
    // The host's own units (sysinit.target, network-online.target, ...) seen from the root.
    std::fs::create_dir_all(root.join("usr/lib/systemd")).unwrap();
    std::os::unix::fs::symlink(
        "/usr/lib/systemd/system",
        root.join("usr/lib/systemd/system"),
    )
    .unwrap();
    let names = units();
    assert_eq!(names.len(), 7, "{names:?}");
    for unit in &names {
        let out = verify(&root, unit);
        assert!(
            out.status.success(),
            "{unit}:\n{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    // The check can fail: a unit naming a binary that is not installed does.
    let good =
        std::fs::read_to_string(root.join("etc/systemd/system/proprio-rt-loop.service")).unwrap();
    let broken = good.replace(
        "/opt/proprio/bin/proprio-rt-loop",
        "/opt/proprio/bin/missing",
    );
    std::fs::write(
        root.join("etc/systemd/system/proprio-broken.service"),
        broken,
    )
    .unwrap();
    assert!(!verify(&root, "proprio-broken.service").status.success());
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn install_is_idempotent_and_keeps_an_edited_configuration() {
    let root = scratch_root("idem");
    let first = install_into(&root);
    assert!(first.contains("installed"), "{first}");
    for path in [
        "opt/proprio/bin/proprio-fri-bridge",
        "opt/proprio/share/assets/tasks/peg-in-hole.toml",
        "opt/proprio/share/assets/robots/iiwa7_r800.urdf",
        "opt/proprio/share/policy-host/models/peg-in-hole.onnx",
        "opt/proprio/share/assets/tasks/peg-in-hole-guarded.toml",
        "opt/proprio/share/policy-host/models/peg-in-hole-guarded.onnx",
        "etc/proprio/proprio.toml",
        "etc/systemd/system/proprio-sim.target",
    ] {
        assert!(root.join(path).exists(), "{path} not installed");
    }
    let config = root.join("etc/proprio/proprio.toml");
    let edited = format!(
        "{}\n# edited by the operator\n",
        std::fs::read_to_string(&config).unwrap()
    );
    std::fs::write(&config, &edited).unwrap();
    let second = install_into(&root);
    assert!(second.contains("everything already in place"), "{second}");
    assert_eq!(std::fs::read_to_string(&config).unwrap(), edited);
    let _ = std::fs::remove_dir_all(&root);
}
