"""Standard metadata of a run: names of the metadata records and the run's provenance.

A sea-hil log carries these metadata records (name → key → value, all strings):

- ``sea_hil.run``: ``run_metadata()``: package version, git commit, command line, bus.
- ``sea_hil.config``: ``{"yaml": <resolved configuration as YAML>, "source": <file path>}``.
- ``sea_hil.controller``: controller parameters, one key per parameter (``str`` of its value).
- ``sea_hil.confirmation``: ``confirmation_metadata()``: whether enabling the drive needed a
  confirmation and how it was given (terminal answer, ``--yes``, or not needed), with the plan.

and the configuration file itself as an attachment (media type ``CONFIG_MEDIA_TYPE``).
"""

from __future__ import annotations

import importlib.metadata
import platform
import shlex
import subprocess
from collections.abc import Sequence
from pathlib import Path

RUN = "sea_hil.run"
CONFIG = "sea_hil.config"
CONTROLLER = "sea_hil.controller"
CONFIRMATION = "sea_hil.confirmation"
CONFIG_MEDIA_TYPE = "application/yaml"

_SOURCE_DIR = Path(__file__).resolve().parent


def package_version() -> str:
    """The installed sea-hil version, else the source tree's ``__version__``."""
    try:
        return importlib.metadata.version("sea-hil")
    except importlib.metadata.PackageNotFoundError:
        import sea_hil

        return sea_hil.__version__


def git_commit(directory: Path = _SOURCE_DIR) -> str | None:
    """The commit of the git checkout holding ``directory``, ``+dirty`` if tracked files
    changed; None when not in a checkout or git is missing (waits at most 2 s)."""

    def git(*args: str) -> str:
        done = subprocess.run(
            ["git", "-C", str(directory), *args],
            capture_output=True,
            text=True,
            timeout=2,
            check=True,
        )
        return done.stdout.strip()

    try:
        commit = git("rev-parse", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return None
    return commit + ("+dirty" if dirty else "")


def run_metadata(argv: Sequence[str], bus_interface: str, bus_channel: str) -> dict[str, str]:
    """The ``sea_hil.run`` record: version, commit ("unknown" if not known), command line,
    Python version and the CAN bus (python-can interface and channel)."""
    return {
        "package_version": package_version(),
        "git_commit": git_commit() or "unknown",
        "command_line": shlex.join(argv),
        "python": platform.python_version(),
        "bus_interface": bus_interface,
        "bus_channel": bus_channel,
    }


def confirmation_metadata(
    how: str, bus_kind: str, confirmed: bool, plan_json: str, answer: str | None = None
) -> dict[str, str]:
    """The ``sea_hil.confirmation`` record. ``how``: ``terminal``, ``--yes`` or
    ``not needed: <kind> interface``; ``answer``: what was typed at the terminal."""
    out = {"how": how, "bus_kind": bus_kind, "confirmed": "yes" if confirmed else "no",
           "plan": plan_json}  # fmt: skip
    if answer is not None:
        out["answer"] = answer
    return out
