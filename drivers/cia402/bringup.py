"""Bring-up of the drive over SDO (pre-operational, before the 1 kHz loop; may block).

Sequence: identity (0x1000 must say CiA 402; 0x1018 checked against the expected identity,
if one is configured), supported drive modes 0x6502 (bit 9, cyclic synchronous torque, must be
set where the dictionary has the object and the drive answers it), the PDO mapping planned from
the drive's dictionary (``DrivePdos``: its other PDOs disabled), mode of operation 0x6060 = 10
checked in 0x6061, max current 0x6073, heartbeat producer 0x1017 and consumer 0x1016 (the drive
watches the controller), abort-connection option 0x6007; then the device objects
(:func:`drive_object_steps`: SYNC COB-ID 0x1005, cycle period 0x1006, interpolation period
0x60C2, quick-stop option 0x605A, max torque 0x6072; each skipped where the dictionary or the
drive lacks it), and the scale checks: rated current/torque 0x6075/0x6076 against the torque
constant, encoder resolution 0x608F against the configured increments, where the drive has
them. Every write is read back. Then the caller starts the node with
``send_nmt(bus, NmtCommand.START, node_id)``.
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
    read_optional_int,
    run_steps,
    steps_in_dictionary,
)
from drivers.cia301.cob_id import FunctionCode
from drivers.cia301.identity import ExpectedIdentity, check_identity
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
RATED_TORQUE_TOLERANCE = 0.01  # relative: 0x6076 is whole mN·m, K_t is given to ~3 digits


@dataclass(frozen=True, slots=True)
class DriveSetup:
    """What bring-up writes to the drive."""

    controller_node_id: int = CONTROLLER_NODE_ID
    consumer_time_ms: int = 50  # 0x1016: drive declares the controller lost after this
    producer_time_ms: int = 10  # 0x1017: drive heartbeat period
    max_current_permille: int = 1000  # 0x6073, ‰ of rated current (limits torque too)
    abort_connection: AbortConnectionOption = AbortConnectionOption.QUICK_STOP  # 0x6007
    increments_per_rev: int = DEFAULT_INCREMENTS_PER_REV  # expected in 0x608F
    cycle_period_us: int = 1000  # 0x1006 and 0x60C2: the control period, µs
    quick_stop_option: int = 2  # 0x605A: torque ramp to zero, then SWITCH ON DISABLED
    max_torque_permille: int | None = None  # 0x6072, ‰ of rated torque; None: = max current
    expected_identity: ExpectedIdentity | None = None  # 0x1018; None: any device
    # K_t, N·m per ‰ of rated current: 0x6076 must equal 1000 ‰ × K_t; None: not checked
    torque_constant_nm_per_permille: float | None = None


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
    steps += drive_object_steps(setup)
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


def interpolation_period(period_us: int) -> tuple[int, int]:
    """0x60C2 (value, index) with value·10^index s = ``period_us`` (1 ms → (1, −3)).

    The coarsest index whose value is a whole number of at most 255; raises ``ValueError``
    for a period that has none (not a whole number of µs up to 255 s).
    """
    for index in range(0, -7, -1):
        unit_us = 10 ** (6 + index)
        if period_us % unit_us == 0 and 1 <= period_us // unit_us <= 255:
            return period_us // unit_us, index
    raise ValueError(f"{period_us} µs is not expressible as 0x60C2 (value ≤ 255, index −6..0)")


def drive_object_steps(setup: DriveSetup) -> tuple[SdoStep, ...]:
    """SYNC and cycle-time objects, stop reaction and torque limit (each optional, read back)."""
    value, index = interpolation_period(setup.cycle_period_us)
    max_torque = setup.max_torque_permille
    if max_torque is None:
        max_torque = setup.max_current_permille  # 1 ‰ torque = 1 ‰ current
    return (
        SdoExpect(Obj.SYNC_COB_ID, 0, int(FunctionCode.SYNC), "SYNC consumer", optional=True),
        SdoWrite(Obj.CYCLE_PERIOD, 0, setup.cycle_period_us, "cycle period µs", optional=True),
        SdoWrite(Obj.INTERPOLATION_PERIOD, 1, value, "interpolation period", optional=True),
        SdoWrite(Obj.INTERPOLATION_PERIOD, 2, index, "interpolation index", optional=True),
        SdoWrite(Obj.QUICK_STOP_OPTION, 0, setup.quick_stop_option, "quick stop", optional=True),
        SdoWrite(Obj.MAX_TORQUE, 0, max_torque, "max torque ‰", optional=True),
    )


def configure_drive(
    sdo: SdoAccess,
    setup: DriveSetup = DriveSetup(),
    od: ObjectDictionary | None = None,
    source: str = "EDS",
) -> DeviceIdentity:
    """Configure the drive described by ``od`` (default: our EDS; ``source`` names it in
    errors); returns what it says about itself.

    Raises ``NodeError`` (not a CiA 402 device or not the expected identity, no cyclic
    synchronous torque, a refused step — ``SdoAborted`` — a wrong read-back, rated torque or
    resolution), ``NodeTimeout`` (no answer), ``BusIoError`` (bus failure), ``EdsError``
    (``od`` cannot carry the host's PDOs; checked after the drive's modes, so a drive without
    torque mode is refused as such).
    """
    od = load_od(sdo.node_id) if od is None else od
    identity = read_identity(sdo, PROFILE)
    check_identity(sdo.node_id, identity, setup.expected_identity)
    check_torque_mode(sdo, od)
    pdos = drive_pdos(od, source)
    run_steps(sdo, steps_in_dictionary(drive_configuration(setup, pdos), od))
    check_rated_torque(sdo, od, setup.torque_constant_nm_per_permille)
    check_encoder_resolution(sdo, od, setup.increments_per_rev)
    return identity


def check_rated_torque(
    sdo: SdoAccess, od: ObjectDictionary, torque_constant_nm_per_permille: float | None
) -> None:
    """0x6075/0x6076 against K_t: 1000 ‰ current × K_t must be the rated torque (±1 %).

    Raises ``NodeError`` on a mismatch (torque would be mis-scaled); a drive without the
    objects (in ``od`` or answered as absent), or no K_t given, is not checked.
    """
    if torque_constant_nm_per_permille is None:
        return
    if Obj.RATED_CURRENT not in od or Obj.RATED_TORQUE not in od:
        return
    current_ma = read_optional_int(sdo, Obj.RATED_CURRENT)
    torque_mnm = read_optional_int(sdo, Obj.RATED_TORQUE)
    if current_ma is None or torque_mnm is None:
        return
    expected_mnm = torque_constant_nm_per_permille * 1e6  # N·m/‰ × 1000 ‰ × 1000 mN·m/N·m
    if current_ma <= 0 or abs(torque_mnm - expected_mnm) > RATED_TORQUE_TOLERANCE * expected_mnm:
        raise NodeError(
            f"node {sdo.node_id}: rated torque 0x6076 = {torque_mnm} mN·m at rated current "
            f"0x6075 = {current_ma} mA, but the torque constant {torque_constant_nm_per_permille:g}"
            f" N·m/‰ makes {expected_mnm:.0f} mN·m (tolerance "
            f"{RATED_TORQUE_TOLERANCE:.0%}): torque would be mis-scaled"
        )


def check_encoder_resolution(sdo: SdoAccess, od: ObjectDictionary, increments_per_rev: int) -> None:
    """0x608F against the configured increments; raises ``NodeError`` on a mismatch.

    A drive without 0x608F (in ``od`` or answered as absent) is not checked (the configured
    resolution is taken as given).
    """
    resolution = Obj.POSITION_ENCODER_RESOLUTION
    increments = read_optional(sdo, resolution, 1) if resolution in od else None
    revolutions = None if increments is None else read_optional(sdo, resolution, 2)
    if increments is None or revolutions is None:
        return
    if not isinstance(increments, int) or not isinstance(revolutions, int) or not revolutions:
        bad = f"{increments!r}/{revolutions!r}"
        raise NodeError(f"node {sdo.node_id}: bad encoder resolution {bad}")
    if increments != increments_per_rev * revolutions:
        raise NodeError(
            f"node {sdo.node_id}: drive reports {increments} increments per {revolutions} rev, "
            f"host expects {increments_per_rev} per rev"
        )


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
