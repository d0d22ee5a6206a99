"""The machine the figures were measured on."""

from __future__ import annotations

import contextlib
import os
import platform
import re
import subprocess
from pathlib import Path

from tools.bench.common import ROOT

BOOT_FLAG = re.compile(r"(nested_pvm|haltpoll|cpuidle|idle|isolcpus|nohz|sched_|mitigations)")


def machine() -> dict[str, str]:
    cpu = "unknown"
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break

    def read(path: str) -> str:
        try:
            return Path(path).read_text().strip()
        except OSError:
            return "n/a"

    versions = {}
    for mod in ("numpy", "scipy", "can", "canopen", "msgpack", "mcap"):
        with contextlib.suppress(Exception):
            versions[mod] = __import__(mod).__version__
    return {
        "cpu": cpu, "cores": str(os.cpu_count()), "kernel": platform.release(),
        "python": platform.python_version(),
        "packages": ", ".join(f"{k} {v}" for k, v in versions.items()),
        "cpuidle": read("/sys/devices/system/cpu/cpuidle/current_driver"),
        "clocksource": read("/sys/devices/system/clocksource/clocksource0/current_clocksource"),
        "load": read("/proc/loadavg"),
        "boot_flags": " ".join(f for f in read("/proc/cmdline").split() if BOOT_FLAG.match(f)),
        "rt_runtime_us": read("/proc/sys/kernel/sched_rt_runtime_us"),
        "git": subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"],
                              capture_output=True, text=True).stdout.strip(),
    }  # fmt: skip
