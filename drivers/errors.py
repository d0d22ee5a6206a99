"""The one exception root of the CANopen drivers and its leaves (imports nothing, not even can).

::

    CanOpenError
    ├── EdsError(ValueError)        an EDS the codecs cannot use (e.g. a PDO mapping)
    ├── BusIoError(OSError)         the bus refused a frame, or receiving failed
    └── NodeError                   a node refused a request, answered wrongly, or not at all
        ├── SdoAborted              an SDO transfer was aborted (:mod:`drivers.cia301.sdo_codec`)
        │   └── SdoProtocolError    the server broke the protocol (:mod:`drivers.cia301.sdo_client`)
        └── NodeTimeout(TimeoutError)  no answer within its deadline

Only bring-up, SDO and plain bus helpers raise; the 1 kHz receive paths count, never raise.
An application maps these to its own errors where it calls the drivers, as python-can maps
``OSError`` to its own.
"""

from __future__ import annotations


class CanOpenError(Exception):
    """Root of every error the drivers raise on purpose."""


class EdsError(CanOpenError, ValueError):
    """An EDS describes an object or PDO inconsistently; the message names the EDS."""


class BusIoError(CanOpenError, OSError):
    """Sending a frame or receiving from the bus failed."""


class NodeError(CanOpenError):
    """A CANopen node refused a request, answered wrongly, or did not answer."""


class NodeTimeout(NodeError, TimeoutError):
    """A node did not answer within its deadline."""
