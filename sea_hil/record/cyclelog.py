"""Per-cycle logging, the same for a run over CAN and the offline recorder (``record_sim``).

Each cycle: its state (/sea/state), its events (collision monitor transitions, the trip once,
worded by ``cycle.trip_text``), and, over CAN, its timing (/sea/timing), every tenth cycle the
joint states (/sea/joint_states), and frames (/sea/can). Events are also kept in ``events``
(``events.Event``, at most ``MAX_EVENTS``) for the run's result: per transition, not per
cycle. Whether ``put`` waits for room is the sink's choice (``Recorder(block=...)``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from sea_hil.cycle import CycleRecord
from sea_hil.record.events import Event, EventKind, Value, cycle_events
from sea_hil.record.recorder import RecordSink
from sea_hil.record.schemas import (
    CanFrame,
    JointState,
    JointStates,
    LogLevel,
    SeaChannels,
    add_sea_channels,
)

JOINT_STATES_EVERY = 10  # cycles between /sea/joint_states messages
MAX_EVENTS = 1000  # events kept in memory for the result (all are logged)


@dataclass(frozen=True, slots=True)
class TimingRecord:
    """Payload of /sea/timing (field names = the recorder's TIMING_FIELDS), µs."""

    period_error_us: float
    compute_us: float
    feedback_latency_us: float
    overrun: bool


class CycleLogger:
    """Writes a run's cycles and events to ``sink`` (None: keeps the event texts only)."""

    def __init__(self, sink: RecordSink | None) -> None:
        self.sink = sink
        self.channels: SeaChannels | None = None if sink is None else add_sea_channels(sink)
        self.events: list[Event] = []
        self.events_omitted = 0  # events past MAX_EVENTS (logged, not kept)
        self._tripped = False
        self._phase = "scenario"  # a run without a first motion logs no phase event
        self._clamped = False

    @property
    def logs_frames(self) -> bool:
        return self.channels is not None

    def event(self, t_ns: int, kind: EventKind, level: LogLevel, text: str,
              values: Mapping[str, Value] | None = None) -> None:  # fmt: skip
        """An event at ``t_ns`` (ns since the start of the run; clamped at 0)."""
        self.add(Event(max(0, t_ns), kind, level, text, dict(values or {})))

    def add(self, event: Event) -> None:
        """Keep (up to MAX_EVENTS) and log one event."""
        if len(self.events) < MAX_EVENTS:
            self.events.append(event)
        else:
            self.events_omitted += 1
        if self.sink is not None and self.channels is not None:
            self.sink.put(self.channels.events, event.t_ns, event.to_log())

    def cycle_events(self, rec: CycleRecord) -> None:
        """The events of one cycle: a phase change, the reference clamped at a soft limit
        (once), the trip (once, when it latches), a collision transition."""
        if rec.phase != self._phase:
            self._phase = rec.phase
            self.event(rec.t_ns, EventKind.PHASE, LogLevel.INFO,
                       f"phase {rec.phase} from t = {rec.t_s:.3f} s", {"phase": rec.phase})
        if rec.reference_clamped and not self._clamped:
            self._clamped = True
            self.event(rec.t_ns, EventKind.LIMIT, LogLevel.WARNING,
                       f"reference beyond a soft limit: q_d clamped to "
                       f"{math.degrees(rec.q_d_rad):.2f}°", {"q_d_rad": rec.q_d_rad})
        for event in cycle_events(rec, self._tripped):
            self._tripped = self._tripped or event.kind is EventKind.TRIP
            self.add(event)

    def events_json(self) -> list[dict[str, object]]:
        """The ``events`` of ``--json``."""
        return [e.to_json() for e in self.events]

    def state(self, rec: CycleRecord) -> None:
        if self.sink is not None and self.channels is not None:
            self.sink.put(self.channels.state, rec.t_ns, rec)

    def timing(self, rec: CycleRecord, timing: TimingRecord) -> None:
        """The cycle's timing and, every JOINT_STATES_EVERY cycles, its joint states."""
        if self.sink is None or self.channels is None:
            return
        self.sink.put(self.channels.timing, rec.t_ns, timing)
        if rec.cycle % JOINT_STATES_EVERY == 0:
            joints = (
                JointState("link", rec.q_rad, rec.dq_rad_s, rec.spring_torque_nm),
                JointState("motor", rec.theta_rad, rec.dtheta_rad_s, rec.safe.torque_nm),
            )
            self.sink.put(self.channels.joint_states, rec.t_ns, JointStates(rec.t_ns, joints))

    def frame(self, t_ns: int, arbitration_id: int, extended: bool, dlc: int, data: bytes,
              received: bool) -> None:  # fmt: skip
        """A CAN frame at ``t_ns`` (clamped at 0)."""
        if self.sink is not None and self.channels is not None:
            t = max(0, t_ns)
            frame = CanFrame(t, arbitration_id, extended, dlc, data, received)
            self.sink.put(self.channels.frames, t, frame)
