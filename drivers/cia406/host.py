"""The controller's view of the link encoder: TPDO1 decoded into link angle and speed.

Per cycle, after the SYNC: ``host.receive(msg, t_ns)`` for each frame, then read
``host.feedback`` (its ``t_ns`` tells how fresh it is) and ``host.check_heartbeat(t_ns)``.
The TPDOs are decoded by the layouts bring-up configured (``EncoderPdos``); a sample is
complete when the last TPDO carrying position or speed arrives (TPDO1 for our encoder).
"""

from __future__ import annotations

from dataclasses import dataclass

from drivers.cia301.host_node import HostNode
from drivers.cia301.pdo_map import locate
from drivers.cia406.objects import DEFAULT_INCREMENTS_PER_REV, DEFAULT_NODE_ID, Obj, load_od
from drivers.cia406.pdo import EncoderPdos, encoder_pdos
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
    """Host side of the CiA 406 link encoder (resolution ``increments_per_rev``, 0x6001).

    ``pdos`` is the PDO plan bring-up configures (default: planned from our EDS).
    """

    def __init__(
        self,
        node_id: int = DEFAULT_NODE_ID,
        *,
        pdos: EncoderPdos | None = None,
        increments_per_rev: int = DEFAULT_INCREMENTS_PER_REV,
        heartbeat_timeout_ns: int = 50 * MS,
    ) -> None:
        pdos = pdos or encoder_pdos(load_od(node_id))
        super().__init__(node_id, pdos.tpdos, heartbeat_timeout_ns)
        self.pdos = pdos
        self.scale = PositionScale(increments_per_rev)  # 0x6004/0x6030 ↔ rad
        self._position_at = locate(pdos.tpdos, Obj.POSITION)
        self._speed_at = locate(pdos.tpdos, Obj.SPEED, 1)
        self._sample_slot = max(self._position_at[0], self._speed_at[0])
        self._values = [(0,) * len(layout.objects) for layout in pdos.tpdos]  # per TPDO
        self._t_ns = -1
        self._samples = 0
        self._feedback: EncoderFeedback | None = None  # snapshot of the above, built on demand

    @property
    def feedback(self) -> EncoderFeedback:
        """Latest feedback (values as of its ``t_ns``); one snapshot per received TPDO."""
        if self._feedback is None:
            (ps, pp), (vs, vp) = self._position_at, self._speed_at
            position, speed = self._values[ps][pp], self._values[vs][vp]
            self._feedback = EncoderFeedback(
                position,
                speed,
                self.scale.to_rad(position),
                self.scale.to_rad(speed),
                self._t_ns,
                self._samples,
            )
        return self._feedback

    def _on_tpdo(self, slot: int, values: tuple[int, ...], t_ns: int) -> None:
        self._values[slot] = values
        if slot == self._sample_slot:
            self._t_ns = t_ns
            self._samples += 1
        self._feedback = None
