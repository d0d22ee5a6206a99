"""Bring-up of the drive over SDO (pre-operational, before the 1 kHz loop; may block).

Sequence: identity (0x1000 must say CiA 402), PDO mapping of RPDO1/TPDO1/TPDO2 from the EDS,
mode of operation 0x6060 = 10 checked in 0x6061, max current 0x6073, heartbeat producer
0x1017 and consumer 0x1016 (the drive watches the controller), abort-connection option
0x6007, and a check of the encoder resolution 0x608F if the drive has it. Then the caller
starts the node with ``send_nmt(bus, NmtCommand.START, node_id)``.
"""

from __future__ import annotations

from dataclasses import dataclass

from drivers.cia301.bringup import (
    DeviceIdentity,
    SdoAccess,
    SdoExpect,
    SdoStep,
    SdoWrite,
    heartbeat_steps,
    pdo_mapping_steps,
    read_identity,
    run_steps,
)
from drivers.cia301.sdo_codec import AbortCode, SdoAborted
from drivers.cia402.objects import (
    DEFAULT_INCREMENTS_PER_REV,
    MODE_CST,
    PROFILE,
    AbortConnectionOption,
    Obj,
)
from drivers.cia402.pdo import RPDO1, TPDO1, TPDO2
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


def drive_configuration(setup: DriveSetup) -> tuple[SdoStep, ...]:
    """The SDO steps of the drive configuration, in order."""
    steps: list[SdoStep] = []
    for layout in (RPDO1, TPDO1, TPDO2):
        steps += pdo_mapping_steps(layout)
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


def configure_drive(sdo: SdoAccess, setup: DriveSetup = DriveSetup()) -> DeviceIdentity:
    """Configure the drive; returns what it says about itself.

    Raises ``NodeError`` (not a CiA 402 device, a refused step — ``SdoAborted`` — a wrong
    read-back or resolution), ``NodeTimeout`` (no answer), ``BusIoError`` (bus failure).
    """
    identity = read_identity(sdo, PROFILE)
    run_steps(sdo, drive_configuration(setup))
    try:
        increments = sdo.read(Obj.POSITION_ENCODER_RESOLUTION, 1)
        revolutions = sdo.read(Obj.POSITION_ENCODER_RESOLUTION, 2)
    except SdoAborted as exc:
        if exc.code not in (AbortCode.NO_OBJECT, AbortCode.NO_SUBINDEX):
            raise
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
