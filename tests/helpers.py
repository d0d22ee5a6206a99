"""Helpers shared by the test folders (``from helpers import config, cli``).

``tests/`` is on ``sys.path`` because the root conftest.py lives there (pytest's rootdir-based
import), so every test module imports this one file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from sea_hil import cli as sea_cli
from sea_hil.config import Config, load_config, override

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
