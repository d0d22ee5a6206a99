"""Bring-up of the drive over SDO (pre-operational, before the 1 kHz loop; may block).

Sequence: identity (0x1000 must say CiA 402), supported drive modes 0x6502 (bit 9, cyclic
synchronous torque, must be set where the dictionary has the object and the drive answers it),
the PDO mapping planned from the drive's dictionary (``DrivePdos``: its other PDOs disabled),
mode of operation 0x6060 = 10 checked in 0x6061, max current 0x6073, heartbeat producer
0x1017 and consumer 0x1016 (the drive watches the controller), abort-connection option
0x6007, and a check of the encoder resolution 0x608F if the drive has it. Then the caller
starts the node with ``send_nmt(bus, NmtCommand.START, node_id)``.
"""

from __future__ import annotations

from dataclasses import dataclass

from canopen.objectdictionary import ObjectDictionary

from drivers.cia301.bringup import (
    DeviceIdentity,
    SdoAccess,
    SdoExpect,
    SdoStep,
    SdoWrite,
    heartbeat_steps,
    pdo_disable_steps,
    pdo_mapping_steps,
    read_identity,
    read_optional,
    run_steps,
)
from drivers.cia402.objects import (
    DEFAULT_INCREMENTS_PER_REV,
    MODE_CST,
    PROFILE,
    AbortConnectionOption,
    Obj,
    load_od,
)
from drivers.cia402.pdo import OUR_PDOS, DrivePdos, drive_pdos
from drivers.errors import NodeError

CONTROLLER_NODE_ID = 0x7F  # heartbeat producer the drive consumes


@dataclass(frozen=True, slots=True)
class DriveSetup:
    """What bring-up writes to the drive."""

    controller_node_id: int = CONTROLLER_NODE_ID
    consumer_time_ms: int = 50  # 0x1016: drive declares the controller lost after this
    producer_time_ms: int = 10  # 0x1017: drive heartbeat period
    max_current_permille: int = 1000  # 0x6073, ‰ of rated current (limits torque too)
    abort_connection: AbortConnectionOption = AbortConnectionOption.QUICK_STOP  # 0x6007
    increments_per_rev: int = DEFAULT_INCREMENTS_PER_REV  # expected in 0x608F


CST_BIT = 1 << 9  # 0x6502: cyclic synchronous torque supported (CiA 402)


def drive_configuration(setup: DriveSetup, pdos: DrivePdos = OUR_PDOS) -> tuple[SdoStep, ...]:
    """The SDO steps of the drive configuration, in order (``pdos``: the PDO plan)."""
    steps: list[SdoStep] = []
    for layout in pdos.layouts:
        steps += pdo_mapping_steps(layout)
    for slot in pdos.unused:
        steps += pdo_disable_steps(slot)
    steps += [
        SdoWrite(Obj.MODES_OF_OPERATION, 0, MODE_CST, "cyclic synchronous torque"),
        SdoExpect(Obj.MODES_OF_OPERATION_DISPLAY, 0, MODE_CST, "mode display"),
        SdoWrite(Obj.MAX_CURRENT, 0, setup.max_current_permille, "max current ‰"),
    ]
    steps += heartbeat_steps(
        setup.producer_time_ms, (setup.controller_node_id, setup.consumer_time_ms)
    )
    steps.append(
        SdoWrite(Obj.ABORT_CONNECTION_OPTION, 0, int(setup.abort_connection), "on lost link")
    )
    return tuple(steps)


def check_torque_mode(sdo: SdoAccess, od: ObjectDictionary) -> None:
    """Refuse a drive whose 0x6502 lacks cyclic synchronous torque (``NodeError``).

    Without 0x6502 in ``od``, or answered as absent, the 0x6061 read-back decides later.
    """
    if Obj.SUPPORTED_DRIVE_MODES not in od:
        return
    modes = read_optional(sdo, Obj.SUPPORTED_DRIVE_MODES, 0)
    if isinstance(modes, int) and not modes & CST_BIT:
        raise NodeError(
            f"drive node {sdo.node_id} does not support cyclic synchronous torque "
            f"(0x6502 = 0x{modes:08X}): a position-only drive cannot run torque control"
        )


def configure_drive(
    sdo: SdoAccess,
    setup: DriveSetup = DriveSetup(),
    od: ObjectDictionary | None = None,
    source: str = "EDS",
) -> DeviceIdentity:
    """Configure the drive described by ``od`` (default: our EDS; ``source`` names it in
    errors); returns what it says about itself.

    Raises ``NodeError`` (not a CiA 402 device, no cyclic synchronous torque, a refused step
    — ``SdoAborted`` — a wrong read-back or resolution), ``NodeTimeout`` (no answer),
    ``BusIoError`` (bus failure), ``EdsError`` (``od`` cannot carry the host's PDOs; checked
    after the drive's modes, so a drive without torque mode is refused as such).
    """
    od = load_od(sdo.node_id) if od is None else od
    identity = read_identity(sdo, PROFILE)
    check_torque_mode(sdo, od)
    pdos = drive_pdos(od, source)
    run_steps(sdo, drive_configuration(setup, pdos))
    resolution = Obj.POSITION_ENCODER_RESOLUTION
    increments = read_optional(sdo, resolution, 1) if resolution in od else None
    revolutions = None if increments is None else read_optional(sdo, resolution, 2)
    if increments is None or revolutions is None:
        return identity  # no 0x608F: the setup's resolution is taken as given
    if not isinstance(increments, int) or not isinstance(revolutions, int) or not revolutions:
        bad = f"{increments!r}/{revolutions!r}"
        raise NodeError(f"node {sdo.node_id}: bad encoder resolution {bad}")
    if increments != setup.increments_per_rev * revolutions:
        raise NodeError(
            f"node {sdo.node_id}: drive reports {increments} increments per {revolutions} rev, "
            f"host expects {setup.increments_per_rev} per rev"
        )
    return identity


def torque_per_current(
    sdo: SdoAccess, od: ObjectDictionary, torque_constant_nm_per_permille: float
) -> float:
    """‰ of rated torque per ‰ of rated current: 10⁶ · K_t / 0x6076 (rated torque, mN·m).

    For a drive that reports torque actual 0x6077 (see ``DriveHost``). 1.0 where the drive
    has no 0x6076, answers it as absent or with 0, or the ratio is 1 within 10⁻⁹.
    """
    rated = read_optional(sdo, Obj.RATED_TORQUE, 0) if Obj.RATED_TORQUE in od else None
    if not isinstance(rated, int) or rated <= 0:
        return 1.0
    ratio = 1e6 * torque_constant_nm_per_permille / rated
    return 1.0 if abs(ratio - 1.0) < 1e-9 else ratio
