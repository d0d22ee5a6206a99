"""Helpers shared by the test folders (``from helpers import config, cli``).

``tests/`` is on ``sys.path`` because the root conftest.py lives there (pytest's rootdir-based
import), so every test module imports this one file.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import pytest

from sea_hil import cli as sea_cli
from sea_hil.config import Config, load_config, override
from sea_hil.cycle import CycleRecord
from sea_hil.runtime.controller import ControllerNode
from sea_hil.sim import SimResult, simulate

REPO = Path(__file__).resolve().parents[1]  # the repository root


def config(**keys: Any) -> Config:
    """The default configuration with dotted keys replaced (``config(**{"plant.load_kg": 2})``)."""
    return override(load_config(None), "test", **keys)


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """Run ``sea-hil argv`` in process; (exit code, stdout, stderr) of this call alone.

    argparse's own usage errors (SystemExit) are returned as their exit code.
    """
    capsys.readouterr()
    try:
        code = sea_cli.main(list(argv))
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


@dataclass
class Trace:
    """An offline run with its records kept (tests only: the library keeps none)."""

    result: SimResult
    records: list[CycleRecord] = field(default_factory=list)
    contact_torque_nm: list[float] = field(default_factory=list)  # true wall torque per cycle
    true_dq_rad_s: list[float] = field(default_factory=list)

    @property
    def config(self) -> Config:
        return self.result.config

    def metrics(self) -> dict[str, Any]:
        return self.result.metrics()


def traced_sim(cfg: Config) -> Trace:
    """``simulate`` keeping every record and the plant's truth per cycle."""
    records: list[CycleRecord] = []
    contact: list[float] = []
    speed: list[float] = []

    def truth(rec: CycleRecord, contact_nm: float, dq: float) -> None:
        records.append(rec)
        contact.append(contact_nm)
        speed.append(dq)

    return Trace(simulate(cfg, truth=truth), records, contact, speed)


def keep_records(node: ControllerNode) -> list[CycleRecord]:
    """The records of ``node``'s coming run, collected through ``RunOptions.on_cycle``."""
    records: list[CycleRecord] = []
    node.opt = replace(node.opt, on_cycle=records.append)
    return records
