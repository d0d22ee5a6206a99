"""Byte codec of the encoder's TPDO1, laid out by the EDS (checked at import).

TPDO1 (0x180 + node, 8 bytes, little-endian): position 0x6004 i32 (increments), speed
0x6030:01 i32 (increments/s).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from drivers.cia301.pdo_check import expect_layout
from drivers.cia406.objects import EDS_PATH, Obj, load_od

TPDO1 = expect_layout(
    load_od(), Obj.TPDO1_COMM, ((Obj.POSITION, 0), (Obj.SPEED, 1)), EDS_PATH.name
)


@dataclass(frozen=True, slots=True)
class EncoderSample:
    """TPDO1: link position and speed sampled at SYNC."""

    position_inc: int  # 0x6004, increments
    speed_inc_s: int  # 0x6030:01, increments/s

    def encode(self) -> bytes:
        """8 payload bytes; ``ValueError`` if a field is out of INTEGER32 range."""
        try:
            return TPDO1.codec.pack(self.position_inc, self.speed_inc_s)
        except struct.error as exc:
            raise ValueError(f"encoder PDO field out of range: {self}") from exc

    @classmethod
    def decode(cls, data: bytes | bytearray) -> EncoderSample:
        """From 8 payload bytes; ``ValueError`` on another length."""
        if len(data) != TPDO1.size:
            raise ValueError(f"encoder PDO must be {TPDO1.size} bytes, got {len(data)}")
        position, speed = TPDO1.codec.unpack(bytes(data))
        return cls(position, speed)
