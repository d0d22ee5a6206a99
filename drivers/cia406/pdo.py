"""The encoder's PDOs: the objects the host wants, planned into a dictionary's PDO slots.

The host wants position 0x6004 i32 (increments) and speed 0x6030:01 i32 (increments/s), in
this order, in the TPDOs (:func:`encoder_pdos`). For our ``link_encoder.eds`` that is its
default TPDO1 (0x180 + node, 8 bytes, little-endian; checked at import), which
:class:`EncoderSample` encodes and decodes.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from canopen.objectdictionary import ObjectDictionary

from drivers.cia301.pdo_check import expect_default
from drivers.cia301.pdo_map import PdoLayout, PdoSlot, pdo_slots, plan_pdos
from drivers.cia406.objects import EDS_PATH, Obj, load_od

FEEDBACK = ((Obj.POSITION, 0), (Obj.SPEED, 1))


@dataclass(frozen=True)
class EncoderPdos:
    """The host's PDO plan for one encoder dictionary."""

    tpdos: tuple[PdoLayout, ...]  # position, speed
    unused: tuple[PdoSlot, ...]  # the dictionary's other PDOs: bring-up disables them


def encoder_pdos(od: ObjectDictionary, source: str = "EDS") -> EncoderPdos:
    """Plan the encoder's PDOs in ``od``; ``EdsError`` (naming ``source``) if they do not fit
    or an object is missing."""
    tpdos = plan_pdos(od, FEEDBACK, tpdo=True, source=source)
    used = {layout.comm_index for layout in tpdos}
    return EncoderPdos(tpdos, tuple(s for s in pdo_slots(od, source) if s.comm_index not in used))


OUR_PDOS = encoder_pdos(load_od(), EDS_PATH.name)
(TPDO1,) = (expect_default(load_od(), t, EDS_PATH.name) for t in OUR_PDOS.tpdos)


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
