"""Bad operator input ends in exit code 2 with a clear message, and not one frame is sent:
``can.Bus`` and ``open_bus`` are spied on while the CLI runs in process."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import can
import pytest
from helpers import cli

import sea_hil.runtime.bus as bus_module


class Spy:
    def __init__(self) -> None:
        self.buses: list[Any] = []
        self.open_bus_calls: list[Any] = []
        self.frames: list[can.Message] = []


@pytest.fixture
def spy(monkeypatch: pytest.MonkeyPatch) -> Iterator[Spy]:
    s = Spy()
    real_bus = can.Bus
    real_open = bus_module.open_bus

    def bus(*args: Any, **kwargs: Any) -> Any:
        b = real_bus(*args, **kwargs)
        real_send = b.send

        def send(msg: can.Message, timeout: float | None = None) -> None:
            s.frames.append(msg)
            real_send(msg, timeout)

        b.send = send
        s.buses.append(b)
        return b

    def open_bus(*args: Any, **kwargs: Any) -> Any:
        s.open_bus_calls.append(args)
        return real_open(*args, **kwargs)

    monkeypatch.setattr(can, "Bus", bus)
    monkeypatch.setattr(bus_module, "open_bus", open_bus)
    yield s
    for b in s.buses:
        b.shutdown()


@pytest.fixture
def over_rated(tmp_path: Path) -> str:
    p = tmp_path / "over.yaml"
    p.write_text("safety:\n  current_limit_permille: 3500\n")
    return str(p)


CASES = {
    "nonsense bus": (["run", "--bus", "nonsense"], "unknown interface 'nonsense'"),
    "bus without channel": (["run", "--bus", "virtual:"], "missing channel"),
    "bus, no colon": (["emulate", "--bus", "can0"], "unknown interface 'can0'"),
    "unknown controller": (["run", "--bus", "virtual:x", "--controller", "pid"],
                           "invalid choice: 'pid'"),
    "missing config": (["run", "--bus", "virtual:x", "--config", "/no/such.yaml"],
                       "/no/such.yaml: no such file"),
    "negative duration": (["run", "--bus", "virtual:x", "--duration", "-1"],
                          "--duration must be positive, got -1"),
    "negative duration, sim": (["sim", "--duration", "-1"], "--duration must be positive"),
    "over-rated current limit": (["run", "--bus", "virtual:x", "--config", "{over}"],
                                 "above the drive's rating"),
    "over-rated current limit, emulate": (["emulate", "--bus", "virtual:x", "--config",
                                           "{over}"], "above the drive's rating"),
    "bad fault spec": (["emulate", "--bus", "virtual:x", "--faults", "drop=3"],
                       "drop is a probability"),
    "host fault given to the emulator": (["emulate", "--bus", "virtual:x", "--faults",
                                          "enobufs=0.1"], "'enobufs=0.1' belongs to run"),
    "device fault given to the controller": (["run", "--bus", "virtual:x", "--faults",
                                              "emcy=0x2310@1"], "belongs to emulate"),
    "multicast in the host namespace": (["run", "--bus", "udp_multicast"],
                                        "private network namespace"),
    "status, nonsense bus": (["status", "--bus", "foo:bar"], "unknown interface 'foo'"),
    "estop, over-rated": (["estop", "--bus", "virtual:x", "--config", "{over}"],
                          "above the drive's rating"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_exits_2_without_a_frame(
    name: str, spy: Spy, over_rated: str, capsys: pytest.CaptureFixture[str]
) -> None:
    argv, message = CASES[name]
    assert message
    argv = [a.replace("{over}", over_rated) for a in argv]
    code, _, err = cli(capsys, *argv)
    assert code == 2, err
    assert message in err
    assert "Traceback" not in err
    line = next(ln for ln in err.splitlines() if message in ln)
    assert "error" in line  # one clear line: "sea-hil: error: …" (argparse: "… run: error: …")
    assert spy.frames == []  # not one frame on any bus
    assert spy.buses == []  # no bus was even opened
    if "multicast" not in name:
        assert spy.open_bus_calls == []


def test_the_spy_sees_frames_of_a_good_run(
    spy: Spy, capsys: pytest.CaptureFixture[str]
) -> None:
    """Control: the same spy sees a well-formed in-process run's frames."""
    from sea_hil.config import load_config, override
    from sea_hil.runtime.session import run_in_process

    cfg = override(load_config(None), "test", **{"scenario.duration_s": 0.05})
    res, _ = run_in_process(cfg, "safety-spy")
    assert res.exit_reason == "completed"
    assert len(spy.buses) == 2 and len(spy.frames) > 100
