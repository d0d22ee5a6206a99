"""The drivers' error tree, and its mapping to sea-hil errors at the runtime boundary."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from drivers.cia301.sdo_client import SdoProtocolError
from drivers.cia301.sdo_codec import AbortCode, SdoAborted
from drivers.errors import BusIoError, CanOpenError, EdsError, NodeError, NodeTimeout
from sea_hil.errors import (
    BusError,
    ConfigError,
    DeviceError,
    FeedbackTimeout,
    SeaHilError,
    driver_errors,
    from_driver,
)

DRIVERS = Path(__file__).resolve().parents[2] / "drivers"


def test_leaves_are_also_builtins() -> None:
    assert issubclass(EdsError, ValueError) and issubclass(BusIoError, OSError)
    assert issubclass(NodeTimeout, TimeoutError) and issubclass(NodeTimeout, NodeError)
    assert issubclass(SdoProtocolError, SdoAborted) and issubclass(SdoAborted, NodeError)
    assert not issubclass(CanOpenError, SeaHilError)


@pytest.mark.parametrize(
    ("raised", "expected"),
    [
        (NodeTimeout("node 1: no SDO response for 0x1000:00"), FeedbackTimeout),
        (SdoAborted(AbortCode.READ_ONLY, 0x1000, 0), DeviceError),
        (SdoProtocolError(AbortCode.INVALID_COMMAND, 0x6040, 0), DeviceError),
        (NodeError("node 1: device type 0 is not CiA 402"), DeviceError),
        (BusIoError("CAN send failed on virtual: full"), BusError),
        (EdsError("x.eds: PDO 0x1A00 maps 9 bytes (> 8)"), ConfigError),
        (CanOpenError("anything else"), SeaHilError),
    ],
)
def test_driver_errors_become_the_sea_hil_error_with_the_same_message(
    raised: CanOpenError, expected: type[SeaHilError]
) -> None:
    assert type(from_driver(raised)) is expected
    with pytest.raises(expected) as caught, driver_errors():
        raise raised
    assert str(caught.value) == str(raised) and caught.value.__cause__ is raised


def test_driver_errors_leave_other_errors_alone() -> None:
    @driver_errors()
    def fails() -> None:
        raise ValueError("not a driver error")

    with pytest.raises(ValueError, match="not a driver error") as caught:
        fails()
    assert not isinstance(caught.value, SeaHilError)


def test_drivers_import_nothing_from_sea_hil() -> None:
    offenders = []
    for path in sorted(DRIVERS.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = (
                [a.name for a in node.names] if isinstance(node, ast.Import)
                else [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            )  # fmt: skip
            offenders += [f"{path.name}: {n}" for n in names if n.split(".")[0] == "sea_hil"]
    assert offenders == []
