"""The event schema, defined once: what a run detected, how it reacted, how it recovered.

An ``Event`` is one detection, reaction or recovery (a collision monitor transition, the
trip, a stop request) or a bring-up milestone. It is logged on ``/sea/events`` (a
``foxglove.Log`` message with two extra keys, ``kind`` and ``values``) and listed, as
``Event.to_json()``, in the ``events`` key of ``sim``, ``run``, ``demo`` and ``report``
``--json``::

    {"t_s": 0.894, "kind": "collision", "level": "warning",
     "text": "collision at 0.894 s: ...", "values": {"state": "contact", "torque_nm": 3.1}}

``EVENT_SCHEMA`` names this version of the schema (``EVENT_JSON_SCHEMA`` is its JSON
Schema); ``TIMING_SCHEMA`` the version of ``/sea/timing`` (``schemas.TIMING_FIELDS``); both
are also in the channels' JSON Schemas (``$comment``). A
reader of an older log (no ``kind``) infers the kind from the text (``kind_of_text``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from sea_hil.cycle import CycleRecord, parse_trip, trip_text
from sea_hil.record.schemas import EVENT_SCHEMA, TIMING_SCHEMA, LogEvent, LogLevel

__all__ = ["EVENT_SCHEMA", "TIMING_SCHEMA", "Event", "EventKind"]

Value = float | int | str | bool | None


class EventKind(Enum):
    """What an event is."""

    COLLISION = "collision"  # a collision monitor transition (contact, recovery, free)
    TRIP = "trip"  # the safety layer latched a trip
    STOP = "stop"  # a stop request (signal, operator) ended the run
    BRINGUP = "bringup"  # a bring-up milestone (devices configured, drive enabled)
    PHASE = "phase"  # the first motion moved on (hold, approach, settle, scenario)
    LIMIT = "limit"  # the reference was clamped inside a soft limit
    LOG = "log"  # anything else (and events of logs older than the schema)


@dataclass(frozen=True)
class Event:
    """One event at ``t_ns`` (ns since the run's start); ``values`` its figures (SI units)."""

    t_ns: int
    kind: EventKind
    level: LogLevel
    text: str
    values: Mapping[str, Value] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The ``sea_hil.event/1`` JSON of the event."""
        return {"t_s": self.t_ns * 1e-9, "kind": self.kind.value,
                "level": self.level.name.lower(), "text": self.text,
                "values": dict(self.values)}  # fmt: skip

    def to_log(self) -> LogEvent:
        """The ``/sea/events`` payload."""
        return LogEvent(self.t_ns, int(self.level), self.text, kind=self.kind.value,
                        values=tuple(self.values.items()))  # fmt: skip


#: The JSON Schema of ``Event.to_json()``.
EVENT_JSON_SCHEMA: dict[str, Any] = {
    "$id": EVENT_SCHEMA,
    "title": "sea_hil.Event",
    "type": "object",
    "properties": {
        "t_s": {"type": "number", "description": "s since the run's start"},
        "kind": {"enum": [k.value for k in EventKind]},
        "level": {"enum": [lv.name.lower() for lv in LogLevel]},
        "text": {"type": "string"},
        "values": {"type": "object", "description": "the event's figures, SI units"},
    },
    "required": ["t_s", "kind", "level", "text", "values"],
    "additionalProperties": False,
}


def kind_of_text(text: str) -> EventKind:
    """The kind of an event logged without one (older logs), from its wording."""
    if parse_trip(text) is not None:
        return EventKind.TRIP
    if text.startswith(("collision", "contact")):
        return EventKind.COLLISION
    if text.startswith("stop requested"):
        return EventKind.STOP
    if text.startswith(("devices configured", "drive OPERATION")):
        return EventKind.BRINGUP
    return EventKind.LOG


def event_of_log(t_ns: int, data: Mapping[str, Any]) -> Event:
    """A ``/sea/events`` message read back (any schema version)."""
    text = str(data.get("message", ""))
    try:
        kind = EventKind(data["kind"])
    except (KeyError, ValueError):
        kind = kind_of_text(text)
    try:
        level = LogLevel(int(data.get("level", 0)))
    except ValueError:
        level = LogLevel.UNKNOWN
    values = data.get("values")
    return Event(t_ns, kind, level, text, dict(values) if isinstance(values, dict) else {})


def cycle_events(rec: CycleRecord, tripped: bool) -> list[Event]:
    """The events of one cycle: the trip (when it latches: ``tripped`` says whether it had
    already), a collision transition."""
    out: list[Event] = []
    st = rec.safe.status
    if st.reason is not None and not tripped:
        out.append(Event(rec.t_ns, EventKind.TRIP, LogLevel.ERROR,
                         trip_text(st.reason, st.detail),
                         {"reason": st.reason.name.lower(), "detail": st.detail,
                          "cycle": rec.cycle}))  # fmt: skip
    coll = st.collision
    if coll is not None and coll.event is not None:
        level = LogLevel.WARNING if coll.in_contact else LogLevel.INFO
        out.append(Event(rec.t_ns, EventKind.COLLISION, level, coll.event,
                         {"state": coll.state.value, "torque_nm": _finite(coll.torque_nm),
                          "contacts": coll.contacts, "cycle": rec.cycle}))  # fmt: skip
    return out


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None
