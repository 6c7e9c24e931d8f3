#!/usr/bin/env bash
# Prepares a real-time host for proprio. Without --apply it only reports what it would change;
# with --apply it makes each change, and running it again changes nothing (every step checks
# first). Run as root.
#
#   deploy/setup-host.sh [--apply] [--rt-cores LIST]
#
# --rt-cores LIST   the cores for rt-loop and the FRI bridge, isolated from the scheduler, the
#                   timer tick, RCU callbacks and interrupts [the last core]
#
# Steps:
#  1. PREEMPT_RT kernel: checked only (install one, e.g. Debian's linux-image-rt-amd64).
#  2. Boot parameters isolcpus, nohz_full, rcu_nocbs (the RT cores) and irqaffinity (the
#     others), added to GRUB_CMDLINE_LINUX in /etc/default/grub; takes effect after update-grub
#     and a reboot.
#  3. The system user and group `proprio`, and its limits (rtprio 95, memlock unlimited) in
#     /etc/security/limits.d/99-proprio.conf (for shells; the units set LimitRTPRIO= themselves).
#  4. /dev/cpu_dma_latency writable by the group (udev rule), so a process can hold the CPU out of
#     deep C-states.
#  5. iceoryx2's root path /tmp/iceoryx2 and /dev/shm, kept across reboots by tmpfiles.d.
set -euo pipefail

apply=no
rt_cores=""
while [ $# -gt 0 ]; do
    case "$1" in
        --apply) apply=yes; shift ;;
        --rt-cores) rt_cores="$2"; shift 2 ;;
        -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
        *) echo "setup-host.sh: unknown option $1" >&2; exit 2 ;;
    esac
done
cores=$(nproc --all)
[ -n "$rt_cores" ] || rt_cores=$((cores - 1))
# The other cores take the interrupts.
others=$(seq 0 $((cores - 1)) | grep -vxF -f <(echo "$rt_cores" | tr ',' '\n') | paste -sd, -)
[ -n "$others" ] || { echo "setup-host.sh: no core left for interrupts and the rest" >&2; exit 1; }

todo=0
step() { # $1 = description; the rest = the command that makes the change
    local what="$1"; shift
    if [ "$apply" = yes ]; then
        "$@"
        echo "done:    $what"
    else
        echo "to do:   $what"
    fi
    todo=1
}
ok() { echo "ok:      $1"; }

# 1. Kernel.
if [ "$(cat /sys/kernel/realtime 2>/dev/null)" = 1 ] || uname -v | grep -q PREEMPT_RT; then
    ok "PREEMPT_RT kernel ($(uname -r))"
else
    echo "missing: PREEMPT_RT kernel (running $(uname -r)); install one, e.g. apt install linux-image-rt-amd64"
fi

# 2. Boot parameters.
wanted="isolcpus=$rt_cores nohz_full=$rt_cores rcu_nocbs=$rt_cores irqaffinity=$others"
add_boot_params() {
    local grub=/etc/default/grub line
    line=$(grep -E '^GRUB_CMDLINE_LINUX=' "$grub" | sed -E 's/^GRUB_CMDLINE_LINUX="(.*)"$/\1/')
    for p in $wanted; do
        line=$(echo "$line" | sed -E "s/(^| )${p%%=*}=[^ ]*//g")
        line="$line $p"
    done
    line=$(echo "$line" | sed -E 's/^ +//')
    sed -i -E "s|^GRUB_CMDLINE_LINUX=.*|GRUB_CMDLINE_LINUX=\"$line\"|" "$grub"
    if command -v update-grub >/dev/null; then
        update-grub
    else
        echo "note:    no update-grub here: regenerate the boot loader's configuration yourself"
    fi
}
missing_params=""
for p in $wanted; do grep -qw -- "$p" /proc/cmdline || missing_params="$missing_params $p"; done
if [ -z "$missing_params" ]; then
    ok "boot parameters: $wanted"
elif [ -f /etc/default/grub ] && grep -q -- "$(echo "$wanted" | cut -d' ' -f1)" /etc/default/grub \
        && grep -q -- "irqaffinity=$others" /etc/default/grub; then
    echo "pending: boot parameters are in /etc/default/grub; reboot to apply:$missing_params"
elif [ -f /etc/default/grub ]; then
    step "boot parameters$missing_params in /etc/default/grub (then reboot)" add_boot_params
else
    echo "missing: boot parameters$missing_params (no /etc/default/grub: add them to your boot loader)"
fi

# 3. User, group, limits.
if id proprio >/dev/null 2>&1; then
    ok "system user proprio"
else
    step "system user and group proprio" \
        useradd --system --user-group --no-create-home --home-dir /var/lib/proprio --shell /usr/sbin/nologin proprio
fi
limits=/etc/security/limits.d/99-proprio.conf
limits_text='@proprio - rtprio 95
@proprio - memlock unlimited'
if [ "$(cat "$limits" 2>/dev/null)" = "$limits_text" ]; then
    ok "limits in $limits"
else
    step "rtprio 95 and memlock unlimited for @proprio in $limits" \
        bash -c "install -d /etc/security/limits.d && printf '%s\n' '$limits_text' > $limits"
fi

# 4. /dev/cpu_dma_latency: the rule for later boots, the device's group for this one.
rule=/etc/udev/rules.d/99-proprio-cpu-dma-latency.rules
rule_text='KERNEL=="cpu_dma_latency", GROUP="proprio", MODE="0660"'
dma_group=$(stat -c %G /dev/cpu_dma_latency 2>/dev/null || echo none)
if [ "$(cat "$rule" 2>/dev/null)" = "$rule_text" ] && [ "$dma_group" = proprio ]; then
    ok "/dev/cpu_dma_latency for the group proprio ($rule)"
else
    step "/dev/cpu_dma_latency writable by the group proprio ($rule, and now)" \
        bash -c "install -d /etc/udev/rules.d && printf '%s\n' '$rule_text' > $rule && chgrp proprio /dev/cpu_dma_latency && chmod 0660 /dev/cpu_dma_latency"
fi

# 5. iceoryx2's root path.
tmpfiles=/etc/tmpfiles.d/proprio-iceoryx2.conf
tmpfiles_text='d /tmp/iceoryx2 1777 root root -'
if [ "$(cat "$tmpfiles" 2>/dev/null)" = "$tmpfiles_text" ] && [ -d /tmp/iceoryx2 ]; then
    ok "iceoryx2 root path /tmp/iceoryx2 ($tmpfiles)"
else
    step "iceoryx2 root path /tmp/iceoryx2, kept by $tmpfiles" \
        bash -c "printf '%s\n' '$tmpfiles_text' > $tmpfiles && install -d -m 1777 /tmp/iceoryx2"
fi
if [ -d /dev/shm ] && [ -w /dev/shm ]; then ok "/dev/shm"; else echo "missing: a writable /dev/shm (tmpfs)"; fi

if [ "$todo" = 0 ]; then
    echo "setup-host.sh: nothing to change"
elif [ "$apply" = no ]; then
    echo "setup-host.sh: nothing changed; run with --apply to make the changes above"
fi
