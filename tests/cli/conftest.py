"""The CLI run in process (``cli.main``) against an emulator on a ``virtual`` bus, with every
bus it opens watched: which channel, which frames, and whether it was shut down.

``clean_env`` takes python-can's own configuration away (no ``CAN_*`` variables, ``HOME`` an
empty folder, so no ``~/.canrc``) and points ``XDG_STATE_HOME`` (traceback files) at a temp
folder.
"""

from __future__ import annotations

import gc
import itertools
import logging
import threading
import weakref
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can
import pytest

from drivers.cia301.nmt import NmtState
from drivers.cia402 import DriveState
from sea_hil import cli
from sea_hil.config import load_config
from sea_hil.runtime.emulator import PlantEmulator

_channels = itertools.count()


def fresh_channel() -> str:
    return f"cli-test-{next(_channels)}"


@pytest.fixture
def clean_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """No python-can configuration anywhere; returns the empty HOME."""
    if any(Path(p).exists() for p in ("/etc/can.conf",)):
        pytest.skip("/etc/can.conf exists: python-can's configuration cannot be cleared")
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))
    for var in ("CAN_INTERFACE", "CAN_CHANNEL", "CAN_BITRATE", "CAN_CONFIG"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setattr(can, "rc", {})
    monkeypatch.chdir(tmp_path)  # runs/ and the like stay in the test's folder
    return home


@dataclass
class BusSpy:
    """Every bus ``can.Bus`` opened while the CLI ran: channel, frames sent, shutdown."""

    channels: list[str] = field(default_factory=list)
    frames: list[can.Message] = field(default_factory=list)
    kwargs: list[dict[str, Any]] = field(default_factory=list)
    refs: list[weakref.ref[can.BusABC]] = field(default_factory=list)

    def all_shut_down(self) -> bool:
        return all(b is None or b._is_shutdown for b in (r() for r in self.refs))


@pytest.fixture
def spy(monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture) -> Iterator[BusSpy]:
    """Spies on ``can.Bus``; after the test, no bus was left open (python-can's "not properly
    shut down" warning, logged when a bus that was not shut down is collected, fails it)."""
    s = BusSpy()
    real_bus = can.Bus

    def bus(*args: Any, **kwargs: Any) -> can.BusABC:
        b = real_bus(*args, **kwargs)
        real_send = b.send

        def send(msg: can.Message, timeout: float | None = None) -> None:
            s.frames.append(msg)
            real_send(msg, timeout)

        b.send = send  # type: ignore[method-assign]
        s.channels.append(str(kwargs.get("channel")))
        s.kwargs.append(kwargs)
        s.refs.append(weakref.ref(b))
        return b

    monkeypatch.setattr(can, "Bus", bus)
    caplog.set_level(logging.WARNING, logger="can")
    yield s
    gc.collect()
    assert not [r for r in caplog.records if "not properly shut down" in r.getMessage()]
    assert s.all_shut_down()


class Emulator:
    """The plant emulator (drive node 1, encoder node 2) serving a virtual channel in a thread."""

    def __init__(self, channel: str, lockstep: bool = True) -> None:
        self.channel = channel
        self.bus = can.interface.Bus(interface="virtual", channel=channel,
                                     receive_own_messages=False)  # fmt: skip
        self.node = PlantEmulator(load_config(None), self.bus, lockstep=lockstep)
        self.states: set[DriveState] = set()
        self.node.on_sync = lambda emu: self.states.add(emu.drive.state)
        self._stop = threading.Event()
        self.node.boot()
        self._thread = threading.Thread(target=self.node.serve, args=(self._stop.is_set,),
                                        name=f"emulator {channel}", daemon=True)  # fmt: skip
        self._thread.start()

    def stop(self) -> None:
        if self._thread.is_alive():
            self._stop.set()
            self._thread.join(5)
        self.bus.shutdown()

    def brought_down(self) -> bool:
        """The drive was enabled, and is now disabled with both nodes NMT-stopped."""
        drive, encoder = self.node.drive, self.node.encoder
        return (DriveState.OPERATION_ENABLED in self.states
                and drive.state is DriveState.SWITCH_ON_DISABLED
                and drive.nmt_state is NmtState.STOPPED and encoder.nmt_state is NmtState.STOPPED)


@pytest.fixture
def emulator() -> Iterator[Emulator]:
    emu = Emulator(fresh_channel())
    try:
        yield emu
    finally:
        emu.stop()


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """``sea-hil ARGV`` in process: (exit code, stdout, stderr)."""
    try:
        code = cli.main(list(argv))
    except SystemExit as exc:  # argparse's own usage errors
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err
