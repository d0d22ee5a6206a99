"""Emulated SEA link encoder: CiA 406 device sampling a plant at SYNC, without any physics.

Position 0x6004 and speed 0x6030:01 are the plant's link angle and velocity in increments
(0x6001 per revolution, writable over SDO). ``inject_fault`` sends the EMCY (e.g. 0x7300
sensor) and the encoder keeps sampling: what to do with the data is the host's decision.
"""

from __future__ import annotations

from typing import Protocol

from drivers.cia301.device_node import DeviceNode
from drivers.cia301.integers import saturate_i32, wrap_i32
from drivers.cia301.object_store import Value
from drivers.cia406.objects import DEFAULT_INCREMENTS_PER_REV, DEFAULT_NODE_ID, Obj, load_od
from drivers.scale import PositionScale


class EncoderPlant(Protocol):
    """What the encoder measures (provided by the runtime/emulator)."""

    def link_position_rad(self) -> float: ...  # q, rad

    def link_velocity_rad_s(self) -> float: ...  # q̇, rad/s


class EmulatedEncoder(DeviceNode):
    """The SEA link encoder as a CiA 406 device on the bus (frames in, frames out)."""

    def __init__(
        self,
        plant: EncoderPlant,
        node_id: int = DEFAULT_NODE_ID,
        *,
        increments_per_rev: int = DEFAULT_INCREMENTS_PER_REV,
    ) -> None:
        self.plant = plant
        self.default_increments_per_rev = increments_per_rev
        self.scale = PositionScale(increments_per_rev)  # follows 0x6001
        super().__init__(node_id, load_od(node_id))

    @property
    def increments_per_rev(self) -> int:
        """Current resolution 0x6001."""
        return self.store.get_int(Obj.MEASURING_UNITS_PER_REV)

    def _on_reset(self) -> None:
        self.store.set(Obj.MEASURING_UNITS_PER_REV, 0, self.default_increments_per_rev)
        self.scale = PositionScale(self.default_increments_per_rev)

    def _on_object_write(self, index: int, subindex: int, value: Value) -> None:
        if index == Obj.MEASURING_UNITS_PER_REV and isinstance(value, int):
            self.scale = PositionScale(value)  # ≥ 1: the EDS low limit

    def _sample(self, slot: int) -> tuple[int, ...]:
        position = wrap_i32(self.scale.counts(self.plant.link_position_rad()))
        speed = saturate_i32(self.scale.counts(self.plant.link_velocity_rad_s()))
        self.store.set(Obj.POSITION, 0, position)
        self.store.set(Obj.SPEED, 1, speed)
        return (position, speed)
