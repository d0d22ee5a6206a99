"""Every error path of ``run`` ends with the right exit code and one clear line, the bus shut
down (no python-can "not properly shut down" warning: the ``spy`` fixture) and, where the drive
was enabled, the drive brought down (disabled, both nodes NMT-stopped)."""

from __future__ import annotations

import json
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from sea_hil.cli import hil
from sea_hil.runtime.controller import ControllerNode

from .conftest import BusSpy, Emulator, fresh_channel, run_cli

RUN = ("run", "--lockstep", "--no-log", "--duration", "0.2")


def fail_at_cycle(monkeypatch: pytest.MonkeyPatch, exc: BaseException, k: int = 50) -> None:
    """Make the controller's cycle ``k`` raise ``exc`` (an error inside the loop)."""
    real: Callable[..., Any] = ControllerNode._step

    def step(self: ControllerNode, cycle: int, *args: Any) -> Any:
        if cycle == k:
            raise exc
        return real(self, cycle, *args)

    monkeypatch.setattr(ControllerNode, "_step", step)


def test_internal_error_exits_4_with_one_line_and_a_traceback_file(
    clean_env: Path, spy: BusSpy, emulator: Emulator, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str], tmp_path: Path,
) -> None:  # fmt: skip
    fail_at_cycle(monkeypatch, RuntimeError("injected for the test"))
    code, out, err = run_cli(capsys, *RUN, "--bus", f"virtual:{emulator.channel}")
    assert code == 4, err
    assert out == ""
    m = re.fullmatch(r"sea-hil: internal error: RuntimeError: injected for the test; "
                     r"traceback in (\S+)\n", err)  # fmt: skip
    assert m, err
    trace = Path(m.group(1))
    assert trace.parent == tmp_path / "state" / "sea-hil"
    text = trace.read_text()
    assert "Traceback (most recent call last)" in text and "in run" in text
    assert "RuntimeError: injected for the test" in text and "command: sea-hil run" in text
    emulator.stop()
    assert emulator.brought_down()


def test_a_fault_then_an_internal_error_exits_4_naming_both(
    clean_env: Path, spy: BusSpy, emulator: Emulator, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    """The worst wins (4 > 1) and the summary names each."""

    def broken_table(m: dict[str, Any]) -> str:
        raise KeyError("a bug in the summary")

    monkeypatch.setattr(hil, "metrics_table", broken_table)
    code, _, err = run_cli(capsys, *RUN, "--bus", f"virtual:{emulator.channel}",
                           "--faults", "rxerror@0.05")  # fmt: skip
    assert code == 4, err
    lines = err.splitlines()
    assert lines[0].startswith("sea-hil: internal error: KeyError: 'a bug in the summary'")
    assert re.fullmatch(r"sea-hil: exit 4: internal error \(KeyError: .*\); "
                        r"safety fault \(\w+ at [0-9.]+ s\)", lines[-1]), err  # fmt: skip
    emulator.stop()
    assert emulator.brought_down()


def test_a_fault_exits_1_and_json_names_it(
    clean_env: Path, spy: BusSpy, emulator: Emulator, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run_cli(capsys, *RUN, "--bus", f"virtual:{emulator.channel}",
                             "--faults", "rxerror@0.05", "--json")  # fmt: skip
    assert code == 1, err
    assert '"exit_code": 1' in out and '"kind": "safety fault"' in out
    emulator.stop()
    assert emulator.brought_down()


def test_bus_error_exits_3_and_closes_the_bus(
    clean_env: Path, spy: BusSpy, capsys: pytest.CaptureFixture[str]
) -> None:
    """Nobody answers on the channel: the SDO configuration times out."""
    code, _, err = run_cli(capsys, *RUN, "--bus", f"virtual:{fresh_channel()}")
    assert code == 3, err
    assert err.startswith("sea-hil: bus error: ") and err.count("\n") == 1
    assert spy.frames  # it tried (and brought down what it could)


def test_interrupt_in_the_loop_exits_130_and_brings_the_drive_down(
    clean_env: Path, spy: BusSpy, emulator: Emulator, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    fail_at_cycle(monkeypatch, KeyboardInterrupt(), k=10)
    code, _, err = run_cli(capsys, *RUN, "--bus", f"virtual:{emulator.channel}")
    assert code == 130, err
    assert err == "sea-hil: interrupted\n"
    emulator.stop()
    assert emulator.brought_down()


def test_out_exists_exits_2_and_closes_the_bus(
    clean_env: Path, spy: BusSpy, emulator: Emulator, tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    out = tmp_path / "exists.mcap"
    out.write_bytes(b"keep me")
    code, _, err = run_cli(capsys, "run", "--lockstep", "--bus", f"virtual:{emulator.channel}",
                           "--out", str(out))  # fmt: skip
    assert code == 2, err
    assert "exists" in err.lower() and err.count("\n") == 1
    assert out.read_bytes() == b"keep me"
    assert spy.frames == []  # refused before a frame went out


def test_missing_matplotlib_is_not_an_internal_error(
    clean_env: Path, spy: BusSpy, monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    """``demo`` writes its plot last; without matplotlib that is one line, not a traceback."""
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    short = tmp_path / "short.yaml"
    short.write_text("scenario:\n  duration_s: 0.02\n")
    code, _, err = run_cli(capsys, "demo", "--config", str(short), "--out",
                           str(tmp_path / "demo" / "d.mcap"))  # fmt: skip
    assert code in (0, 2), err
    assert "Traceback" not in err and "internal error" not in err
    assert "matplotlib" in err, err


def test_report_json_of_a_faulted_lockstep_run_is_its_run_json(
    clean_env: Path, spy: BusSpy, emulator: Emulator, tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    """``report --json`` prints the dict ``run --json`` printed, but the command's exit code and
    causes (report's own exit is 0: it read the log)."""
    log = tmp_path / "run.mcap"
    code, run_out, err = run_cli(capsys, "run", "--lockstep", "--duration", "0.2", "--bus",
                                 f"virtual:{emulator.channel}", "--faults", "rxerror@0.05",
                                 "--json", "--out", str(log))  # fmt: skip
    assert code == 1, err
    code, report_out, err = run_cli(capsys, "report", str(log), "--json")
    assert code == 0, err
    run = json.loads(run_out)
    assert run.pop("exit_code") == 1 and run.pop("exit_causes")[0]["kind"] == "safety fault"
    assert json.loads(report_out) == run
