#!/usr/bin/env bash
# Installs proprio: binaries, systemd units, configuration, models and task files.
#
#   deploy/install.sh [--root DIR] [--bin-dir DIR] [--no-user]
#
# --root DIR     install under DIR instead of / (packaging, tests); implies --no-user
# --bin-dir DIR  where the built binaries are [target/release]
# --no-user      do not create the `proprio` system user
#
# Layout: /opt/proprio/bin (binaries), /opt/proprio/share (task files, URDF, models, README),
# /etc/proprio/proprio.toml (the configuration; never overwritten once there, so edits survive a
# reinstall), /etc/systemd/system (units). Idempotent: running it twice
# changes nothing the second time. Run `systemctl daemon-reload` afterwards on a live system.
set -euo pipefail
cd "$(dirname "$0")/.."

root=/
bin_dir=target/release
make_user=yes
while [ $# -gt 0 ]; do
    case "$1" in
        --root) root="$2"; make_user=no; shift 2 ;;
        --bin-dir) bin_dir="$2"; shift 2 ;;
        --no-user) make_user=no; shift ;;
        -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
        *) echo "install.sh: unknown option $1" >&2; exit 2 ;;
    esac
done

binaries="proprio proprio-sim proprio-rt-loop proprio-estimator proprio-policy-host proprio-fri-bridge proprio-fake-kuka"
for b in $binaries; do
    [ -x "$bin_dir/$b" ] || { echo "install.sh: $bin_dir/$b is missing: run cargo build --release first" >&2; exit 1; }
done

opt="$root/opt/proprio"
etc="$root/etc/proprio"
units="$root/etc/systemd/system"
install -d "$opt/bin" "$opt/share/assets" "$opt/share/policy-host/models" "$etc" "$units"

changed=0
# Copies $1 to $2 only if the content differs (so a second run reports nothing).
put() {
    if ! cmp -s "$1" "$2"; then
        install -m "${3:-0644}" "$1" "$2"
        echo "installed $2"
        changed=1
    fi
}
# Copies $1 to $2 only if $2 does not exist: configuration the operator may have edited.
put_once() {
    if [ ! -e "$2" ]; then
        install -m 0644 "$1" "$2"
        echo "installed $2"
        changed=1
    fi
}

for b in $binaries; do put "$bin_dir/$b" "$opt/bin/$b" 0755; done
for f in assets/robots/*.urdf assets/tasks/*.toml; do
    install -d "$opt/share/$(dirname "$f")"
    put "$f" "$opt/share/$f"
done
for f in policy-host/models/*; do put "$f" "$opt/share/$f"; done
put README.md "$opt/share/README.md"
put_once deploy/proprio.example.toml "$etc/proprio.toml"
for f in deploy/systemd/*.service deploy/systemd/*.target; do put "$f" "$units/$(basename "$f")"; done

if [ "$make_user" = yes ] && ! id proprio >/dev/null 2>&1; then
    useradd --system --no-create-home --home-dir /var/lib/proprio --shell /usr/sbin/nologin proprio
    echo "created the system user proprio"
    changed=1
fi
[ "$changed" = 1 ] || echo "install.sh: everything already in place"
