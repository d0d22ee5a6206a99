"""Confirmation before enabling a drive on hardware (issue 12, item 2), in process.

The interface's kind decides, never its name: the link-kind reader is replaced by a stand-in
(``hardware.link_kind``), so a SocketCAN link named ``vcan0`` whose kind is ``can`` is
hardware. No terminal and no ``--yes``: exit 2 before any bus is opened.
"""

from __future__ import annotations

import io
import json
import shutil
import socket
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import can
import pytest

from sea_hil import cli
from sea_hil.cli import hil
from sea_hil.cli.plan import check_confirmed, confirm
from sea_hil.config import load_config
from sea_hil.errors import BusError, UsageError
from sea_hil.record import metadata as md
from sea_hil.record.reader import LogReader
from sea_hil.runtime import hardware
from sea_hil.runtime.bus import BusSpec
from sea_hil.runtime.dry_run import run_plan
from sea_hil.runtime.emulator import PlantEmulator
from sea_hil.runtime.hardware import BusKind, bus_kind


class Tty(io.StringIO):
    """A terminal's stdin with a prepared answer."""

    def isatty(self) -> bool:
        return True


def kinds(table: dict[str, str | None]) -> hardware.LinkKindReader:
    return lambda name: table.get(name)


@pytest.mark.parametrize(
    ("interface", "channel", "link_kind", "is_hardware"),
    [
        ("virtual", "sea", None, False),
        ("udp_multicast", "239.74.163.2", None, False),
        ("socketcan", "vcan0", "vcan", False),
        ("socketcan", "bench", "vcan", False),  # a vcan link under any name
        ("socketcan", "vcan0", "can", True),  # named vcan0, but a CAN controller
        ("socketcan", "can0", "can", True),
        ("socketcan", "can0", "vxcan", True),
        ("socketcan", "can0", None, True),  # kind unknown: fail safe
        ("kvaser", "0", None, True),
        ("slcan", "/dev/ttyACM0", None, True),
    ],
)
def test_bus_kind(interface: str, channel: str, link_kind: str | None, is_hardware: bool) -> None:
    kind = bus_kind(BusSpec(interface, channel), kinds({channel: link_kind}))
    assert kind.hardware is is_hardware


def test_netlink_and_iproute2_agree() -> None:
    """The kernel's answer read both ways, on every interface of this namespace."""
    names = [name for _, name in socket.if_nameindex()]
    assert "lo" in names and hardware.netlink_link_kind("lo") == "none"
    if shutil.which("ip") is not None:
        for name in names:
            assert hardware.netlink_link_kind(name) == hardware.ip_link_kind(name), name
    assert hardware.link_kind("no-such-if0") is None


@pytest.fixture
def buses(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """Every can.Bus opened while the test runs."""
    opened: list[Any] = []
    real = can.Bus

    def bus(*args: Any, **kwargs: Any) -> Any:
        opened.append(kwargs)
        return real(*args, **kwargs)

    monkeypatch.setattr(can, "Bus", bus)
    return opened


@pytest.mark.parametrize("channel", ["can0", "vcan0"])
@pytest.mark.parametrize("command", ["run", "emulate"])
def test_hardware_without_confirmation_exits_2_before_the_bus(
    command: str, channel: str, buses: list[Any], monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    monkeypatch.setattr(hardware, "link_kind", kinds({channel: "can"}))
    monkeypatch.setattr("sys.stdin", io.StringIO(""))  # not a terminal
    code = cli.main([command, "--bus", f"socketcan:{channel}", "--no-rt"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "hardware interface (socketcan/can)" in err[0]
    assert ("--yes" if command == "run" else "--allow-hardware") in err[0]
    assert buses == []


def test_vcan_kind_needs_no_confirmation(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A vcan link is not refused (here the bus then fails to open: exit 3, not 2)."""
    monkeypatch.setattr(hardware, "link_kind", kinds({"bench": "vcan"}))
    monkeypatch.setattr(hil, "open_bus", _no_bus)
    monkeypatch.setattr("sys.stdin", io.StringIO(""))
    assert cli.main(["run", "--bus", "socketcan:bench", "--no-log"]) == 3


def _no_bus(spec: BusSpec) -> can.BusABC:
    raise BusError(f"{spec}: stand-in bus")


PLAN = run_plan(load_config(None), BusSpec("socketcan", "can0"), BusKind("socketcan/can", True))
HW = BusKind("socketcan/can", True)


def test_confirm_on_a_terminal() -> None:
    err = io.StringIO()
    out = confirm(PLAN, HW, False, Tty("yes\n"), err)
    assert out["how"] == "terminal" and out["answer"] == "yes" and out["confirmed"] == "yes"
    assert json.loads(out["plan"])["limits"]["current_limit_permille"] == 2500
    text = err.getvalue()
    assert "type yes to enable the drive" in text
    assert "current 2500 ‰ (written to 0x6073)" in text
    assert "step from 0° to 90° at t = 0 s (absolute link angles); duration 3 s" in text


@pytest.mark.parametrize("answer", ["", "no\n", "y\n"])
def test_anything_but_yes_refuses(answer: str) -> None:
    record = confirm(PLAN, HW, False, Tty(answer), io.StringIO())
    assert record["confirmed"] == "no" and record["answer"] == answer.strip()
    with pytest.raises(UsageError, match="not confirmed"):
        check_confirmed(record)


def test_yes_flag_and_no_hardware() -> None:
    err = io.StringIO()
    assert confirm(PLAN, HW, True, io.StringIO(), err)["how"] == "--yes"
    assert "plan:" in err.getvalue() and "type yes" not in err.getvalue()
    virtual = confirm(PLAN, BusKind("virtual", False), False, io.StringIO(), err)
    assert virtual["how"] == "not needed: virtual interface"


@pytest.fixture
def emulator() -> Iterator[str]:
    """The plant emulator (lockstep) in a thread on a virtual channel."""
    channel = "confirm-test"
    bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
    emu = PlantEmulator(load_config(None), bus, lockstep=True)
    emu.boot()
    stop = threading.Event()
    thread = threading.Thread(target=emu.serve, args=(stop.is_set,), daemon=True)
    thread.start()
    try:
        yield channel
    finally:
        stop.set()
        thread.join(5)
        bus.shutdown()


def test_terminal_answer_is_in_the_log(
    emulator: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    """A stand-in hardware kind on the virtual bus: identity read, plan shown, "yes" typed,
    the run goes ahead, and the log says how it was confirmed."""
    monkeypatch.setattr(hil, "bus_kind", lambda spec: HW)
    monkeypatch.setattr("sys.stdin", Tty("yes\n"))
    log = tmp_path / "run.mcap"
    code = cli.main(["run", "--bus", f"virtual:{emulator}", "--lockstep", "--duration", "0.05",
                     "--out", str(log), "--json"])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "drive   node 1: vendor 0x00000000, product 0x00005EA1" in captured.err
    with LogReader(log) as reader:
        record = reader.metadata()[md.CONFIRMATION]
    assert record["how"] == "terminal" and record["answer"] == "yes"
    assert json.loads(record["plan"])["nodes"]["drive"]["state"] == "SWITCH ON DISABLED"


def test_help_shows_the_defaults(capsys: pytest.CaptureFixture[str]) -> None:
    """Every option of run and emulate that takes a value states its default; those from
    the configuration name the key and its built-in value."""
    plant = ("plant.load_kg = 1.5 kg", "plant.wall.position_deg = none")
    controller = ("scenario.target_deg = 90°", "controller.l1.filter_T_s = 0.01 s")
    expected = {"run": controller, "emulate": plant, "sim": plant + controller}
    for command, keys in expected.items():
        with pytest.raises(SystemExit):
            cli.main([command, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        for shown in (*keys, "faults.spec = none"):
            assert shown in text, (command, shown)
        if command == "run":
            assert "safety.current_limit_permille = 2500 ‰" in text
            assert "scenario.start_deg = 0° to scenario.target_deg = 90°" in text
            assert "absolute link angle" in text


def test_refused_answer_enables_nothing(
    emulator: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    """Answer "no": exit 2, no NMT start and no RPDO on the bus, the refusal in the log."""
    monkeypatch.setattr(hil, "bus_kind", lambda spec: HW)
    monkeypatch.setattr("sys.stdin", Tty("no\n"))
    seen = can.Bus(interface="virtual", channel=emulator, receive_own_messages=False)
    log = tmp_path / "run.mcap"
    try:
        code = cli.main(["run", "--bus", f"virtual:{emulator}", "--lockstep", "--out", str(log)])
        frames = list(iter(lambda: seen.recv(timeout=0), None))
    finally:
        seen.shutdown()
    assert code == 2 and "not confirmed (answer 'no')" in capsys.readouterr().err
    kinds_seen = {f.arbitration_id & 0x780 for f in frames}  # function codes
    assert kinds_seen <= {0x000, 0x580, 0x600, 0x700}  # NMT, SDO and heartbeats only
    assert not any(f.arbitration_id == 0x000 and f.data[0] == 0x01 for f in frames)
    assert not any(f.arbitration_id == 0x201 for f in frames)
    with LogReader(log) as reader:
        assert reader.metadata()[md.CONFIRMATION]["confirmed"] == "no"
