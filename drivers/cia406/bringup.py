"""Bring-up of the link encoder over SDO (pre-operational; may block).

Sequence: identity (0x1000 must say CiA 406; 0x1018 checked against the expected identity,
if one is configured), physical resolution 0x6501 (must reach the configured increments), the
TPDO mapping planned from the encoder's dictionary (``EncoderPdos``: its other PDOs disabled),
operating parameters 0x6000 (scaling on, code sequence per the setup), resolution 0x6001,
heartbeat producer 0x1017, operating status 0x6500 and total measuring range 0x6002 (whole
revolutions of the configured increments), then the preset 0x6003 if the setup has one (the
present link position reads as it: the link zero). Optional objects are skipped where the
dictionary or the encoder lacks them. Every write is read back. Then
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
    read_optional_int,
    run_steps,
    steps_in_dictionary,
)
from drivers.cia301.identity import ExpectedIdentity, check_identity
from drivers.cia406.objects import (
    DEFAULT_INCREMENTS_PER_REV,
    DIRECTION_BIT,
    PROFILE,
    SCALING_BIT,
    Obj,
    load_od,
)
from drivers.cia406.pdo import OUR_PDOS, EncoderPdos, encoder_pdos
from drivers.errors import NodeError


@dataclass(frozen=True, slots=True)
class EncoderSetup:
    """What bring-up writes to the encoder."""

    increments_per_rev: int = DEFAULT_INCREMENTS_PER_REV  # 0x6001
    producer_time_ms: int = 10  # 0x1017
    invert_direction: bool = False  # 0x6000 bit 0: the encoder counts the other way round
    preset_increments: int | None = None  # 0x6003: the present position reads as this
    expected_identity: ExpectedIdentity | None = None  # 0x1018; None: any device

    @property
    def operating_parameters(self) -> int:
        """0x6000: scaling on (0x6001 in effect), code sequence per ``invert_direction``."""
        return SCALING_BIT | (DIRECTION_BIT if self.invert_direction else 0)


def encoder_configuration(
    setup: EncoderSetup, pdos: EncoderPdos = OUR_PDOS
) -> tuple[SdoStep, ...]:
    """The SDO steps of the encoder configuration, in order (``pdos``: the PDO plan; the
    preset comes last)."""
    mapping: list[SdoStep] = []
    for layout in pdos.tpdos:
        mapping += pdo_mapping_steps(layout)
    for slot in pdos.unused:
        mapping += pdo_disable_steps(slot)
    params = setup.operating_parameters
    steps: tuple[SdoStep, ...] = (
        *mapping,
        SdoWrite(Obj.OPERATING_PARAMETERS, 0, params, "scaling, code sequence", optional=True),
        SdoWrite(Obj.MEASURING_UNITS_PER_REV, 0, setup.increments_per_rev, "resolution"),
        *heartbeat_steps(setup.producer_time_ms),
        SdoExpect(Obj.OPERATING_STATUS, 0, params, "operating status", optional=True),
    )
    if setup.preset_increments is not None:
        steps += (SdoWrite(Obj.PRESET, 0, setup.preset_increments, "preset (link zero)"),)
    return steps


def configure_encoder(
    sdo: SdoAccess, setup: EncoderSetup = EncoderSetup(), od: ObjectDictionary | None = None
) -> DeviceIdentity:
    """Configure the encoder described by ``od`` (default: our EDS); returns what it says
    about itself.

    Raises ``NodeError`` (not a CiA 406 device, not the expected identity, a resolution or
    measuring range that does not fit the configured increments, a refused step —
    ``SdoAborted`` — or a wrong read-back), ``NodeTimeout`` (no answer), ``BusIoError`` (bus
    failure), ``EdsError`` (``od`` cannot carry the host's PDOs).
    """
    od = load_od(sdo.node_id) if od is None else od
    pdos = encoder_pdos(od)
    identity = read_identity(sdo, PROFILE)
    check_identity(sdo.node_id, identity, setup.expected_identity)
    increments = setup.increments_per_rev
    resolution = _optional_in(sdo, od, Obj.SINGLE_TURN_RESOLUTION)
    if resolution is not None and resolution < increments:
        raise NodeError(
            f"node {sdo.node_id}: encoder resolves {resolution} increments per revolution "
            f"(0x6501), fewer than the configured {increments}"
        )
    run_steps(sdo, steps_in_dictionary(encoder_configuration(setup, pdos), od))
    total = _optional_in(sdo, od, Obj.TOTAL_MEASURING_RANGE)
    if total is not None and (total < increments or total % increments):
        raise NodeError(
            f"node {sdo.node_id}: total measuring range 0x6002 = {total} increments is not a "
            f"whole number of revolutions of {increments} increments"
        )
    return identity


def _optional_in(sdo: SdoAccess, od: ObjectDictionary, index: int) -> int | None:
    """An optional integer object, None where ``od`` or the encoder lacks it."""
    return read_optional_int(sdo, index) if index in od else None
