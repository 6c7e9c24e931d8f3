#!/usr/bin/env bash
# Boots a minimal Debian in a systemd-nspawn container, with systemd as PID 1, installs proprio
# into it with install.sh, starts proprio-sim.target (or proprio-hardware.target against the
# fake KUKA controller on the container's loopback), and checks what an operator would:
# every service comes up and stays up without restarts, stops cleanly on `systemctl stop`, and
# leaves no iceoryx2 shared memory behind. Needs root, systemd-nspawn (Debian: systemd-container)
# and, the first time, debootstrap and the Debian mirror.
#
#   deploy/nspawn-smoke.sh [--rootfs DIR] [--seconds N] [--bin-dir DIR] [--target sim|hardware]
#
# --rootfs DIR   the container's root; made by debootstrap if missing [/var/tmp/proprio-nspawn]
# --seconds N    how long the stack runs before it is stopped [45]
# --bin-dir DIR  the built binaries, passed to install.sh [target/release]
# --target T     sim: proprio-sim.target; hardware: proprio-hardware.target, the FRI bridge
#                talking to proprio-fake-kuka (a transient unit) over UDP on loopback [sim]
#
# Prints the container's report and exits 0 only if every check passed.
set -euo pipefail
cd "$(dirname "$0")/.."

rootfs=/var/tmp/proprio-nspawn
seconds=45
bin_dir=target/release
target=sim
while [ $# -gt 0 ]; do
    case "$1" in
        --rootfs) rootfs="$2"; shift 2 ;;
        --seconds) seconds="$2"; shift 2 ;;
        --bin-dir) bin_dir="$2"; shift 2 ;;
        --target) target="$2"; shift 2 ;;
        -h|--help) sed -n '2,18p' "$0"; exit 0 ;;
        *) echo "nspawn-smoke.sh: unknown option $1" >&2; exit 2 ;;
    esac
done
case "$seconds" in ''|*[!0-9]*) echo "nspawn-smoke.sh: --seconds takes a whole number" >&2; exit 2 ;; esac
case "$target" in
    sim) hardware_unit=proprio-sim; robot_unit=""; start_robot=""; stop_robot="" ;;
    hardware)
        hardware_unit=proprio-fri-bridge
        robot_unit=fake-kuka
        # The robot controller: the fake KUKA sends to the bridge's port once the bridge is up.
        start_robot="sleep 2; systemd-run --unit=fake-kuka /opt/proprio/bin/proprio-fake-kuka --task /opt/proprio/share/assets/tasks/peg-in-hole-guarded.toml --active forever"
        stop_robot="systemctl stop fake-kuka" ;;
    *) echo "nspawn-smoke.sh: --target is sim or hardware" >&2; exit 2 ;;
esac
[ "$(id -u)" = 0 ] || { echo "nspawn-smoke.sh: run as root" >&2; exit 1; }
command -v systemd-nspawn >/dev/null || { echo "nspawn-smoke.sh: systemd-nspawn is missing (apt install systemd-container)" >&2; exit 1; }

if [ ! -x "$rootfs/lib/systemd/systemd" ]; then
    command -v debootstrap >/dev/null || { echo "nspawn-smoke.sh: debootstrap is missing (apt install debootstrap)" >&2; exit 1; }
    echo "nspawn-smoke.sh: making a minimal Debian in $rootfs"
    debootstrap --variant=minbase --include=systemd,systemd-sysv,dbus bookworm "$rootfs" \
        http://deb.debian.org/debian >"$rootfs.debootstrap.log" 2>&1 \
        || { echo "nspawn-smoke.sh: debootstrap failed, see $rootfs.debootstrap.log" >&2; exit 1; }
fi

bash deploy/install.sh --root "$rootfs" --bin-dir "$bin_dir" >/dev/null
chroot "$rootfs" id proprio >/dev/null 2>&1 \
    || chroot "$rootfs" useradd --system --no-create-home --home-dir /var/lib/proprio \
        --shell /usr/sbin/nologin proprio
echo proprio-smoke >"$rootfs/etc/hostname"

# What runs inside, at boot, as a oneshot unit after multi-user.target.
cat >"$rootfs/root/proprio-smoke.sh" <<EOF
#!/bin/bash
exec >/root/proprio-smoke.report 2>&1
services="$hardware_unit proprio-rt-loop proprio-estimator proprio-policy-host"
check() { if [ "\$2" = "\$3" ]; then echo "ok   \$1: \$2"; else echo "FAIL \$1: \$2, expected \$3"; fi; }
echo "PID 1 is \$(cat /proc/1/comm)"
systemctl start proprio-$target.target
$start_robot
sleep $seconds
for s in \$services; do
    check "\$s running after ${seconds} s" "\$(systemctl show -P SubState \$s)" running
    check "\$s restarts" "\$(systemctl show -P NRestarts \$s)" 0
done
[ -n "$robot_unit" ] && check "$robot_unit running after ${seconds} s" \
    "\$(systemctl show -P SubState $robot_unit)" running
systemctl stop proprio-$target.target
# The target stops before its services: wait for them.
for _ in \$(seq 60); do
    busy=0
    for s in \$services; do
        case "\$(systemctl show -P ActiveState \$s)" in inactive|failed) ;; *) busy=1 ;; esac
    done
    [ \$busy = 0 ] && break
    sleep 0.5
done
for s in \$services; do
    check "\$s after stop" "\$(systemctl show -P ActiveState \$s)" inactive
    check "\$s result" "\$(systemctl show -P Result \$s)" success
done
$stop_robot
# iceoryx2's one global management segment may stay; no service, port or node may.
check "iceoryx2 segments left in /dev/shm" \
    "\$(ls /dev/shm | grep '^iox2_' | grep -vc 'global_mgmt\$' || true)" 0
# A node's files must go; iceoryx2 (0.9) leaves each node's directory behind, empty.
check "iceoryx2 node files left in /tmp/iceoryx2" \
    "\$(find /tmp/iceoryx2/nodes -type f 2>/dev/null | wc -l)" 0
check "iceoryx2 service files left in /tmp/iceoryx2" \
    "\$(find /tmp/iceoryx2/services -type f 2>/dev/null | wc -l)" 0
echo "(empty node directories: \$(find /tmp/iceoryx2/nodes -mindepth 1 -type d -empty 2>/dev/null | wc -l))"
echo "--- the services' own summaries"
journalctl --no-pager -o cat -u $hardware_unit -u proprio-rt-loop -u proprio-estimator \
    -u proprio-policy-host ${robot_unit:+-u $robot_unit} \
    | grep -E 'stopped|cycles|beliefs|choices|latency|p50|session|commanded' | tail -24
systemctl poweroff
EOF
chmod +x "$rootfs/root/proprio-smoke.sh"
cat >"$rootfs/etc/systemd/system/proprio-smoke.service" <<'EOF'
[Unit]
Description=proprio smoke test under systemd
After=multi-user.target
[Service]
Type=oneshot
ExecStart=/root/proprio-smoke.sh
[Install]
WantedBy=multi-user.target
EOF
install -d "$rootfs/etc/systemd/system/multi-user.target.wants"
ln -sf /etc/systemd/system/proprio-smoke.service \
    "$rootfs/etc/systemd/system/multi-user.target.wants/proprio-smoke.service"
rm -f "$rootfs/root/proprio-smoke.report"

# --register=no and --keep-unit: the host need not run systemd or machined itself.
# CAP_IPC_LOCK stays in the container's bounding set, so that the units can grant it.
timeout $((seconds + 120)) systemd-nspawn --quiet --directory="$rootfs" --boot --register=no \
    --keep-unit --capability=CAP_IPC_LOCK --console=pipe >"$rootfs.boot.log" 2>&1 || true

report="$rootfs/root/proprio-smoke.report"
[ -f "$report" ] || { echo "nspawn-smoke.sh: the container wrote no report, see $rootfs.boot.log" >&2; exit 1; }
cat "$report"
if grep -q '^FAIL' "$report" || ! grep -q '^ok' "$report"; then
    echo "nspawn-smoke.sh: FAILED" >&2
    exit 1
fi
echo "nspawn-smoke.sh: all checks passed"
