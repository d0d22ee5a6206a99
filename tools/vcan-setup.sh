#!/usr/bin/env bash
# Create and bring up a virtual CAN interface on a Linux host whose kernel has vcan
# (developer laptop, GitHub-Actions-like runner). Idempotent.
#
#   sudo tools/vcan-setup.sh [IFACE...]     create + up (default vcan0)
#   tools/vcan-setup.sh --check [IFACE...]  can the vcan tier run natively here? (changes nothing)
#
# --check exit status: 0 the interface(s) are up, or this user can create them now;
#                      1 the kernel has no CAN/vcan: use tools/vm/vcan-vm instead;
#                      2 possible, but needs root: run sudo tools/vcan-setup.sh.
# Setup exit status:   0 done; 1 the kernel has no CAN/vcan; 2 needs root / bad usage; 3 other.
set -euo pipefail

say() { echo "vcan-setup: $*" >&2; }

check=0
ifaces=()
for a in "$@"; do
    case $a in
        --check) check=1 ;;
        -h | --help) sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        -*) say "unknown option $a"; exit 2 ;;
        *) ifaces+=("$a") ;;
    esac
done
[ ${#ifaces[@]} -gt 0 ] || ifaces=(vcan0)

IP=$(command -v ip || true)
[ -n "$IP" ] || { say "error: 'ip' not found (Debian package iproute2)"; exit 3; }

# AF_CAN is the first thing a kernel without CAN lacks (socket() fails with errno 97,
# EAFNOSUPPORT). Opening the socket also auto-loads can.ko/can-raw.ko where they exist.
af_can_error() {
    local py
    py=$(command -v python3 || true)
    [ -n "$py" ] || return 0   # cannot probe; the ip/modprobe steps below will tell
    "$py" - <<'EOF'
import errno, socket, sys
try:
    socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
except OSError as e:
    name = errno.errorcode.get(e.errno or 0, "?")
    print(f"AF_CAN socket: {e.strerror} (errno {e.errno}, {name})")
    sys.exit(1)
EOF
}

is_vcan() { "$IP" -d link show dev "$1" 2>/dev/null | grep -qw vcan; }
is_up() { "$IP" link show dev "$1" 2>/dev/null | head -1 | grep -q '[<,]UP[,>]'; }
exists() { "$IP" link show dev "$1" >/dev/null 2>&1; }

vcan_available() {  # module loaded, built in, or installed for the running kernel
    [ -d /sys/module/vcan ] && return 0
    grep -qs '/vcan\.ko' "/lib/modules/$(uname -r)/modules.builtin" && return 0
    if command -v modinfo >/dev/null; then modinfo vcan >/dev/null 2>&1 && return 0; fi
    find "/lib/modules/$(uname -r)" -name 'vcan.ko*' -print -quit 2>/dev/null | grep -q .
}

no_can() {
    say "error: this kernel ($(uname -r)) has no usable SocketCAN/vcan: $1"
    say "run the vcan tier in the VM instead: tools/vm/vcan-vm -- <command>  (see tools/vm/README.md)"
    exit 1
}

if err=$(af_can_error); then :; else no_can "$err"; fi

all_up=1
for i in "${ifaces[@]}"; do
    if exists "$i"; then
        is_vcan "$i" || is_up "$i" || { say "error: $i exists but is not a vcan interface"; exit 3; }
        is_up "$i" || all_up=0
    else
        all_up=0
    fi
done

if [ "$check" = 1 ]; then
    if [ "$all_up" = 1 ]; then say "ok: ${ifaces[*]} up"; exit 0; fi
    vcan_available || no_can "no vcan module for $(uname -r)"
    if [ "$(id -u)" -ne 0 ]; then
        say "vcan is available but creating ${ifaces[*]} needs root: sudo $0 ${ifaces[*]}"
        exit 2
    fi
    say "ok: ${ifaces[*]} can be created (run $0 ${ifaces[*]})"
    exit 0
fi

if [ "$all_up" = 1 ]; then say "${ifaces[*]} already up"; exit 0; fi
if [ "$(id -u)" -ne 0 ]; then say "error: needs root: sudo $0 ${ifaces[*]}"; exit 2; fi

if [ ! -d /sys/module/vcan ] && command -v modprobe >/dev/null; then
    # Not fatal by itself: vcan may be built in, and `ip link add` auto-loads it too.
    modprobe vcan 2>/dev/null || say "note: modprobe vcan failed (built in, or missing)"
fi

for i in "${ifaces[@]}"; do
    if ! exists "$i"; then
        if ! out=$("$IP" link add dev "$i" type vcan 2>&1); then
            vcan_available || no_can "ip link add $i type vcan: $out"
            say "error: ip link add dev $i type vcan: $out"
            exit 3
        fi
    fi
    "$IP" link set dev "$i" up
    say "$i up"
done
