"""Per-cycle logging, the same for a run over CAN and the offline recorder (``record_sim``).

Each cycle: its state (/sea/state), its events (collision monitor transitions, the trip once,
worded by ``cycle.trip_text``), and, over CAN, its timing (/sea/timing), every tenth cycle the
joint states (/sea/joint_states), and frames (/sea/can). Events are also kept in ``events``
(text only) for the run's result. Nothing here blocks: the sink drops rather than waits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sea_hil.cycle import CycleRecord, trip_text
from sea_hil.record.recorder import RecordSink
from sea_hil.record.schemas import (
    CanFrame,
    JointState,
    JointStates,
    LogEvent,
    LogLevel,
    SeaChannels,
    add_sea_channels,
)

JOINT_STATES_EVERY = 10  # cycles between /sea/joint_states messages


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
        self.events: list[str] = []
        self._tripped = False
        self._phase = "scenario"  # a run without a first motion logs no phase event
        self._clamped = False

    @property
    def logs_frames(self) -> bool:
        return self.channels is not None

    def event(self, t_ns: int, level: LogLevel, text: str) -> None:
        """An event at ``t_ns`` (ns since the start of the run; clamped at 0)."""
        self.events.append(text)
        if self.sink is not None and self.channels is not None:
            t = max(0, t_ns)
            self.sink.put(self.channels.events, t, LogEvent(t, int(level), text))

    def cycle_events(self, rec: CycleRecord) -> None:
        """The events of one cycle: a phase change, the reference clamped at a soft limit
        (once), the trip (once, when it latches), a collision transition."""
        if rec.phase != self._phase:
            self._phase = rec.phase
            self.event(rec.t_ns, LogLevel.INFO, f"phase {rec.phase} from t = {rec.t_s:.3f} s")
        if rec.reference_clamped and not self._clamped:
            self._clamped = True
            self.event(rec.t_ns, LogLevel.WARNING,
                       f"reference beyond a soft limit: q_d clamped to "
                       f"{math.degrees(rec.q_d_rad):.2f}°")  # fmt: skip
        st = rec.safe.status
        if st.reason is not None and not self._tripped:
            self._tripped = True
            self.event(rec.t_ns, LogLevel.ERROR, trip_text(st.reason, st.detail))
        coll = st.collision
        if coll is not None and coll.event is not None:
            level = LogLevel.WARNING if coll.in_contact else LogLevel.INFO
            self.event(rec.t_ns, level, coll.event)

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
