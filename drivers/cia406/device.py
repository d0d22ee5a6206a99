"""Emulated SEA link encoder: CiA 406 device sampling a plant at SYNC, without any physics.

Position 0x6004 and speed 0x6030:01 are the plant's link angle and velocity in increments:
0x6001 per revolution with the scaling bit (0x6000 bit 2) set, else the physical resolution
0x6501; the code-sequence bit (0x6000 bit 0) inverts the counts. Writing the preset 0x6003
makes the present position read as the preset (an offset in increments, cleared by a write
of 0x6000 or 0x6001 and by a reset). ``inject_fault`` sends the EMCY (e.g. 0x7300 sensor)
and the encoder keeps sampling: what to do with the data is the host's decision.
"""

from __future__ import annotations

from typing import Protocol

from drivers.cia301.device_node import DeviceNode
from drivers.cia301.integers import saturate_i32, wrap_i32
from drivers.cia301.object_store import Value
from drivers.cia301.sdo_codec import AbortCode, SdoAborted
from drivers.cia406.objects import (
    DEFAULT_INCREMENTS_PER_REV,
    DEFAULT_NODE_ID,
    DIRECTION_BIT,
    REVOLUTIONS,
    SCALING_BIT,
    Obj,
    load_od,
)
from drivers.scale import PositionScale

U32_MAX = 0xFFFFFFFF


class EncoderPlant(Protocol):
    """What the encoder measures (provided by the runtime/emulator)."""

    def link_position_rad(self) -> float: ...  # q, rad

    def link_velocity_rad_s(self) -> float: ...  # q̇, rad/s


class EmulatedEncoder(DeviceNode):
    """The SEA link encoder as a CiA 406 device on the bus (frames in, frames out).

    ``increments_per_rev``: factory setting of 0x6001; ``resolution``: physical single-turn
    resolution 0x6501 (default: the larger of 2^19 and ``increments_per_rev``);
    ``mounted_inverted``: the encoder counts against the link's positive direction unless
    the code-sequence bit is set (how a reversed mounting looks to the host).
    """

    def __init__(
        self,
        plant: EncoderPlant,
        node_id: int = DEFAULT_NODE_ID,
        *,
        increments_per_rev: int = DEFAULT_INCREMENTS_PER_REV,
        resolution: int | None = None,
        mounted_inverted: bool = False,
    ) -> None:
        self.plant = plant
        self.default_increments_per_rev = increments_per_rev
        self.resolution = resolution or max(increments_per_rev, DEFAULT_INCREMENTS_PER_REV)
        if increments_per_rev > self.resolution:
            raise ValueError("increments_per_rev above the physical resolution")
        self.mounted_inverted = mounted_inverted
        self.scale = PositionScale(increments_per_rev)  # follows 0x6000/0x6001
        self.inverted = mounted_inverted
        self.offset = 0  # increments added by the preset 0x6003
        super().__init__(node_id, load_od(node_id))

    @property
    def increments_per_rev(self) -> int:
        """Increments per revolution in effect (0x6001 with scaling, else 0x6501)."""
        return self.scale.increments_per_rev

    def _on_reset(self) -> None:
        self.store.set(Obj.MEASURING_UNITS_PER_REV, 0, self.default_increments_per_rev)
        self.store.set(Obj.SINGLE_TURN_RESOLUTION, 0, self.resolution)
        self._apply_parameters()

    def _apply_parameters(self) -> None:
        """Take 0x6000/0x6001 into effect: scale, direction, 0x6002, 0x6500; preset cleared."""
        params = self.store.get_int(Obj.OPERATING_PARAMETERS)
        scaled = params & SCALING_BIT
        units = self.store.get_int(Obj.MEASURING_UNITS_PER_REV) if scaled else self.resolution
        self.scale = PositionScale(units)
        self.inverted = bool(params & DIRECTION_BIT) != self.mounted_inverted
        self.offset = 0
        self.store.set(Obj.OPERATING_STATUS, 0, params)
        self.store.set(Obj.TOTAL_MEASURING_RANGE, 0, units * min(REVOLUTIONS, U32_MAX // units))

    def _on_object_write(self, index: int, subindex: int, value: Value) -> None:
        if not isinstance(value, int):
            return
        if index == Obj.OPERATING_PARAMETERS and value & ~(DIRECTION_BIT | SCALING_BIT):
            raise SdoAborted(AbortCode.INVALID_VALUE, index, subindex)  # unsupported function
        if index == Obj.MEASURING_UNITS_PER_REV and value > self.resolution:
            raise SdoAborted(AbortCode.VALUE_TOO_HIGH, index, subindex)  # above 0x6501
        if index in (Obj.OPERATING_PARAMETERS, Obj.MEASURING_UNITS_PER_REV):
            self._apply_parameters()
        elif index == Obj.PRESET:
            self.offset = value - wrap_i32(self._counts(self.plant.link_position_rad()))

    def _counts(self, rad: float) -> float:
        counts = self.scale.counts(rad)
        return -counts if self.inverted else counts

    def _sample(self, slot: int) -> tuple[int, ...]:
        counts = self._counts(self.plant.link_position_rad())
        position = wrap_i32(counts + self.offset if self.offset else counts)
        speed = saturate_i32(self._counts(self.plant.link_velocity_rad_s()))
        self.store.set(Obj.POSITION, 0, position)
        self.store.set(Obj.SPEED, 1, speed)
        return (position, speed)
