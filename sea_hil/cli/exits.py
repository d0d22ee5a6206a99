"""What stderr says when a command ends in an exception, and the traceback file of exit 4.

The codes and which wins are in sea_hil/exit_codes.py. An unexpected exception (a bug) is one
line, ``sea-hil: internal error: <Type>: <message>; traceback in FILE``, with the traceback,
the command line and the versions in FILE under ``$XDG_STATE_HOME/sea-hil/`` (default
``~/.local/state/sea-hil/``), or the system's temporary folder when that cannot be written.
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import sys
import tempfile
import traceback
from collections.abc import Sequence
from pathlib import Path

import can

from sea_hil import __version__
from sea_hil.exit_codes import ExitCode, ExitStatus, code_of

#: The exit-code lines of ``--help`` (every command that talks to a bus repeats them).
EXIT_EPILOG = (
    "Exit codes: 0 ok, 1 safety fault, 2 usage, configuration or storage error, 3 bus or device "
    "error, 4 internal error (a bug: one line on stderr, the traceback in a file under "
    "$XDG_STATE_HOME/sea-hil/, default ~/.local/state/sea-hil/), 130 interrupted (the drive "
    "was brought down). When several apply the worst wins: 4 > 1 > 3 > 2 > 130, and stderr "
    "names each."
)


def traceback_dir() -> Path:
    """``$XDG_STATE_HOME/sea-hil`` (default ``~/.local/state/sea-hil``)."""
    state = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(state) / "sea-hil"


def write_traceback(exc: BaseException, argv: Sequence[str]) -> Path | None:
    """Write the traceback of ``exc`` to a new file; its path, or None when nothing could be
    written (neither the state folder nor the temporary folder)."""
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S-%f")[:-3]
    text = (
        f"sea-hil {__version__}, Python {platform.python_version()}, python-can "
        f"{can.__version__}, {platform.platform()}\n"
        f"command: {' '.join(argv)}\n\n"
        + "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    )
    for folder in (traceback_dir(), Path(tempfile.gettempdir())):
        path = folder / f"traceback-{stamp}-{os.getpid()}.txt"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            with path.open("x", encoding="utf-8") as f:
                f.write(text)
        except OSError:
            continue
        return path
    return None


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def report_exception(exc: BaseException, status: ExitStatus, argv: Sequence[str]) -> None:
    """Print the one line for ``exc`` on stderr and record its code in ``status``."""
    code = code_of(exc)
    message = _one_line(exc)
    if code is ExitCode.INTERRUPTED:
        line, detail = "sea-hil: interrupted", "Ctrl-C"
    elif code is ExitCode.INTERNAL:
        detail = f"{type(exc).__name__}: {message}"
        path = write_traceback(exc, argv)
        where = f"traceback in {path}" if path else "the traceback could not be saved"
        line = f"sea-hil: internal error: {detail}; {where}"
        if path is None:
            traceback.print_exception(type(exc), exc, exc.__traceback__, file=sys.stderr)
    elif isinstance(exc, ModuleNotFoundError):
        package = (exc.name or "?").partition(".")[0]
        detail = f"missing Python package {package!r}"
        line = (f"sea-hil: error: {detail}: install it (pip install {package}) or the "
                "sea-hil extra that needs it")  # fmt: skip
    else:
        detail = message
        line = f"sea-hil: {'bus error' if code is ExitCode.BUS else 'error'}: {message}"
    print(line, file=sys.stderr)
    status.add(code, detail)
