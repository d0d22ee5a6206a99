"""The exit-code table: which code wins when several apply (every pair of the six), which
exception means which code, and the summary that names each cause."""

from __future__ import annotations

import itertools

import can
import pytest

from sea_hil.errors import BusError, ConfigError, DeviceError, FeedbackTimeout, UsageError
from sea_hil.exit_codes import ExitCode, ExitStatus, code_of, worst
from sea_hil.record.errors import RecordError

#: The issue's order, worst first, written out independently of the module's own table.
ORDER = [4, 1, 3, 2, 130, 0]
MEANING = {0: "ok", 1: "safety fault", 2: "usage", 3: "bus", 4: "internal", 130: "interrupted"}


def test_the_six_codes() -> None:
    assert sorted(int(c) for c in ExitCode) == sorted(ORDER)
    for code, word in MEANING.items():
        assert word in ExitCode(code).label


@pytest.mark.parametrize(("a", "b"), list(itertools.product(ORDER, repeat=2)))
def test_the_worst_of_two_wins(a: int, b: int) -> None:
    expected = ORDER[min(ORDER.index(a), ORDER.index(b))]
    assert worst([a, b]) == expected
    status = ExitStatus()
    status.add(a, "first")
    status.add(b, "second")
    assert status.code == expected
    causes = sorted((c for c in (a, b) if c != 0), key=ORDER.index)  # worst first, both kept
    assert [c["code"] for c in status.to_json()] == causes
    for code in {a, b} - {0}:  # the summary names each cause
        assert ExitCode(code).label in status.summary()
    assert status.summary().startswith(f"exit {expected}")


def test_no_cause_is_ok() -> None:
    assert worst([]) == 0
    assert ExitStatus().code == 0


@pytest.mark.parametrize(
    ("exc", "code"),
    [
        (UsageError("x"), 2),
        (ConfigError("x"), 2),
        (RecordError("x"), 2),  # storage
        (PermissionError(13, "denied"), 2),
        (ModuleNotFoundError("No module named 'matplotlib'", name="matplotlib"), 2),
        (BusError("x"), 3),
        (DeviceError("x"), 3),
        (FeedbackTimeout("x"), 3),
        (can.CanOperationError("x"), 3),
        (KeyboardInterrupt(), 130),
        (RuntimeError("x"), 4),
        (KeyError("scheduler"), 4),
        (NameError("x"), 4),
        (ModuleNotFoundError("No module named 'sea_hil.x'", name="sea_hil.x"), 4),
    ],
)
def test_exception_codes(exc: BaseException, code: int) -> None:
    assert code_of(exc) == code
