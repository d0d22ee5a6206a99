#!/bin/sh
# /init of the vcan-vm initramfs (runs under busybox sh as PID 1 inside the guest).
#
# Serial ports (wired by tools/vm/vcan-vm):
#   ttyS0  the job's stdin/stdout  -> host stdout
#   ttyS1  the job's stderr        -> host stderr
#   ttyS2  kernel console + this script's own messages -> .../console.log on the host
# The host's / is the 9p export "hostroot" (read-only); "results" is a small writable export
# holding job.sh (written by the host), and started/rc (written here).
# shellcheck shell=sh disable=SC2317

/bin/busybox mkdir -p /proc /sys /dev /sbin /usr/bin /usr/sbin
/bin/busybox --install -s
export PATH=/bin:/sbin:/usr/bin:/usr/sbin

mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev

log() { echo "vcan-vm-init: $*" >/dev/ttyS2; }

poweroff_now() {
    sync
    umount /newroot/tmp/.vcan-vm 2>/dev/null
    umount /res 2>/dev/null
    poweroff -f
    sleep 2
    echo o >/proc/sysrq-trigger
    sleep 10
}

fail() {
    log "FATAL: $*"
    [ -d /res ] && echo "$*" >/res/failed
    poweroff_now
}

# Kernel modules, in dependency order (computed on the host from modules.dep).
# A module that is built into this kernel is not in the list; a failure is logged, not fatal:
# the mount / ip link steps below fail loudly if something essential is missing.
while read -r m; do
    [ -n "$m" ] || continue
    insmod "/lib/modules/$m.ko" 2>/dev/ttyS2 || log "insmod $m failed (continuing)"
done </lib/modules/load-order

P9OPTS=trans=virtio,version=9p2000.L,msize=262144
mkdir -p /res /newroot
mount -t 9p -o "$P9OPTS" results /res || fail "cannot mount the results export (9p/virtio missing?)"
[ -f /res/config ] || fail "no /res/config"
# shellcheck source=/dev/null
. /res/config    # VCAN_IFACES, INTERACTIVE, OUT_TTY, ERR_TTY, MERGE, P9CACHE,
                 # RW_MOUNTS ("tag path" lines), KEEP_TMP (path lines)

mount -t 9p -o "$P9OPTS,ro,cache=${P9CACHE:-loose}" hostroot /newroot \
    || fail "cannot mount the host root export"

# Host directories under /tmp that must stay visible (a checkout or venv there): set them
# aside, put a fresh tmpfs on /tmp, and bind them back at their paths (still read-only).
echo "${KEEP_TMP:-}" | {
    k=0
    while read -r path; do
        [ -n "$path" ] || continue
        k=$((k + 1))
        mkdir -p "/keep/$k"
        mount -o bind "/newroot$path" "/keep/$k" || fail "cannot keep $path"
    done
}
mount -t tmpfs -o mode=1777 tmpfs /newroot/tmp || fail "cannot mount /tmp"
echo "${KEEP_TMP:-}" | {
    k=0
    while read -r path; do
        [ -n "$path" ] || continue
        k=$((k + 1))
        mkdir -p "/newroot$path"
        mount -o move "/keep/$k" "/newroot$path" || fail "cannot restore $path"
    done
}
mkdir -p /newroot/tmp/.vcan-vm
mount -o bind /res /newroot/tmp/.vcan-vm || fail "cannot bind the results export"
mount -t proc proc /newroot/proc || fail "cannot mount /proc"
mount -t sysfs sysfs /newroot/sys || fail "cannot mount /sys"
mount -t devtmpfs devtmpfs /newroot/dev || fail "cannot mount /dev"
mkdir -p /newroot/dev/pts /newroot/dev/shm
mount -t devpts -o newinstance,ptmxmode=0666 devpts /newroot/dev/pts
mount -t tmpfs -o mode=1777 tmpfs /newroot/dev/shm
[ -d /newroot/run ] && mount -t tmpfs -o mode=0755 tmpfs /newroot/run

echo "${RW_MOUNTS:-}" | while read -r tag path; do
    [ -n "$tag" ] || continue
    mkdir -p "/newroot$path" 2>/dev/null   # only possible (and needed) under /tmp
    mount -t 9p -o "$P9OPTS" "$tag" "/newroot$path" || fail "cannot mount writable $path"
done

hostname vcan-vm
ip link set lo up
for ifc in ${VCAN_IFACES:-vcan0}; do
    # busybox ip first; the host's iproute2 (inside the chroot) as a fallback.
    ip link add dev "$ifc" type vcan 2>/dev/ttyS2 \
        || chroot /newroot ip link add dev "$ifc" type vcan 2>/dev/ttyS2 \
        || fail "cannot create $ifc (vcan module missing?)"
    ip link set "$ifc" up || fail "cannot bring $ifc up"
done

# The job's stdout/stderr are ttys only where the host's are (OUT_TTY/ERR_TTY); otherwise they
# are pipes, so that programs behave as they would on the host (no colours, no tty probing).
# No CR/LF translation: the host gets the bytes as written (a host terminal, even in QEMU's
# raw mode, keeps its own output processing).
stty -F /dev/ttyS0 -onlcr
stty -F /dev/ttyS1 -onlcr
out=/dev/ttyS0 err=/dev/ttyS1 pumps=
if [ "${OUT_TTY:-0}" != 1 ]; then
    mkfifo /job.out
    cat /job.out >/dev/ttyS0 &
    pumps="$pumps $!" out=/job.out
fi
if [ "${MERGE:-0}" = 1 ]; then
    err=$out
elif [ "${ERR_TTY:-0}" != 1 ]; then
    mkfifo /job.err
    cat /job.err >/dev/ttyS1 &
    pumps="$pumps $!" err=/job.err
fi

echo started >/res/started
log "running job"
if [ "${INTERACTIVE:-0}" = 1 ]; then
    setsid -c chroot /newroot /bin/bash /tmp/.vcan-vm/job.sh </dev/ttyS0 >"$out" 2>"$err"
else
    chroot /newroot /bin/bash /tmp/.vcan-vm/job.sh </dev/null >"$out" 2>"$err"
fi
rc=$?
echo "$rc" >/res/rc.tmp && mv /res/rc.tmp /res/rc
log "job exited with $rc"
# Let the pumps drain; give up after ~3 s (a background process of the job may hold the pipe).
n=0
while [ -n "$pumps" ] && [ "$n" -lt 30 ]; do
    alive=
    for p in $pumps; do kill -0 "$p" 2>/dev/null && alive="$alive $p"; done
    pumps=$alive
    [ -n "$pumps" ] && sleep 0.1
    n=$((n + 1))
done
poweroff_now
