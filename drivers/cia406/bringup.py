"""Bring-up of the link encoder over SDO (pre-operational; may block).

Sequence: identity (0x1000 must say CiA 406), TPDO1 mapping from the EDS, resolution 0x6001,
heartbeat producer 0x1017. Then ``send_nmt(bus, NmtCommand.START, node_id)``.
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
from drivers.cia406.objects import DEFAULT_INCREMENTS_PER_REV, PROFILE, Obj
from drivers.cia406.pdo import TPDO1


@dataclass(frozen=True, slots=True)
class EncoderSetup:
    """What bring-up writes to the encoder."""

    increments_per_rev: int = DEFAULT_INCREMENTS_PER_REV  # 0x6001
    producer_time_ms: int = 10  # 0x1017


def encoder_configuration(setup: EncoderSetup) -> tuple[SdoStep, ...]:
    """The SDO steps of the encoder configuration, in order."""
    return (
        *pdo_mapping_steps(TPDO1),
        SdoWrite(Obj.MEASURING_UNITS_PER_REV, 0, setup.increments_per_rev, "resolution"),
        SdoExpect(Obj.MEASURING_UNITS_PER_REV, 0, setup.increments_per_rev, "resolution"),
        *heartbeat_steps(setup.producer_time_ms),
    )


def configure_encoder(sdo: SdoAccess, setup: EncoderSetup = EncoderSetup()) -> DeviceIdentity:
    """Configure the encoder; returns what it says about itself.

    Raises ``NodeError`` (not a CiA 406 device, a refused step — ``SdoAborted`` — or a wrong
    read-back), ``NodeTimeout`` (no answer), ``BusIoError`` (bus failure).
    """
    identity = read_identity(sdo, PROFILE)
    run_steps(sdo, encoder_configuration(setup))
    return identity
