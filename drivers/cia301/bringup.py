"""Bring-up building blocks: configuration as a list of SDO steps, run over a blocking client.

The steps are plain values (:class:`SdoWrite`, :class:`SdoExpect`) derived from the EDS, so a
configuration can be printed, byte-tested and run against any CiA 301 server. Every write is
read back (``SdoWrite.verify``); an ``optional`` step is skipped on a node that lacks the
object.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import can

from drivers.cia301.bus_io import send_all
from drivers.cia301.nmt import NmtCommand, make_nmt
from drivers.cia301.object_store import Value
from drivers.cia301.pdo_map import COB_ID_INVALID, PdoLayout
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


#: Abort codes by which a node says it lacks an object (an ``optional`` step is skipped).
ABSENT_CODES = frozenset({AbortCode.NO_OBJECT, AbortCode.NO_SUBINDEX})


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
    """An integer object, or None if the node lacks it (``ABSENT_CODES``) or it is no integer."""
    try:
        value = sdo.read(index, subindex)
    except SdoAborted as exc:
        if exc.code in ABSENT_CODES:
            return None
        raise
    return value if isinstance(value, int) else None


def _optional_int(sdo: SdoAccess, index: int, subindex: int) -> int | None:
    try:
        value = sdo.read(index, subindex)
    except SdoAborted as exc:
        if exc.code in (AbortCode.NO_OBJECT, AbortCode.NO_SUBINDEX):
            return None
        raise
    return value if isinstance(value, int) else None


def read_identity(sdo: SdoAccess, profile: int) -> DeviceIdentity:
    """Read 0x1000/0x1008/0x1018 and check the device profile number.

    Raises ``NodeError`` if the node implements another profile, plus what ``run_steps``
    raises. 0x1008 and 0x1018 sub 2..4 are optional.
    """
    device_type = sdo.read(DEVICE_TYPE, 0)
    if not isinstance(device_type, int) or device_type & 0xFFFF != profile:
        raise NodeError(f"node {sdo.node_id}: device type {device_type!r} is not CiA {profile}")
    try:
        name_value = sdo.read(DEVICE_NAME, 0)
        name = name_value if isinstance(name_value, str) else None
    except SdoAborted as exc:
        if exc.code != AbortCode.NO_OBJECT:
            raise
        name = None
    vendor = _optional_int(sdo, IDENTITY, 1)
    if vendor is None:
        raise NodeError(f"node {sdo.node_id}: no identity object 0x1018")
    return DeviceIdentity(
        device_type,
        name,
        vendor,
        _optional_int(sdo, IDENTITY, 2),
        _optional_int(sdo, IDENTITY, 3),
        _optional_int(sdo, IDENTITY, 4),
    )


def send_nmt(bus: can.BusABC, command: NmtCommand, node_id: int) -> None:
    """Send one NMT command (node 0 = all). Raises ``BusIoError`` if the bus refuses it."""
    send_all(bus, (make_nmt(command, node_id),))
