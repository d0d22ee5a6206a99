"""The one exception root of sea-hil and its leaves.

Driver errors (:mod:`drivers.errors`) become these where the runtime calls the drivers:
:func:`driver_errors` re-raises ``NodeTimeout`` as ``FeedbackTimeout``, ``NodeError`` as
``DeviceError``, ``BusIoError`` as ``BusError`` and ``EdsError`` as ``ConfigError``, with the
same message, so the CLI maps them to its exit codes.

::

    SeaHilError
    ├── ConfigError(ValueError)        bad or missing configuration      (CLI exit 2)
    ├── UsageError(ValueError)         bad command-line input            (CLI exit 2)
    │   └── InjectionSpecError         a malformed fault spec (sea_hil.injection)
    ├── BusError(OSError)              a CAN bus cannot be opened or used (CLI exit 3)
    │   └── DeviceError                a device answered wrongly or not at all
    │       └── FeedbackTimeout(TimeoutError)  no feedback within its deadline

Inside the 1 kHz cycle a trip is data (a safety status), never an exception: a run that
ended in a latched trip returns it as its exit reason (CLI exit 1).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from drivers.errors import BusIoError, CanOpenError, EdsError, NodeError, NodeTimeout


class SeaHilError(Exception):
    """Root of every error raised on purpose by sea-hil."""


class ConfigError(SeaHilError, ValueError):
    """A configuration file or value is invalid; the message names the file and key path."""


class UsageError(SeaHilError, ValueError):
    """A command-line argument is invalid."""


class BusError(SeaHilError, OSError):
    """A CAN bus cannot be opened, or sending/receiving on it failed."""


class DeviceError(BusError):
    """A CANopen device refused a request, answered wrongly, or did not answer."""


class FeedbackTimeout(DeviceError, TimeoutError):
    """Feedback from a device did not arrive within its deadline."""


# most specific first: NodeTimeout is a NodeError
_FROM_DRIVER: tuple[tuple[type[CanOpenError], type[SeaHilError]], ...] = (
    (NodeTimeout, FeedbackTimeout),
    (NodeError, DeviceError),
    (BusIoError, BusError),
    (EdsError, ConfigError),
)


def from_driver(exc: CanOpenError) -> SeaHilError:
    """The sea-hil error for a driver error, with the same message."""
    for driver_type, ours in _FROM_DRIVER:
        if isinstance(exc, driver_type):
            return ours(str(exc))
    return SeaHilError(str(exc))


@contextmanager
def driver_errors() -> Iterator[None]:
    """Re-raise a driver error in the block (or decorated function) as :func:`from_driver`."""
    try:
        yield
    except CanOpenError as exc:
        raise from_driver(exc) from exc
