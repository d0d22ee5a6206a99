"""``run --dry-run`` against ``emulate`` as two processes, and the hardware refusals in a
network namespace whose SocketCAN-named link is not a vcan (issue 12, item 2).

The dry run is checked on the wire: every controlword the listener sees — in RPDO1
(0x200 + node, bytes 0–1, little-endian) or in an SDO download to 0x6040 — is 0x00 or 0x06.
"""

from __future__ import annotations

import json
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from .conftest import (
    SEA_HIL,
    Backend,
    Frame,
    _netns_backend,
    parse_candump,
    wait_for_frame,
    write_config,
)

NMT = 0x000
RPDO1, SDO_RX = 0x201, 0x601  # drive node 1
SDO_DOWNLOADS = (0x2B, 0x2F, 0x27, 0x23)  # expedited download of 2, 1, 3, 4 bytes


def controlwords(frames: list[Frame]) -> list[int]:
    words = [int.from_bytes(f.data[0:2], "little") for f in frames if f.can_id == RPDO1]
    words += [
        int.from_bytes(f.data[4:6], "little")
        for f in frames
        if f.can_id == SDO_RX and f.data[0] in SDO_DOWNLOADS and f.data[1:3] == b"\x40\x60"
    ]
    return words


def test_dry_run_never_enables(backend: Backend, tmp_path: Path) -> None:
    cfg = write_config(tmp_path, "plant:\n  initial_position_deg: 40.0\n")
    listener = backend.listen()
    emu = backend.emulate("--lockstep", "--config", cfg)
    done = backend.sea_hil("run", "--bus", backend.bus, "--lockstep", "--dry-run", "--json")
    wait_for_frame(listener, NMT, bytes([0x02, 0x02]))  # the NMT stop of the encoder
    text = backend.sea_hil("run", "--bus", backend.bus, "--lockstep", "--dry-run")
    emu.stop()
    listener.stop()
    assert done.returncode == 0, done.stderr
    plan = json.loads(done.stdout)
    assert plan["dry_run"]["state_after"] == "SWITCH ON DISABLED"
    assert plan["nodes"]["drive"]["state"] == "SWITCH ON DISABLED"  # as found
    assert plan["nodes"]["drive"]["vendor_id"] == "0x00000000"
    assert abs(plan["nodes"]["encoder"]["position_deg"] - 40.0) < 0.01
    assert plan["limits"]["current_limit_permille"] == 2500
    assert {"object": "0x6073:00", "value": 2500}.items() <= next(
        r for r in plan["dry_run"]["read_back"] if r["object"] == "0x6073:00").items()
    frames = parse_candump(listener.stdout_lines)
    # the SDO configuration went out: 0x6073 := 2500 (2B 73 60 00 C4 09)
    assert any(f.can_id == SDO_RX and f.data[:6] == bytes.fromhex("2B736000C409") for f in frames)
    words = controlwords(frames)
    assert words and set(words) <= {0x00, 0x06}, sorted(set(words))
    assert text.returncode == 0, text.stderr
    assert text.stdout.startswith("plan: l1rrc")
    assert "drive left in SWITCH ON DISABLED" in text.stdout


@pytest.fixture
def bench_namespace() -> Iterator[Backend]:
    """A private network namespace with a link named ``vcan0`` of kind ``bridge``."""
    with contextmanager(_netns_backend)() as backend:
        made = subprocess.run(["ip", "-n", backend.prefix[3], "link", "add", "vcan0", "type",
                               "bridge"], capture_output=True, text=True)  # fmt: skip
        if made.returncode != 0:
            pytest.skip(f"cannot make a bridge link: {made.stderr.strip()}")
        yield backend


@pytest.mark.parametrize(
    ("argv", "code", "says"),
    [
        (["run"], 2, "run asks on a terminal"),
        (["emulate"], 2, "--allow-hardware"),
        (["estop"], 3, "bus error"),  # estop never asks: it goes on to open the bus
    ],
)
def test_hardware_kind_not_name(
    bench_namespace: Backend, argv: list[str], code: int, says: str
) -> None:
    """``socketcan:vcan0`` is hardware here: its kind is bridge, whatever its name."""
    done = subprocess.run([*bench_namespace.prefix, *SEA_HIL, *argv, "--bus", "socketcan:vcan0"],
                          capture_output=True, text=True, timeout=60,
                          stdin=subprocess.DEVNULL)  # fmt: skip
    assert done.returncode == code, done.stderr
    assert says in done.stderr and "Traceback" not in done.stderr
    if code == 2:
        assert len(done.stderr.strip().splitlines()) == 1
        assert "socketcan/bridge" in done.stderr
