"""Bring-up building blocks: configuration as a list of SDO steps, run over a blocking client.

The steps are plain values (:class:`SdoWrite`, :class:`SdoExpect`) derived from the EDS, so a
configuration can be printed, byte-tested and run against any CiA 301 server. Every write is
read back (``SdoWrite.verify``); an ``optional`` step is skipped on a node that lacks the
object.

An optional object counts as absent (:func:`read_optional`, an ``optional`` step) under the
abort codes real stacks answer for it (:data:`ABSENT_CODES`): 0x06020000 object does not exist,
0x06090011 sub-index does not exist, 0x060A0023 (CiA 301: "resource not available";
python-canopen's ``LocalNode`` answers it for an object described without a value, e.g. a device
name without default) and 0x08000024 no data available (e.g. CANopenNode for an empty object).
Not 0x08000000 general error: it says the device failed to answer, and taking that as "absent"
would hide a fault.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import can
from canopen.objectdictionary import ObjectDictionary

from drivers.cia301.bus_io import send_all
from drivers.cia301.nmt import NmtCommand, make_nmt
from drivers.cia301.object_store import Value
from drivers.cia301.pdo_map import COB_ID_INVALID, PdoLayout, PdoSlot
from drivers.cia301.sdo_codec import AbortCode, SdoAborted
from drivers.errors import NodeError

DEVICE_TYPE = 0x1000
DEVICE_NAME = 0x1008
IDENTITY = 0x1018
CONSUMER_HEARTBEAT = 0x1016
PRODUCER_HEARTBEAT = 0x1017


class SdoAccess(Protocol):
    """What bring-up needs from an SDO client (see ``BusSdoClient``)."""

    node_id: int

    def read(self, index: int, subindex: int = 0) -> Value: ...

    def write(self, index: int, subindex: int, value: Value) -> None: ...


@dataclass(frozen=True, slots=True)
class SdoWrite:
    """Write ``value`` to ``index:subindex``, then (``verify``) read it back and require it."""

    index: int
    subindex: int
    value: Value
    note: str = ""
    verify: bool = True
    optional: bool = False  # a node without the object skips the step


@dataclass(frozen=True, slots=True)
class SdoExpect:
    """Read ``index:subindex`` and require ``expected``."""

    index: int
    subindex: int
    expected: Value
    note: str = ""
    optional: bool = False  # a node without the object skips the step


SdoStep = SdoWrite | SdoExpect


@dataclass(frozen=True, slots=True)
class DeviceIdentity:
    """What a node says about itself (0x1000, 0x1008, 0x1018)."""

    device_type: int  # low 16 bits: profile number (402, 406), high 16: additional info
    name: str | None  # 0x1008, None if the node has none
    vendor_id: int
    product_code: int | None
    revision: int | None
    serial: int | None

    @property
    def profile(self) -> int:
        """Device profile number (402 drive, 406 encoder)."""
        return self.device_type & 0xFFFF


#: Abort codes by which a node says it lacks an object (see the module docstring).
ABSENT_CODES = frozenset(
    (AbortCode.NO_OBJECT, AbortCode.NO_SUBINDEX, AbortCode.RESOURCE_NOT_AVAILABLE,
     AbortCode.NO_DATA)
)  # fmt: skip


def read_optional(sdo: SdoAccess, index: int, subindex: int = 0) -> Value | None:
    """Read an optional object; None if the node answers with an :data:`ABSENT_CODES` code.
    Raises what ``SdoAccess.read`` raises otherwise."""
    try:
        return sdo.read(index, subindex)
    except SdoAborted as exc:
        if exc.code in ABSENT_CODES:
            return None
        raise


def pdo_disable_steps(slot: PdoSlot) -> tuple[SdoStep, ...]:
    """Invalidate a PDO the host does not use (COB-ID bit 31), so it sends nothing."""
    kind = "TPDO" if slot.is_tpdo else "RPDO"
    comm = slot.comm_index
    return (SdoWrite(comm, 1, slot.cob_id | COB_ID_INVALID, f"{kind} 0x{comm:04X} unused"),)


def pdo_mapping_steps(layout: PdoLayout) -> tuple[SdoStep, ...]:
    """CiA 301 PDO (re)mapping procedure for ``layout``, ending with the PDO enabled.

    Invalidate (COB-ID bit 31), mapping count 0, entries, count n, transmission type, validate.
    """
    comm, mapping = layout.comm_index, layout.map_index
    kind = "TPDO" if layout.is_tpdo else "RPDO"
    steps: list[SdoStep] = [
        SdoWrite(comm, 1, layout.cob_id | COB_ID_INVALID, f"{kind} 0x{comm:04X} invalid"),
        SdoWrite(mapping, 0, 0, "mapping count 0"),
    ]
    for sub, entry in enumerate(layout.entries, start=1):
        steps.append(SdoWrite(mapping, sub, entry, f"map 0x{entry:08X}"))
    steps += [
        SdoWrite(mapping, 0, len(layout.entries), "mapping count"),
        SdoWrite(comm, 2, layout.transmission_type, "transmission type"),
        SdoWrite(comm, 1, layout.cob_id, f"{kind} 0x{comm:04X} valid"),
    ]
    return tuple(steps)


def heartbeat_steps(
    producer_ms: int, consumer: tuple[int, int] | None = None
) -> tuple[SdoStep, ...]:
    """0x1017 producer time (ms); with ``consumer=(node_id, time_ms)`` also 0x1016 sub 1."""
    steps: list[SdoStep] = [SdoWrite(PRODUCER_HEARTBEAT, 0, producer_ms, "producer heartbeat")]
    if consumer is not None:
        node_id, time_ms = consumer
        if not (1 <= node_id <= 127 and 0 <= time_ms <= 0xFFFF):
            raise ValueError(f"bad heartbeat consumer {consumer}")
        entry = node_id << 16 | time_ms
        steps.append(SdoWrite(CONSUMER_HEARTBEAT, 1, entry, f"consume node {node_id}"))
    return tuple(steps)


def steps_in_dictionary(steps: tuple[SdoStep, ...], od: ObjectDictionary) -> tuple[SdoStep, ...]:
    """``steps`` without the optional ones whose object ``od`` lacks (a device without it)."""
    return tuple(step for step in steps if not step.optional or step.index in od)


def run_steps(sdo: SdoAccess, steps: tuple[SdoStep, ...]) -> None:
    """Execute ``steps`` in order.

    Raises ``SdoAborted`` (a ``NodeError``) if the node refuses a step, ``NodeError`` if a
    read-back differs, ``NodeTimeout`` if it does not answer, ``BusIoError`` on bus failure.
    """
    for step in steps:
        try:
            if isinstance(step, SdoWrite):
                sdo.write(step.index, step.subindex, step.value)
                if step.verify:
                    _expect(sdo, step.index, step.subindex, step.value, f"read-back, {step.note}")
            else:
                _expect(sdo, step.index, step.subindex, step.expected, step.note)
        except SdoAborted as exc:
            if not (step.optional and exc.code in ABSENT_CODES):
                raise


def _expect(sdo: SdoAccess, index: int, subindex: int, expected: Value, note: str) -> None:
    value = sdo.read(index, subindex)
    if value != expected:
        raise NodeError(
            f"node {sdo.node_id}: 0x{index:04X}:{subindex:02X} reads {value!r}, "
            f"expected {expected!r} ({note})"
        )


def read_optional_int(sdo: SdoAccess, index: int, subindex: int = 0) -> int | None:
    """An integer object, or None if the node lacks it (:func:`read_optional`) or it is no
    integer."""
    value = read_optional(sdo, index, subindex)
    return value if isinstance(value, int) else None


def read_identity(sdo: SdoAccess, profile: int) -> DeviceIdentity:
    """Read 0x1000/0x1008/0x1018 and check the device profile number.

    Raises ``NodeError`` if the node implements another profile, plus what ``run_steps``
    raises. 0x1008 and 0x1018 sub 2..4 are optional (:func:`read_optional`).
    """
    device_type = sdo.read(DEVICE_TYPE, 0)
    if not isinstance(device_type, int) or device_type & 0xFFFF != profile:
        raise NodeError(f"node {sdo.node_id}: device type {device_type!r} is not CiA {profile}")
    name_value = read_optional(sdo, DEVICE_NAME, 0)
    name = name_value if isinstance(name_value, str) else None
    vendor = read_optional_int(sdo, IDENTITY, 1)
    if vendor is None:
        raise NodeError(f"node {sdo.node_id}: no identity object 0x1018")
    return DeviceIdentity(
        device_type,
        name,
        vendor,
        read_optional_int(sdo, IDENTITY, 2),
        read_optional_int(sdo, IDENTITY, 3),
        read_optional_int(sdo, IDENTITY, 4),
    )


def send_nmt(bus: can.BusABC, command: NmtCommand, node_id: int) -> None:
    """Send one NMT command (node 0 = all). Raises ``BusIoError`` if the bus refuses it."""
    send_all(bus, (make_nmt(command, node_id),))
