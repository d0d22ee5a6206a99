"""PDO layouts read from an EDS: which objects a PDO carries, in which order and width.

A layout is derived from the PDO communication record (0x1400+k RPDO, 0x1800+k TPDO: COB-ID
sub 1, transmission type sub 2) and its mapping record (comm index + 0x200: sub 0 = count,
sub i = ``index << 16 | subindex << 8 | bit length``). The codec is a little-endian
``struct.Struct`` built from the mapped objects' data types, so the EDS is the one source of
truth for the frame layout on both the host and the emulated device.

A host that configures a device plans its own layouts instead (:func:`plan_pdos`): the objects
it wants, in order, packed first-fit into the device's PDO slots (each slot holds at most its
mapping record's number of entries and 8 bytes), whatever mapping the device ships. For our
own EDS files the plan is their default mapping, byte for byte.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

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
    codec: struct.Struct = field(compare=False)  # follows from ``objects``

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


def _comm_indices(od: ObjectDictionary) -> list[int]:
    return [i for i in od if RPDO_COMM_FIRST <= i < 0x1600 or TPDO_COMM_FIRST <= i < 0x1A00]


def pdo_layouts(od: ObjectDictionary, source: str = "EDS") -> tuple[PdoLayout, ...]:
    """Layouts of every PDO the EDS describes (RPDOs first, then TPDOs, by index)."""
    return tuple(pdo_layout(od, i, source) for i in _comm_indices(od))


@dataclass(frozen=True, slots=True)
class PdoSlot:
    """One PDO a device offers: its communication record, COB-ID and mapping capacity."""

    comm_index: int
    cob_id: int  # 11-bit COB-ID with the node id applied (the EDS default, bit 31 dropped)
    capacity: int  # mapping entries the record holds (sub 1..n, capped by sub 0's HighLimit)

    @property
    def is_tpdo(self) -> bool:
        """True for a device-transmitted PDO."""
        return self.comm_index >= TPDO_COMM_FIRST


def pdo_slots(od: ObjectDictionary, source: str = "EDS") -> tuple[PdoSlot, ...]:
    """Every PDO slot of the EDS (RPDOs first, then TPDOs, by index); ``EdsError`` if a slot
    lacks its COB-ID or mapping record."""
    slots = []
    for comm in _comm_indices(od):
        cob = _default_int(od, comm, 1, source) & 0x7FF
        record = od.get(comm + MAPPING_OFFSET)
        if record is None or isinstance(record, ODVariable):
            raise EdsError(f"{source}: PDO 0x{comm:04X} has no mapping record")
        entries = sum(1 for sub in record.subindices if sub > 0)
        limit = record.subindices.get(0)
        high = None if limit is None else limit.max
        capacity = entries if high is None else min(entries, int(high))
        slots.append(PdoSlot(comm, cob, capacity))
    return tuple(slots)


def mapped_object(
    od: ObjectDictionary, index: int, subindex: int, source: str = "EDS"
) -> MappedObject | None:
    """The object as a PDO would carry it, None if the EDS lacks it or it is not mappable;
    ``EdsError`` for a mappable object that is not an 8/16/32-bit integer."""
    var = od.get_variable(index, subindex)
    if not isinstance(var, ODVariable) or not var.pdo_mappable:
        return None
    signed = var.data_type in SIGNED_TYPES
    bits = len(var)
    if not (signed or var.data_type in UNSIGNED_TYPES) or (bits, signed) not in _FORMAT:
        raise EdsError(f"{source}: 0x{index:04X}:{subindex:02X} is not an 8/16/32-bit integer")
    return MappedObject(index, subindex, bits, signed)


def _layout(slot: PdoSlot, objects: list[MappedObject], transmission: int) -> PdoLayout:
    codec = struct.Struct("<" + "".join(_FORMAT[(o.bits, o.signed)] for o in objects))
    return PdoLayout(slot.comm_index, slot.cob_id, transmission, tuple(objects), codec)


def plan_pdos(
    od: ObjectDictionary,
    wanted: tuple[tuple[int, int], ...],
    *,
    tpdo: bool,
    transmission_type: int = SYNC_EVERY,
    source: str = "EDS",
) -> tuple[PdoLayout, ...]:
    """Layouts carrying ``wanted`` (``(index, subindex)``, in this order), packed first-fit
    into the device's RPDO (``tpdo=False``) or TPDO slots by index; slots left over are not
    returned. Raises ``EdsError`` (naming ``source``) if an object is absent or not
    mappable, or the objects do not fit the slots.
    """
    slots = iter(s for s in pdo_slots(od, source) if s.is_tpdo == tpdo and s.capacity)
    kind = "TPDO" if tpdo else "RPDO"
    layouts: list[PdoLayout] = []
    slot: PdoSlot | None = None
    packed: list[MappedObject] = []
    for index, subindex in wanted:
        obj = mapped_object(od, index, subindex, source)
        if obj is None:
            raise EdsError(f"{source}: 0x{index:04X}:{subindex:02X} is absent or not "
                           f"{kind}-mappable")  # fmt: skip
        size = sum(o.bits for o in packed) + obj.bits
        while slot is None or len(packed) >= slot.capacity or size > 64:
            if slot is not None and packed:
                layouts.append(_layout(slot, packed, transmission_type))
            slot, packed, size = next(slots, None), [], obj.bits
            if slot is None:
                where = ", ".join(f"0x{i:04X}:{s:02X}" for i, s in wanted)
                raise EdsError(f"{source}: the {kind}s cannot carry {where}")
        packed.append(obj)
    if slot is not None and packed:
        layouts.append(_layout(slot, packed, transmission_type))
    return tuple(layouts)


def locate(layouts: tuple[PdoLayout, ...], index: int, subindex: int = 0) -> tuple[int, int]:
    """``(slot, position)`` of an object in ``layouts``: which PDO and which value of its
    decoded tuple; ``KeyError`` if no layout carries it."""
    for slot, layout in enumerate(layouts):
        if (index, subindex) in layout.indices:
            return slot, layout.indices.index((index, subindex))
    raise KeyError(f"0x{index:04X}:{subindex:02X} is in no PDO")
