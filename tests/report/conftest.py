"""Logs to report on, made once per module: in-process lockstep runs (virtual bus) and sims."""

from __future__ import annotations

import itertools
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from helpers import config

from sea_hil.cli.output import to_json
from sea_hil.config import Config
from sea_hil.cycle import CycleRecord
from sea_hil.runtime.controller import RunResult
from sea_hil.runtime.emulator import PlantEmulator
from sea_hil.runtime.session import open_recorder, run_in_process, run_summary

_channels = itertools.count()


@dataclass
class LoggedRun:
    path: Path
    result: RunResult
    records: list[CycleRecord]  # every cycle's record (collected for the tests)
    summary: dict[str, Any]  # what `run --json` prints for it (through to_json, as JSON)


def logged_run(
    path: Path, cfg: Config, on_emulator: Callable[[PlantEmulator], None] | None = None
) -> LoggedRun:
    """A lockstep run over the CAN stack, logged as `sea-hil run --out path` logs it."""
    sink = open_recorder(path, cfg, ["sea-hil", "run", "--out", str(path)], None, block=True)
    records: list[CycleRecord] = []
    try:
        res, _ = run_in_process(cfg, f"report-test-{next(_channels)}", recorder=sink,
                                on_emulator=on_emulator, on_cycle=records.append)
    finally:
        sink.close()
    m = run_summary(res)
    m["log"] = str(path)  # as cmd_run adds it
    return LoggedRun(path, res, records, json.loads(to_json(m)))


@pytest.fixture(scope="module")
def l1_run(tmp_path_factory: pytest.TempPathFactory) -> LoggedRun:
    """2 s of L1-RRC at the nominal load."""
    path = tmp_path_factory.mktemp("l1") / "l1rrc.mcap"
    return logged_run(path, config(**{"scenario.duration_s": 2.0}))


@pytest.fixture(scope="module")
def rrc_run(tmp_path_factory: pytest.TempPathFactory) -> LoggedRun:
    """0.5 s of RRC with a load mismatch."""
    path = tmp_path_factory.mktemp("rrc") / "rrc.mcap"
    return logged_run(path, config(**{"scenario.duration_s": 0.5, "controller.kind": "rrc",
                                      "plant.load_kg": 2.25}))
