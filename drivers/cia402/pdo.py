"""The drive's PDOs: the objects the host wants, planned into a dictionary's PDO slots.

The host wants, in this order (:func:`drive_pdos`, packed by ``pdo_map.plan_pdos``):

- in one RPDO: controlword 0x6040 u16, target torque 0x6071 i16 (‰ of rated torque);
- in the TPDOs: statusword 0x6041 u16; current actual 0x6078 i16 (‰ of rated current) or,
  where the dictionary has no mappable 0x6078, torque actual 0x6077 i16 (‰ of rated torque,
  converted by ``DriveHost``); position actual 0x6064 i32 (increments); velocity actual
  0x606C i32 (increments/s).

For our ``sea_drive.eds`` the plan is its default mapping (checked at import), which the
codecs below encode and decode (emulator side, tests, tools), all little-endian:

- RPDO1 (0x200 + node, 4 bytes): 0x6040, 0x6071.
- TPDO1 (0x180 + node, 8 bytes): 0x6041, 0x6078, 0x6064.
- TPDO2 (0x280 + node, 4 bytes): 0x606C.

``encode`` raises ``ValueError`` for a field out of its type's range, ``decode`` raises
``ValueError`` for a payload of the wrong length.
"""

from __future__ import annotations

import struct
from dataclasses import astuple, dataclass

from canopen.objectdictionary import ObjectDictionary

from drivers.cia301.pdo_check import expect_default
from drivers.cia301.pdo_map import PdoLayout, PdoSlot, mapped_object, pdo_slots, plan_pdos
from drivers.cia402.objects import EDS_PATH, Obj, load_od
from drivers.errors import EdsError

COMMAND = ((Obj.CONTROLWORD, 0), (Obj.TARGET_TORQUE, 0))


@dataclass(frozen=True)
class DrivePdos:
    """The host's PDO plan for one drive dictionary."""

    rpdo: PdoLayout  # controlword, target torque
    tpdos: tuple[PdoLayout, ...]  # the feedback objects, in the order wanted
    unused: tuple[PdoSlot, ...]  # the dictionary's other PDOs: bring-up disables them
    current_index: int  # Obj.CURRENT_ACTUAL, or Obj.TORQUE_ACTUAL where 0x6078 is absent

    @property
    def layouts(self) -> tuple[PdoLayout, ...]:
        """RPDO first, then the TPDOs: the order bring-up maps them in."""
        return (self.rpdo, *self.tpdos)

    @property
    def torque_feedback(self) -> bool:
        """True if the drive reports torque actual 0x6077 instead of current actual 0x6078."""
        return self.current_index == Obj.TORQUE_ACTUAL


def feedback_objects(current_index: int) -> tuple[tuple[int, int], ...]:
    """The TPDO objects wanted, in order, with ``current_index`` for the current."""
    return ((Obj.STATUSWORD, 0), (current_index, 0), (Obj.POSITION_ACTUAL, 0),
            (Obj.VELOCITY_ACTUAL, 0))  # fmt: skip


def drive_pdos(od: ObjectDictionary, source: str = "EDS") -> DrivePdos:
    """Plan the drive's PDOs in ``od``; ``EdsError`` (naming ``source``) if they do not fit,
    an object is missing, or controlword and torque need more than one RPDO."""
    if mapped_object(od, Obj.CURRENT_ACTUAL, 0, source) is not None:
        current = Obj.CURRENT_ACTUAL
    elif mapped_object(od, Obj.TORQUE_ACTUAL, 0, source) is not None:
        current = Obj.TORQUE_ACTUAL
    else:
        raise EdsError(f"{source}: neither current actual 0x6078 nor torque actual 0x6077 "
                       "is TPDO-mappable")  # fmt: skip
    rpdos = plan_pdos(od, COMMAND, tpdo=False, source=source)
    if len(rpdos) != 1:
        raise EdsError(f"{source}: controlword 0x6040 and target torque 0x6071 do not fit "
                       "one RPDO")  # fmt: skip
    tpdos = plan_pdos(od, feedback_objects(current), tpdo=True, source=source)
    used = {layout.comm_index for layout in (*rpdos, *tpdos)}
    unused = tuple(slot for slot in pdo_slots(od, source) if slot.comm_index not in used)
    return DrivePdos(rpdos[0], tpdos, unused, current)


OUR_PDOS = drive_pdos(load_od(), EDS_PATH.name)
RPDO1 = expect_default(load_od(), OUR_PDOS.rpdo, EDS_PATH.name)
TPDO1, TPDO2 = (expect_default(load_od(), t, EDS_PATH.name) for t in OUR_PDOS.tpdos)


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
