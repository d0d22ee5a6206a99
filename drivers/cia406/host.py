"""The controller's view of the link encoder: TPDO1 decoded into link angle and speed.

Per cycle, after the SYNC: ``host.receive(msg, t_ns)`` for each frame, then read
``host.feedback`` (its ``t_ns`` tells how fresh it is) and ``host.check_heartbeat(t_ns)``.
"""

from __future__ import annotations

from dataclasses import dataclass

from drivers.cia301.host_node import HostNode
from drivers.cia406.objects import DEFAULT_INCREMENTS_PER_REV, DEFAULT_NODE_ID, load_od
from drivers.scale import PositionScale

MS = 1_000_000  # ns


@dataclass(frozen=True, slots=True)
class EncoderFeedback:
    """Latest decoded encoder sample. ``t_ns`` is -1 until the first TPDO arrives."""

    position_inc: int  # 0x6004
    speed_inc_s: int  # 0x6030:01
    position_rad: float  # link angle q, rad
    velocity_rad_s: float  # link velocity, rad/s
    t_ns: int  # arrival of the last TPDO1
    samples: int  # TPDO1 frames received so far


class EncoderHost(HostNode):
    """Host side of the CiA 406 link encoder (resolution ``increments_per_rev``, 0x6001)."""

    def __init__(
        self,
        node_id: int = DEFAULT_NODE_ID,
        *,
        increments_per_rev: int = DEFAULT_INCREMENTS_PER_REV,
        heartbeat_timeout_ns: int = 50 * MS,
    ) -> None:
        super().__init__(node_id, load_od(node_id), heartbeat_timeout_ns)
        self.scale = PositionScale(increments_per_rev)  # 0x6004/0x6030 ↔ rad
        self._position = 0
        self._speed = 0
        self._t_ns = -1
        self._samples = 0
        self._feedback: EncoderFeedback | None = None  # snapshot of the above, built on demand

    @property
    def feedback(self) -> EncoderFeedback:
        """Latest feedback (values as of its ``t_ns``); one snapshot per received TPDO."""
        if self._feedback is None:
            self._feedback = EncoderFeedback(
                self._position,
                self._speed,
                self.scale.to_rad(self._position),
                self.scale.to_rad(self._speed),
                self._t_ns,
                self._samples,
            )
        return self._feedback

    def _on_tpdo(self, slot: int, values: tuple[int, ...], t_ns: int) -> None:
        self._position, self._speed = values
        self._t_ns = t_ns
        self._samples += 1
        self._feedback = None
