#!/usr/bin/env bash
# Install the Debian packages that tools/vm/vcan-vm needs (idempotent; for CI and developers).
#   qemu-system-x86  the VM (software emulation, TCG; no KVM needed)
#   busybox-static   the initramfs userland
#   can-utils        candump/cansend, used by the vcan tests inside the VM
#   kmod             modinfo/depmod (module dependency look-up); zstd, xz-utils: module decompression
#   cpio             initramfs packing
#   iproute2         `ip link add ... type vcan` inside the VM (the guest uses the host's /)
# Run as root (or via sudo). Only talks to the configured Debian mirror through apt-get.
set -euo pipefail

PKGS=(qemu-system-x86 busybox-static can-utils kmod zstd xz-utils cpio iproute2)

missing=()
for p in "${PKGS[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
        missing+=("$p")
    fi
done

if [ "${#missing[@]}" -eq 0 ]; then
    echo "install-deps: all present (${PKGS[*]})"
    exit 0
fi

SUDO=()
if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "install-deps: need root (or sudo) to install: ${missing[*]}" >&2; exit 1; }
    SUDO=(sudo)
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get update -q
"${SUDO[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
