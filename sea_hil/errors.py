"""The one exception root of sea-hil and its leaves.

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
