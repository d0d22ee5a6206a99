"""Shared by the benchmark parts: paths, the stack's percentile, formatting, children."""

from __future__ import annotations

import json
import math
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

from sea_hil.summary.timing import percentile  # nearest rank, as `run --json`

ROOT = Path(__file__).resolve().parents[2]
ENTRY = ROOT / "tools" / "bench.py"  # the entry point; ``--child`` runs one child


PYTHON = sys.executable


SEA_HIL = str(Path(PYTHON).with_name("sea-hil"))


EMULATOR_PREFIX: list[str] = []  # --emulator-prefix, e.g. ["chrt", "-f", "40"] (experiments)


def stats(values: list[float]) -> dict[str, float]:
    """p50/p99/max with the stack's own percentile (nearest rank)."""
    if not values:
        return {"p50": math.nan, "p99": math.nan, "max": math.nan}
    return {"p50": percentile(values, 50) or 0.0, "p99": percentile(values, 99) or 0.0,
            "max": max(values)}  # fmt: skip


def med(values: list[float]) -> float:
    return statistics.median(values) if values else math.nan


def fmt(x: float, digits: int = 1) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def log(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def run_child(
    ns: str | None, params: dict[str, Any], profile: Path | None = None
) -> dict[str, Any]:
    """This script with ``--child`` (in ``ns`` when given); returns the child's JSON result."""
    cmd = [PYTHON, str(ENTRY), "--child", json.dumps(params)]
    if profile is not None:
        cmd = [str(Path(PYTHON).with_name("py-spy")), "record", "--nonblocking", "-r", "997",
               "-f", "raw", "-o", str(profile), "--", *cmd]  # fmt: skip
    if ns is not None:
        cmd = ["ip", "netns", "exec", ns, *cmd]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        raise RuntimeError(f"child {params['kind']} failed ({done.returncode}):\n{done.stderr}")
    last = [line for line in done.stdout.splitlines() if line.startswith("{")][-1]  # not py-spy's
    result: dict[str, Any] = json.loads(last)
    return result
