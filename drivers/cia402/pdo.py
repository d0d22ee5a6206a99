"""Byte codecs of the drive's PDOs, laid out by the EDS (checked at import).

- RPDO1 (0x200 + node, 4 bytes): controlword 0x6040 u16, target torque 0x6071 i16 (‰).
- TPDO1 (0x180 + node, 8 bytes): statusword 0x6041 u16, current actual 0x6078 i16 (‰),
  position actual 0x6064 i32 (increments).
- TPDO2 (0x280 + node, 4 bytes): velocity actual 0x606C i32 (increments/s).

All little-endian. ``encode`` raises ``ValueError`` for a field out of its type's range,
``decode`` raises ``ValueError`` for a payload of the wrong length.
"""

from __future__ import annotations

import struct
from dataclasses import astuple, dataclass

from drivers.cia301.pdo_check import expect_layout
from drivers.cia402.objects import EDS_PATH, Obj, load_od

_OD = load_od()
RPDO1 = expect_layout(
    _OD, Obj.RPDO1_COMM, ((Obj.CONTROLWORD, 0), (Obj.TARGET_TORQUE, 0)), EDS_PATH.name
)
TPDO1 = expect_layout(
    _OD,
    Obj.TPDO1_COMM,
    ((Obj.STATUSWORD, 0), (Obj.CURRENT_ACTUAL, 0), (Obj.POSITION_ACTUAL, 0)),
    EDS_PATH.name,
)
TPDO2 = expect_layout(_OD, Obj.TPDO2_COMM, ((Obj.VELOCITY_ACTUAL, 0),), EDS_PATH.name)


def _pack(codec: struct.Struct, values: tuple[int, ...]) -> bytes:
    try:
        return codec.pack(*values)
    except struct.error as exc:
        raise ValueError(f"PDO field out of range: {values}") from exc


def _unpack(codec: struct.Struct, data: bytes | bytearray) -> tuple[int, ...]:
    if len(data) != codec.size:
        raise ValueError(f"PDO payload must be {codec.size} bytes, got {len(data)}")
    return tuple(codec.unpack(bytes(data)))


@dataclass(frozen=True, slots=True)
class DriveCommand:
    """RPDO1: what the host commands each cycle."""

    controlword: int  # 0x6040
    target_torque_permille: int  # 0x6071, ‰ of rated torque

    def encode(self) -> bytes:
        """4 payload bytes."""
        return _pack(RPDO1.codec, astuple(self))

    @classmethod
    def decode(cls, data: bytes | bytearray) -> DriveCommand:
        """From 4 payload bytes."""
        controlword, torque = _unpack(RPDO1.codec, data)
        return cls(controlword, torque)


@dataclass(frozen=True, slots=True)
class DriveStatus:
    """TPDO1: state, current and position sampled at SYNC."""

    statusword: int  # 0x6041
    current_actual_permille: int  # 0x6078, ‰ of rated current
    position_actual_inc: int  # 0x6064, increments

    def encode(self) -> bytes:
        """8 payload bytes."""
        return _pack(TPDO1.codec, astuple(self))

    @classmethod
    def decode(cls, data: bytes | bytearray) -> DriveStatus:
        """From 8 payload bytes."""
        statusword, current, position = _unpack(TPDO1.codec, data)
        return cls(statusword, current, position)


@dataclass(frozen=True, slots=True)
class DriveVelocity:
    """TPDO2: velocity sampled at SYNC."""

    velocity_actual_inc_s: int  # 0x606C, increments/s

    def encode(self) -> bytes:
        """4 payload bytes."""
        return _pack(TPDO2.codec, astuple(self))

    @classmethod
    def decode(cls, data: bytes | bytearray) -> DriveVelocity:
        """From 4 payload bytes."""
        (velocity,) = _unpack(TPDO2.codec, data)
        return cls(velocity)
