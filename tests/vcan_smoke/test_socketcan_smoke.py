"""Smoke test of real SocketCAN on a vcan interface: the base of the vcan test tier.

Enabled by SEA_HIL_VCAN naming the interface (e.g. ``vcan0``); skipped otherwise.
Natively:        sudo tools/vcan-setup.sh && SEA_HIL_VCAN=vcan0 pytest tests/vcan_smoke
Without kernel CAN (this project's CI): tools/vm/vcan-vm -- python -m pytest tests/vcan_smoke

Frames sent with python-can are checked byte-exact three ways: as python-can receives them on a
second bus, as a raw AF_CAN socket reads them, and as ``candump -L`` prints them.
Kept short: inside the VM (QEMU TCG) Python runs ~20x slower than natively.
"""

from __future__ import annotations

import os
import select
import shutil
import socket
import struct
import subprocess
import time
from collections.abc import Iterator

import pytest

IFACE = os.environ.get("SEA_HIL_VCAN", "")

pytestmark = [
    pytest.mark.vcan,
    pytest.mark.skipif(
        not IFACE,
        reason="vcan tier: set SEA_HIL_VCAN=<iface> (e.g. vcan0); on a kernel without CAN run "
        "it through tools/vm/vcan-vm",
    ),
]

can = pytest.importorskip("can")

TIMEOUT_S = 10.0  # generous: TCG is slow, a lost frame still fails within seconds

# (arbitration id, extended?, data): CANopen-like standard ids and a few extended ones.
FRAMES: list[tuple[int, bool, bytes]] = [
    (0x000, False, bytes([0x01, 0x00])),  # NMT start all
    (0x080, False, b""),  # SYNC, DLC 0
    (0x181, False, bytes.fromhex("d2040000e803")),  # TPDO1-like
    (0x201, False, bytes.fromhex("0f00f4ff")),  # RPDO1-like
    (0x7FF, False, bytes(range(0xF8, 0x100))),  # highest standard id, 8 bytes
    (0x00000001, True, b"\x00"),
    (0x1ABCDE0F, True, bytes.fromhex("deadbeef")),
    (0x1FFFFFFF, True, bytes.fromhex("0011223344556677")),
]
PROBE_ID = 0x7FE  # candump readiness probe, not part of FRAMES

# struct can_frame: u32 can_id, u8 len, 3 pad/reserved, 8 data bytes
CAN_FRAME = struct.Struct("=IB3x8s")


def _msg(arb_id: int, ext: bool, data: bytes) -> can.Message:
    return can.Message(arbitration_id=arb_id, is_extended_id=ext, data=data)


def _filters() -> list[dict[str, int | bool]]:
    """Kernel filters so unrelated traffic on a shared interface cannot disturb the test."""
    return [
        {"can_id": i, "can_mask": 0x1FFFFFFF if ext else 0x7FF, "extended": ext}
        for i, ext, _ in FRAMES
    ]


@pytest.fixture
def tx() -> Iterator[can.BusABC]:
    bus = can.Bus(interface="socketcan", channel=IFACE)
    yield bus
    bus.shutdown()


@pytest.fixture
def rx() -> Iterator[can.BusABC]:
    bus = can.Bus(interface="socketcan", channel=IFACE, can_filters=_filters())
    yield bus
    bus.shutdown()


@pytest.fixture
def raw() -> Iterator[socket.socket]:
    s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    s.bind((IFACE,))
    s.settimeout(TIMEOUT_S)
    yield s
    s.close()


def _recv_raw(s: socket.socket) -> tuple[int, bool, bytes]:
    while True:
        can_id, length, data = CAN_FRAME.unpack(s.recv(CAN_FRAME.size))
        if can_id & socket.CAN_RTR_FLAG or can_id & socket.CAN_ERR_FLAG:
            continue
        ext = bool(can_id & socket.CAN_EFF_FLAG)
        arb = can_id & (socket.CAN_EFF_MASK if ext else socket.CAN_SFF_MASK)
        if any(arb == i and ext == e for i, e, _ in FRAMES):
            return arb, ext, data[:length]


def test_python_can_roundtrip(tx: can.BusABC, rx: can.BusABC) -> None:
    """Frames sent on one python-can bus arrive byte-exact, in order, on another."""
    for arb, ext, data in FRAMES:
        tx.send(_msg(arb, ext, data))
    for arb, ext, data in FRAMES:
        got = rx.recv(timeout=TIMEOUT_S)
        assert got is not None, f"frame {arb:#x} not received within {TIMEOUT_S}s"
        assert (got.arbitration_id, got.is_extended_id, bytes(got.data)) == (arb, ext, data)
        assert got.dlc == len(data)
        assert not got.is_remote_frame and not got.is_error_frame and not got.is_fd
        assert got.channel == IFACE


def test_raw_socket_sees_python_can_frames(tx: can.BusABC, raw: socket.socket) -> None:
    """An independent AF_CAN raw socket reads exactly what python-can put on the wire."""
    for arb, ext, data in FRAMES:
        tx.send(_msg(arb, ext, data))
    assert [_recv_raw(raw) for _ in FRAMES] == FRAMES


def test_python_can_decodes_raw_socket_frames(rx: can.BusABC, raw: socket.socket) -> None:
    """python-can decodes frames written with a raw socket (struct can_frame) byte-exact."""
    for arb, ext, data in FRAMES:
        can_id = arb | (socket.CAN_EFF_FLAG if ext else 0)
        raw.send(CAN_FRAME.pack(can_id, len(data), data.ljust(8, b"\0")))
    got = [rx.recv(timeout=TIMEOUT_S) for _ in FRAMES]
    assert all(m is not None for m in got), "frame(s) lost"
    assert [(m.arbitration_id, m.is_extended_id, bytes(m.data)) for m in got] == FRAMES


def _candump_text(arb: int, ext: bool, data: bytes) -> str:
    """A frame as `candump -L` prints it after the timestamp: 3 hex digits, or 8 if extended."""
    width = 8 if ext else 3
    return f"{IFACE} {arb:0{width}X}#{data.hex().upper()}"


def test_candump_sees_python_can_frames(tx: can.BusABC) -> None:
    """candump (can-utils) prints the frames python-can sent, in `candump -L` log format."""
    candump = shutil.which("candump")
    if candump is None:
        pytest.skip("candump not found (Debian package can-utils)")
    proc = subprocess.Popen([candump, "-L", IFACE], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None
    fd = proc.stdout.fileno()
    buf = b""
    lines: list[str] = []

    def read_lines(wait_s: float) -> None:
        nonlocal buf
        if select.select([fd], [], [], wait_s)[0]:
            chunk = os.read(fd, 65536)
            assert chunk, f"candump exited: {proc.stderr.read().decode() if proc.stderr else ''}"
            buf += chunk
            *done, buf = buf.split(b"\n")
            lines.extend(x.decode() for x in done)

    try:
        # candump gives no "ready" signal: probe until it prints a frame.
        probe = _candump_text(PROBE_ID, False, b"\x55")
        deadline = time.monotonic() + TIMEOUT_S
        while not any(x.endswith(probe) for x in lines):
            assert time.monotonic() < deadline, "candump printed nothing"
            tx.send(_msg(PROBE_ID, False, b"\x55"))
            read_lines(0.3)
        lines.clear()
        for arb, ext, data in FRAMES:
            tx.send(_msg(arb, ext, data))
        expected = [_candump_text(*f) for f in FRAMES]
        deadline = time.monotonic() + TIMEOUT_S
        while len([x for x in lines if not x.endswith(probe)]) < len(expected):
            assert time.monotonic() < deadline, f"candump printed only {lines}"
            read_lines(0.3)
    finally:
        proc.terminate()
        proc.wait(timeout=TIMEOUT_S)
    got = [x for x in lines if not x.endswith(probe)]
    # "-L" lines are "(seconds.micro) iface id#data"
    for line in got:
        stamp = line.split(" ", 1)[0]
        assert stamp.startswith("(") and stamp.endswith(")"), line
    assert [x.split(" ", 1)[1] for x in got] == expected
