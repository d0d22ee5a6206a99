"""The SEA link encoder's object description: the shipped EDS and names for its objects."""

from __future__ import annotations

from enum import IntEnum
from pathlib import Path

from canopen.objectdictionary import ObjectDictionary

from drivers.cia301.dictionary import load_eds

EDS_PATH = Path(__file__).with_name("link_encoder.eds")
PROFILE = 406  # low 16 bits of 0x1000
DEFAULT_NODE_ID = 2
DEFAULT_INCREMENTS_PER_REV = 1 << 19  # 0x6001 and 0x6501
REVOLUTIONS = 4096  # distinguishable revolutions of the multi-turn encoder (0x6002)
DIRECTION_BIT = 0x0001  # 0x6000/0x6500 bit 0: code sequence, 1 = counts inverted
SCALING_BIT = 0x0004  # 0x6000/0x6500 bit 2: scaling function, 1 = 0x6001 in effect


class Obj(IntEnum):
    """Object indices of the encoder (CiA 301 communication, CiA 406 profile)."""

    DEVICE_TYPE = 0x1000
    ERROR_REGISTER = 0x1001
    ERROR_HISTORY = 0x1003
    SYNC_COB_ID = 0x1005
    DEVICE_NAME = 0x1008
    EMCY_COB_ID = 0x1014
    PRODUCER_HEARTBEAT = 0x1017
    IDENTITY = 0x1018
    TPDO1_COMM = 0x1800
    TPDO1_MAP = 0x1A00
    OPERATING_PARAMETERS = 0x6000  # bit 0 code sequence, bit 2 scaling
    MEASURING_UNITS_PER_REV = 0x6001  # increments per revolution
    TOTAL_MEASURING_RANGE = 0x6002  # increments
    PRESET = 0x6003  # increments
    POSITION = 0x6004  # increments
    SPEED = 0x6030  # sub 1: increments/s
    OPERATING_STATUS = 0x6500  # 0x6000 in effect
    SINGLE_TURN_RESOLUTION = 0x6501  # physical increments per revolution


def load_od(node_id: int = DEFAULT_NODE_ID) -> ObjectDictionary:
    """The encoder's object dictionary for ``node_id`` (parsed once per node id; read-only)."""
    return load_eds(EDS_PATH, node_id)
