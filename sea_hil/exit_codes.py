"""The exit codes of ``sea-hil``, which error means which, and how several combine into one.

====  ==============================  ====================================================
code  meaning                         e.g.
====  ==============================  ====================================================
0     ok
1     safety fault                    the run ended in a latched trip
2     usage, configuration, storage   a bad flag, an invalid YAML file, ``--out`` exists,
                                      the log is incomplete, no bus named anywhere
3     bus or device                   the bus cannot be opened (or its vendor library is
                                      missing), a drive does not answer
4     internal error                  an unexpected exception (a bug); traceback in a file
130   interrupted                     Ctrl-C or SIGTERM (the drive was brought down)
====  ==============================  ====================================================

When several apply, the worst wins: 4 > 1 > 3 > 2 > 130 (> 0), and the summary names each
(:class:`ExitStatus`).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from enum import IntEnum

import can

from sea_hil.errors import BusError, SeaHilError


class ExitCode(IntEnum):
    OK = 0
    SAFETY_FAULT = 1
    USAGE = 2  # usage, configuration or storage
    BUS = 3  # bus or device
    INTERNAL = 4
    INTERRUPTED = 130

    @property
    def label(self) -> str:
        return LABELS[self]


LABELS = {
    ExitCode.OK: "ok",
    ExitCode.SAFETY_FAULT: "safety fault",
    ExitCode.USAGE: "usage, configuration or storage error",
    ExitCode.BUS: "bus or device error",
    ExitCode.INTERNAL: "internal error",
    ExitCode.INTERRUPTED: "interrupted",
}

#: Worst first: when several codes apply, the first of these wins.
PRECEDENCE = (
    ExitCode.INTERNAL,
    ExitCode.SAFETY_FAULT,
    ExitCode.BUS,
    ExitCode.USAGE,
    ExitCode.INTERRUPTED,
    ExitCode.OK,
)


def worst(codes: Iterable[int]) -> ExitCode:
    """The code that wins among ``codes`` (OK for none). Raises ValueError for an unknown one."""
    found = {ExitCode(c) for c in codes}
    return next(c for c in PRECEDENCE if c in found or c is ExitCode.OK)


#: Exception classes and their codes, first match wins (anything else is INTERNAL).
EXCEPTION_CODES: tuple[tuple[type[BaseException], ExitCode], ...] = (
    (KeyboardInterrupt, ExitCode.INTERRUPTED),
    (BusError, ExitCode.BUS),  # DeviceError, FeedbackTimeout included
    (SeaHilError, ExitCode.USAGE),  # ConfigError, UsageError, RecordError (storage)
    (can.CanError, ExitCode.BUS),  # python-can, where sea-hil did not wrap it
    (OSError, ExitCode.USAGE),  # a file that cannot be written: storage
)

#: Top-level packages of this project: a module of theirs that is missing is a bug (exit 4).
OWN_PACKAGES = ("sea_hil", "drivers")


def code_of(exc: BaseException) -> ExitCode:
    """The exit code of an exception that ended a command."""
    if isinstance(exc, ModuleNotFoundError):  # a dependency that is not installed
        own = (exc.name or "").partition(".")[0] in OWN_PACKAGES
        return ExitCode.INTERNAL if own else ExitCode.USAGE
    return next((code for cls, code in EXCEPTION_CODES if isinstance(exc, cls)),
                ExitCode.INTERNAL)  # fmt: skip


@dataclass(frozen=True)
class Cause:
    """One reason for a non-zero exit, e.g. ``Cause(SAFETY_FAULT, "following_error at 1.2 s")``."""

    code: ExitCode
    detail: str = ""

    def __str__(self) -> str:
        return f"{self.code.label} ({self.detail})" if self.detail else self.code.label


@dataclass
class ExitStatus:
    """Everything that went wrong in one command; its exit code is the worst of them."""

    causes: list[Cause] = field(default_factory=list)

    def add(self, code: int, detail: str = "") -> None:
        """Record a cause (OK is not one; a bare code already recorded adds nothing)."""
        code = ExitCode(code)
        if code is ExitCode.OK or (not detail and any(c.code is code for c in self.causes)):
            return
        self.causes.append(Cause(code, detail))

    @property
    def code(self) -> ExitCode:
        return worst(c.code for c in self.causes)

    def ordered(self) -> list[Cause]:
        """The causes, worst first (in the order they happened among equals)."""
        return sorted(self.causes, key=lambda c: PRECEDENCE.index(c.code))

    def summary(self) -> str:
        """``exit 1: safety fault (…); usage, configuration or storage error (…)``."""
        return f"exit {int(self.code)}: " + "; ".join(str(c) for c in self.ordered())

    def to_json(self) -> list[dict[str, object]]:
        """The causes for ``--json``, worst first: ``[{"code": 1, "kind": …, "detail": …}]``."""
        return [{"code": int(c.code), "kind": c.code.label, "detail": c.detail}
                for c in self.ordered()]  # fmt: skip
