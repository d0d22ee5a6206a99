"""Bring-up of the link encoder over SDO (pre-operational; may block).

Sequence: identity (0x1000 must say CiA 406), the TPDO mapping planned from the encoder's
dictionary (``EncoderPdos``: its other PDOs disabled), resolution 0x6001,
heartbeat producer 0x1017. Then ``send_nmt(bus, NmtCommand.START, node_id)``.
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
    run_steps,
)
from drivers.cia406.objects import DEFAULT_INCREMENTS_PER_REV, PROFILE, Obj, load_od
from drivers.cia406.pdo import OUR_PDOS, EncoderPdos, encoder_pdos


@dataclass(frozen=True, slots=True)
class EncoderSetup:
    """What bring-up writes to the encoder."""

    increments_per_rev: int = DEFAULT_INCREMENTS_PER_REV  # 0x6001
    producer_time_ms: int = 10  # 0x1017


def encoder_configuration(
    setup: EncoderSetup, pdos: EncoderPdos = OUR_PDOS
) -> tuple[SdoStep, ...]:
    """The SDO steps of the encoder configuration, in order (``pdos``: the PDO plan)."""
    mapping: list[SdoStep] = []
    for layout in pdos.tpdos:
        mapping += pdo_mapping_steps(layout)
    for slot in pdos.unused:
        mapping += pdo_disable_steps(slot)
    return (
        *mapping,
        SdoWrite(Obj.MEASURING_UNITS_PER_REV, 0, setup.increments_per_rev, "resolution"),
        SdoExpect(Obj.MEASURING_UNITS_PER_REV, 0, setup.increments_per_rev, "resolution"),
        *heartbeat_steps(setup.producer_time_ms),
    )


def configure_encoder(
    sdo: SdoAccess, setup: EncoderSetup = EncoderSetup(), od: ObjectDictionary | None = None
) -> DeviceIdentity:
    """Configure the encoder described by ``od`` (default: our EDS); returns what it says
    about itself.

    Raises ``NodeError`` (not a CiA 406 device, a refused step — ``SdoAborted`` — or a wrong
    read-back), ``NodeTimeout`` (no answer), ``BusIoError`` (bus failure), ``EdsError``
    (``od`` cannot carry the host's PDOs).
    """
    pdos = encoder_pdos(load_od(sdo.node_id) if od is None else od)
    identity = read_identity(sdo, PROFILE)
    run_steps(sdo, encoder_configuration(setup, pdos))
    return identity
