"""The SEA link encoder's object description: the shipped EDS and names for its objects."""

from __future__ import annotations

from enum import IntEnum
from pathlib import Path

from canopen.objectdictionary import ObjectDictionary

from drivers.cia301.dictionary import load_eds

EDS_PATH = Path(__file__).with_name("link_encoder.eds")
PROFILE = 406  # low 16 bits of 0x1000
DEFAULT_NODE_ID = 2
DEFAULT_INCREMENTS_PER_REV = 1 << 19  # 0x6001


class Obj(IntEnum):
    """Object indices of the encoder (CiA 301 communication, CiA 406 profile)."""

    DEVICE_TYPE = 0x1000
    ERROR_REGISTER = 0x1001
    ERROR_HISTORY = 0x1003
    DEVICE_NAME = 0x1008
    PRODUCER_HEARTBEAT = 0x1017
    IDENTITY = 0x1018
    TPDO1_COMM = 0x1800
    TPDO1_MAP = 0x1A00
    MEASURING_UNITS_PER_REV = 0x6001  # increments per revolution
    POSITION = 0x6004  # increments
    SPEED = 0x6030  # sub 1: increments/s


def load_od(node_id: int = DEFAULT_NODE_ID) -> ObjectDictionary:
    """The encoder's object dictionary for ``node_id`` (parsed once per node id; read-only)."""
    return load_eds(EDS_PATH, node_id)
