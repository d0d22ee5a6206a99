"""Two OS processes, ``sea-hil emulate`` and ``sea-hil run``, exactly as an operator runs them.

Backends (one test class runs on each, like python-can's Back2Back tests):

- ``udp``: python-can ``udp_multicast`` inside a private network namespace whose only interface
  is ``lo`` (made and removed per test; needs root and iproute2; skipped otherwise).
- ``vcan``: real SocketCAN on the interface named by ``SEA_HIL_VCAN`` (natively after
  ``tools/vcan-setup.sh``, or inside ``tools/vm/vcan-vm``); skipped when it is not set.

The frames on the wire are recorded independently of sea-hil: ``candump -L`` on vcan, a
plain python-can listener (same output format) on udp_multicast.

A listener is ready when it provably receives: listen.py says ``ready`` after joining the
multicast group; candump prints nothing until a frame, so probe frames are sent until one is
printed (and then removed from its output). A listener that dropped frames (its receive
buffer full) fails the test with that cause, not as a missing frame.
"""

from __future__ import annotations

import functools
import itertools
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can
import pytest

HERE = Path(__file__).resolve().parent
SEA_HIL = [sys.executable, "-m", "sea_hil.cli"]
VCAN = os.environ.get("SEA_HIL_VCAN", "")
IN_VM = bool(os.environ.get("SEA_HIL_IN_VM"))
SLOW = float(os.environ.get("SEA_HIL_SLOWDOWN", "25" if IN_VM else "1"))  # TCG is ~20× slower
_ns_names = itertools.count()
PROBE_ID = 0x7FF  # no CANopen function code uses it (heartbeats end at 0x77F)


@dataclass(frozen=True)
class Frame:
    t_s: float
    can_id: int
    data: bytes


def parse_candump(lines: Sequence[str]) -> list[Frame]:
    """``(1700000000.123456) vcan0 181#0102...`` lines → frames."""
    frames = []
    for line in lines:
        parts = line.split()
        if len(parts) != 3 or "#" not in parts[2]:
            continue
        ident, _, data = parts[2].partition("#")
        frames.append(Frame(float(parts[0].strip("()")), int(ident, 16), bytes.fromhex(data)))
    return frames


@dataclass
class Proc:
    popen: subprocess.Popen[str]
    stderr_lines: list[str] = field(default_factory=list)
    stdout_lines: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._ready = threading.Event()
        self._threads = [
            threading.Thread(target=self._pump, args=(stream, sink), daemon=True)
            for stream, sink in (
                (self.popen.stderr, self.stderr_lines),
                (self.popen.stdout, self.stdout_lines),
            )
        ]
        for t in self._threads:
            t.start()

    def _pump(self, stream: Any, sink: list[str]) -> None:
        for line in stream:
            sink.append(line.rstrip("\n"))
            self._ready.set()

    def wait_ready(self, timeout_s: float) -> None:
        if not self._ready.wait(timeout_s):
            raise AssertionError(f"process did not start within {timeout_s:g} s")

    def wait_line(self, lines: list[str], wanted: str, timeout_s: float) -> None:
        """Wait until ``wanted`` occurs in one of the lines (stdout_lines or stderr_lines)."""
        deadline = time.monotonic() + timeout_s
        while not any(wanted in line for line in list(lines)):
            if self.popen.poll() is not None or time.monotonic() > deadline:
                raise AssertionError(f"no {wanted!r} from {self.popen.args}: {self.stderr_lines}")
            time.sleep(0.01)

    def stop(self, sig: int = signal.SIGTERM, timeout_s: float = 20.0) -> int:
        if self.popen.poll() is None:
            self.popen.send_signal(sig)
        try:
            code = self.popen.wait(timeout_s * SLOW)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            code = self.popen.wait()
        for t in self._threads:
            t.join(5 * SLOW)  # the pipes close with the process
        return code


@dataclass
class Backend:
    name: str
    bus: str  # --bus value
    prefix: list[str]  # command prefix (ip netns exec NS)
    listener: list[str]  # command printing frames in candump -L format
    procs: list[Proc] = field(default_factory=list)

    def start(self, args: Sequence[str], ready: bool = True) -> Proc:
        p = Proc(
            subprocess.Popen(
                [*self.prefix, *args],
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                stdin=subprocess.DEVNULL,
            )
        )
        self.procs.append(p)
        if ready:
            p.wait_ready(30 * SLOW)
        return p

    def emulate(self, *extra: str) -> Proc:
        return self.start([*SEA_HIL, "emulate", "--bus", self.bus, *extra])

    def start_run(self, *extra: str) -> Proc:
        """A long lockstep ``sea-hil run`` (60 s) in the background, to be stopped by the test."""
        return self.start(
            [
                *SEA_HIL,
                "run",
                "--bus",
                self.bus,
                "--lockstep",
                "--no-log",
                "--duration",
                "60",
                *extra,
            ],
            ready=False,
        )

    def sea_hil(self, *args: str, timeout_s: float = 120.0) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [*self.prefix, *SEA_HIL, *args],
            capture_output=True,
            text=True,
            timeout=timeout_s * SLOW,
            stdin=subprocess.DEVNULL,
        )

    def run_json(self, *args: str) -> tuple[int, dict[str, Any]]:
        """``sea-hil run --json`` with ``supervision_args`` first (a test's own ``--config``
        comes later and wins)."""
        done = self.sea_hil("run", "--bus", self.bus, "--json", "--no-log",
                            *supervision_args(), *args)  # fmt: skip
        assert done.stdout.strip(), f"no JSON from run: {done.stderr}"
        return done.returncode, json.loads(done.stdout)

    def listen(self) -> Proc:
        p = self.start(self.listener, ready=False)
        if self.name == "udp":
            p.wait_line(p.stderr_lines, "ready", 30 * SLOW)
        else:
            probe_candump(p, 30 * SLOW)
        return p

    def stop_listener(self, p: Proc) -> None:
        """Stop the listener; fail if it lost frames (listen.py counts the kernel's drops)."""
        p.stop()
        dropped = [line for line in p.stderr_lines if line.startswith("dropped ")]
        assert dropped in ([], ["dropped 0"]), f"listener {dropped[0]} datagrams (buffer full)"

    def close(self) -> None:
        for p in self.procs:
            p.stop(signal.SIGKILL if p.popen.poll() is None else signal.SIGTERM)


@functools.cache
def supervision_args() -> tuple[str, ...]:
    """Heartbeat and feedback timeouts for runs that test protocol and bit-exactness, not
    supervision: a lockstep run's supervision is on the wall clock, and on a loaded machine
    (or under TCG) a process can stall for longer than the 300 ms heartbeat consumer time or
    the 1 s feedback timeout (seen in CI: a lockstep run in the VM tripped while the host ran
    other work). The supervision tests set their own times (a later ``--config`` wins)."""
    hb_ms, fb_s = (6000, 20.0) if IN_VM else (2000, 2.0)
    path = Path(tempfile.mkdtemp(prefix="sea-hil-supervision-")) / "supervision.yaml"
    path.write_text(f"can:\n  heartbeat_timeout_ms: {hb_ms}\n  feedback_timeout_s: {fb_s}\n")
    return ("--config", str(path))


def probe_candump(p: Proc, timeout_s: float) -> None:
    """Send probes until candump prints one, then a last one; drop them from its output."""
    with can.Bus(interface="socketcan", channel=VCAN) as bus:
        deadline = time.monotonic() + timeout_s
        while not any(f"{PROBE_ID:03X}#" in line for line in list(p.stdout_lines)):
            if time.monotonic() > deadline:
                raise AssertionError(f"candump printed no probe within {timeout_s:g} s")
            bus.send(can.Message(arbitration_id=PROBE_ID, data=b"\x00", is_extended_id=False))
            time.sleep(0.05)  # poll interval: a probe sent before candump bound is missed
        # candump prints in order: once the last probe shows, no earlier one is still to come
        bus.send(can.Message(arbitration_id=PROBE_ID, data=b"\xff", is_extended_id=False))
        p.wait_line(p.stdout_lines, f"{PROBE_ID:03X}#FF", timeout_s)
    p.stdout_lines[:] = [line for line in p.stdout_lines if f" {PROBE_ID:03X}#" not in line]


def _netns_backend() -> Iterator[Backend]:
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("udp backend: needs root and iproute2 to make a private network namespace")
    if IN_VM:
        pytest.skip("udp backend: not run inside the vcan VM (the host run covers it)")
    name = f"seahil-{os.getpid()}-{next(_ns_names)}"
    made = subprocess.run(["ip", "netns", "add", name], capture_output=True, text=True)
    if made.returncode != 0:
        pytest.skip(f"udp backend: cannot make a network namespace: {made.stderr.strip()}")
    try:
        for cmd in (["link", "set", "lo", "up"], ["route", "add", "239.0.0.0/8", "dev", "lo"]):
            subprocess.run(["ip", "-n", name, *cmd], check=True, capture_output=True)
        prefix = ["ip", "netns", "exec", name]
        listener = [
            *prefix,
            sys.executable,
            str(HERE / "listen.py"),
            "udp_multicast",
            "239.74.163.2",
        ]
        backend = Backend("udp", "udp_multicast", prefix, listener)
        try:
            yield backend
        finally:
            backend.close()
    finally:
        subprocess.run(["ip", "netns", "del", name], capture_output=True)


def _vcan_backend() -> Iterator[Backend]:
    if not VCAN:
        pytest.skip(
            "vcan backend: set SEA_HIL_VCAN=vcan0 (tools/vcan-setup.sh natively, or "
            "run the suite through tools/vm/vcan-vm)"
        )
    if shutil.which("candump") is None:
        pytest.skip("vcan backend: candump missing (Debian package can-utils)")
    backend = Backend("vcan", f"socketcan:{VCAN}", [], ["candump", "-L", VCAN])
    try:
        yield backend
    finally:
        backend.close()


@pytest.fixture(
    params=[
        pytest.param("udp", marks=pytest.mark.netns),
        pytest.param("vcan", marks=pytest.mark.vcan),
    ]
)
def backend(request: pytest.FixtureRequest) -> Iterator[Backend]:
    yield from (_netns_backend() if request.param == "udp" else _vcan_backend())


def wait_for_frame(
    listener: Proc,
    can_id: int,
    data: bytes | None = None,
    count: int = 1,
    timeout_s: float = 20.0,
) -> list[Frame]:
    """Wait until the listener has seen ``count`` frames with this id (and data)."""
    deadline = time.monotonic() + timeout_s * SLOW
    while True:
        frames = parse_candump(list(listener.stdout_lines))
        hits = [f for f in frames if f.can_id == can_id and (data is None or f.data == data)]
        if len(hits) >= count:
            return frames
        if time.monotonic() > deadline:
            listener.stop()  # listen.py then reports its drops
            raise AssertionError(
                f"listener saw {len(hits)} of {count} frames 0x{can_id:03X} "
                f"({len(frames)} frames in all; listener stderr {listener.stderr_lines})"
            )
        time.sleep(0.02)


def write_config(tmp_path: Path, text: str) -> str:
    path = tmp_path / "test.yaml"
    path.write_text(text)
    return str(path)
