"""MCAP logging of runs: a non-blocking recorder, the channel schemas, and a reader.

- ``recorder``: ``Recorder`` (background writer thread, bounded queue, counted drops; or
  ``block=True`` for offline runs),
  ``NullRecorder``, ``ChannelSpec``, ``Channel``, ``RecorderStats``.
- ``schemas``: the standard channels (``/sea/state``, ``/sea/timing``, ``/can/frames``,
  ``/sea/events`` as ``foxglove.Log``, ``/joint_states`` as ``foxglove.JointStates``), their
  JSON Schemas, encoders and payload types; ``STATE_FIELDS`` names the per-cycle record.
- ``events``: the event schema (``Event``, ``EventKind``, ``sea_hil.event/1``) of
  ``/sea/events`` and of the ``events`` list in every ``--json``.
- ``cyclelog``: ``CycleLogger``, a run's per-cycle logging (offline and over CAN).
- ``metadata``: names of the standard metadata records and ``run_metadata()``.
- ``reader``: ``LogReader`` and ``read_messages``, with recovery of truncated files.

Imports only the standard library, mcap (zstandard/lz4 through it) and ``sea_hil.errors``.
Errors: ``RecordError(SeaHilError, OSError)``.
"""

from sea_hil.record.errors import RecordError
from sea_hil.record.reader import LogAttachment, LogMessage, LogReader, Recovery, read_messages
from sea_hil.record.recorder import (
    Channel,
    ChannelSpec,
    NullRecorder,
    Recorder,
    RecorderStats,
    RecordSink,
    TopicStats,
)
from sea_hil.record.schemas import (
    STATE_FIELDS,
    TIMING_FIELDS,
    CanFrame,
    JointState,
    JointStates,
    LogEvent,
    LogLevel,
    SeaChannels,
    add_sea_channels,
)

__all__ = [
    "STATE_FIELDS",
    "TIMING_FIELDS",
    "CanFrame",
    "Channel",
    "ChannelSpec",
    "JointState",
    "JointStates",
    "LogAttachment",
    "LogEvent",
    "LogLevel",
    "LogMessage",
    "LogReader",
    "NullRecorder",
    "RecordError",
    "RecordSink",
    "Recorder",
    "RecorderStats",
    "Recovery",
    "SeaChannels",
    "TopicStats",
    "add_sea_channels",
    "read_messages",
]
