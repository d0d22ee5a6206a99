"""PDO layouts read from an EDS: which objects a PDO carries, in which order and width.

A layout is derived from the PDO communication record (0x1400+k RPDO, 0x1800+k TPDO: COB-ID
sub 1, transmission type sub 2) and its mapping record (comm index + 0x200: sub 0 = count,
sub i = ``index << 16 | subindex << 8 | bit length``). The codec is a little-endian
``struct.Struct`` built from the mapped objects' data types, so the EDS is the one source of
truth for the frame layout on both the host and the emulated device.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from canopen.objectdictionary import ObjectDictionary, ODVariable
from canopen.objectdictionary.datatypes import SIGNED_TYPES, UNSIGNED_TYPES

from drivers.errors import EdsError

RPDO_COMM_FIRST = 0x1400
TPDO_COMM_FIRST = 0x1800
MAPPING_OFFSET = 0x200  # mapping record index = communication record index + 0x200
COB_ID_INVALID = 0x8000_0000  # bit 31 of the COB-ID entry: PDO does not exist / not valid
SYNC_EVERY = 1  # transmission type: synchronous, every SYNC

_FORMAT = {(8, True): "b", (8, False): "B", (16, True): "h", (16, False): "H",
           (32, True): "i", (32, False): "I"}  # fmt: skip


@dataclass(frozen=True, slots=True)
class MappedObject:
    """One object in a PDO."""

    index: int
    subindex: int
    bits: int
    signed: bool

    @property
    def entry(self) -> int:
        """Mapping entry value: ``index << 16 | subindex << 8 | bits``."""
        return self.index << 16 | self.subindex << 8 | self.bits


@dataclass(frozen=True)
class PdoLayout:
    """A fixed PDO: communication parameters and mapping, with its byte codec."""

    comm_index: int  # 0x1400+k (RPDO) or 0x1800+k (TPDO)
    cob_id: int  # COB-ID with the node id applied, from the EDS default
    transmission_type: int  # 1 = synchronous, every SYNC
    objects: tuple[MappedObject, ...]
    codec: struct.Struct

    @property
    def map_index(self) -> int:
        """Index of the mapping record."""
        return self.comm_index + MAPPING_OFFSET

    @property
    def is_tpdo(self) -> bool:
        """True for a device-transmitted PDO."""
        return self.comm_index >= TPDO_COMM_FIRST

    @property
    def size(self) -> int:
        """Payload length in bytes."""
        return self.codec.size

    @property
    def entries(self) -> tuple[int, ...]:
        """Mapping entry values, sub 1..n."""
        return tuple(obj.entry for obj in self.objects)

    @property
    def indices(self) -> tuple[tuple[int, int], ...]:
        """``(index, subindex)`` of each mapped object, in frame order."""
        return tuple((obj.index, obj.subindex) for obj in self.objects)


def _default_int(od: ObjectDictionary, index: int, subindex: int, source: str) -> int:
    var = od.get_variable(index, subindex)
    value = None if var is None else (var.value if var.value is not None else var.default)
    if not isinstance(value, int):
        raise EdsError(f"{source}: 0x{index:04X}:{subindex:02X} needs an integer default")
    return value


def pdo_layout(od: ObjectDictionary, comm_index: int, source: str = "EDS") -> PdoLayout:
    """Layout of the PDO whose communication record is ``comm_index``.

    Raises ``EdsError`` (naming ``source``) if the EDS describes it inconsistently: a
    missing record, a mapped object that is absent, not mappable, of another width, or not a
    8/16/32-bit integer.
    """
    map_index = comm_index + MAPPING_OFFSET
    cob = _default_int(od, comm_index, 1, source) & 0x7FF
    transmission = _default_int(od, comm_index, 2, source)
    count = _default_int(od, map_index, 0, source)
    objects = []
    for sub in range(1, count + 1):
        entry = _default_int(od, map_index, sub, source)
        index, subindex, bits = entry >> 16, (entry >> 8) & 0xFF, entry & 0xFF
        var = od.get_variable(index, subindex)
        where = f"{source}: 0x{map_index:04X}:{sub:02X} maps 0x{index:04X}:{subindex:02X}"
        if not isinstance(var, ODVariable) or not var.pdo_mappable:
            raise EdsError(f"{where}, which is absent or not PDO-mappable")
        signed = var.data_type in SIGNED_TYPES
        if not (signed or var.data_type in UNSIGNED_TYPES) or len(var) != bits:
            raise EdsError(f"{where} with {bits} bits; the object is {len(var)} bits")
        if (bits, signed) not in _FORMAT:
            raise EdsError(f"{where}: only 8/16/32-bit integers are supported")
        objects.append(MappedObject(index, subindex, bits, signed))
    fmt = "<" + "".join(_FORMAT[(o.bits, o.signed)] for o in objects)
    codec = struct.Struct(fmt)
    if codec.size > 8:
        raise EdsError(f"{source}: PDO 0x{comm_index:04X} maps {codec.size} bytes (> 8)")
    return PdoLayout(comm_index, cob, transmission, tuple(objects), codec)


def pdo_layouts(od: ObjectDictionary, source: str = "EDS") -> tuple[PdoLayout, ...]:
    """Layouts of every PDO the EDS describes (RPDOs first, then TPDOs, by index)."""
    indices = [i for i in od if RPDO_COMM_FIRST <= i < 0x1600 or TPDO_COMM_FIRST <= i < 0x1A00]
    return tuple(pdo_layout(od, i, source) for i in indices)
