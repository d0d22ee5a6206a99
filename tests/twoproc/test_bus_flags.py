"""The operator's bus flags and exits with two processes: ``-i/-c`` and python-can's
``CAN_INTERFACE``/``CAN_CHANNEL`` select the bus, none of them is exit 2, and a real-time run
with ``--no-rt`` and text output completes with exit 0 (it raised ``KeyError: 'scheduler'``).

Runs on both backends of conftest.py (udp_multicast in a private netns; SocketCAN vcan)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from .conftest import IN_VM, SEA_HIL, SLOW, Backend, write_config

# The host tiers run these on udp_multicast; under TCG their multi-second runs (and, for
# --no-rt, real time) would take minutes each and add nothing to the VM core set.
pytestmark = pytest.mark.vm_heavy

CAN_VARS = ("CAN_INTERFACE", "CAN_CHANNEL", "CAN_BITRATE", "CAN_CONFIG")


def interface_and_channel(backend: Backend) -> tuple[str, str]:
    interface, _, channel = backend.bus.partition(":")
    return interface, channel or "239.74.163.2"  # udp_multicast's default group


def sea_hil(
    backend: Backend, home: Path, *args: str, **env: str
) -> subprocess.CompletedProcess[str]:
    """``sea-hil ARGS`` in the backend's namespace with no python-can configuration but ``env``
    (HOME an empty folder: no ~/.canrc)."""
    clean = {k: v for k, v in os.environ.items() if k not in CAN_VARS}
    return subprocess.run([*backend.prefix, *SEA_HIL, *args], capture_output=True, text=True,
                          timeout=120 * SLOW, stdin=subprocess.DEVNULL,
                          env={**clean, "HOME": str(home), **env})  # fmt: skip


@pytest.fixture
def home(tmp_path: Path) -> Path:
    (tmp_path / "home").mkdir()
    return tmp_path / "home"


RUN = ("run", "--lockstep", "--no-log", "--duration", "0.2", "--json")


def test_interface_and_channel_flags_select_the_bus(backend: Backend, home: Path) -> None:
    interface, channel = interface_and_channel(backend)
    emu = backend.emulate("--lockstep")
    done = sea_hil(backend, home, *RUN, "-i", interface, "-c", channel)
    emu.stop()
    assert done.returncode == 0, done.stderr
    assert '"exit": "completed"' in done.stdout


def test_python_can_variables_select_the_bus(backend: Backend, home: Path) -> None:
    interface, channel = interface_and_channel(backend)
    emu = backend.emulate("--lockstep")
    done = sea_hil(backend, home, *RUN, CAN_INTERFACE=interface, CAN_CHANNEL=channel)
    emu.stop()
    assert done.returncode == 0, done.stderr
    assert '"exit": "completed"' in done.stdout


def test_no_bus_named_exits_2(backend: Backend, home: Path) -> None:
    done = sea_hil(backend, home, *RUN)
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith("sea-hil: error: no CAN bus named")
    assert done.stdout == ""


def test_no_rt_realtime_text_run_exits_0(backend: Backend, home: Path, tmp_path: Path) -> None:
    """As test_realtime_1khz_for_10_s: a shared machine stalls processes for tens of ms, so
    the limits on timing are loose and the collision monitor is off (this test is about the
    exit, not the timing). The link-speed trip is raised out of reach too: once, under a load
    average of 5, a period error of 8.4 ms made the speed estimate (backward differences over
    the stall) trip it; the estimator for jittered samples is issue 14's."""
    if IN_VM:
        pytest.skip("real time is not meaningful under QEMU's software emulation")
    cfg = write_config(
        tmp_path, "safety:\n  deadline_tolerance_us: 100000\n  realtime_stale_feedback_ms: 500\n"
        "  max_link_speed_dps: 100000\n"
        "collision:\n  enabled: false\ncan:\n  heartbeat_timeout_ms: 2000\n",
    )
    emu = backend.emulate("--no-rt", "--config", cfg)
    done = sea_hil(backend, home, "run", "--bus", backend.bus, "--no-rt", "--no-log",
                   "--duration", "0.5", "--config", cfg)  # fmt: skip
    emu.stop()
    assert done.returncode == 0, done.stderr + done.stdout
    assert "Traceback" not in done.stderr
    assert "realtime" in done.stdout and "normal scheduling (--no-rt)" in done.stdout
