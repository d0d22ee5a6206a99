"""The SEA drive's object description: the shipped EDS and names for its objects."""

from __future__ import annotations

from enum import IntEnum
from pathlib import Path

from canopen.objectdictionary import ObjectDictionary

from drivers.cia301.dictionary import load_eds

EDS_PATH = Path(__file__).with_name("sea_drive.eds")
PROFILE = 402  # low 16 bits of 0x1000
DEFAULT_NODE_ID = 1
DEFAULT_INCREMENTS_PER_REV = 1 << 17  # motor encoder, 0x608F:01 per 0x608F:02 revolutions
MODE_CST = 10  # 0x6060/0x6061: cyclic synchronous torque
SUPPORTED_MODES = (0, MODE_CST)  # 0 = no mode


class Obj(IntEnum):
    """Object indices of the drive (CiA 301 communication, CiA 402 profile)."""

    DEVICE_TYPE = 0x1000
    ERROR_REGISTER = 0x1001
    ERROR_HISTORY = 0x1003
    SYNC_COB_ID = 0x1005
    CYCLE_PERIOD = 0x1006  # µs between SYNCs
    DEVICE_NAME = 0x1008
    EMCY_COB_ID = 0x1014
    CONSUMER_HEARTBEAT = 0x1016
    PRODUCER_HEARTBEAT = 0x1017
    IDENTITY = 0x1018
    ERROR_BEHAVIOUR = 0x1029  # sub 1: NMT reaction to a communication error
    RPDO1_COMM = 0x1400
    RPDO1_MAP = 0x1600
    TPDO1_COMM = 0x1800
    TPDO2_COMM = 0x1801
    TPDO1_MAP = 0x1A00
    TPDO2_MAP = 0x1A01
    ABORT_CONNECTION_OPTION = 0x6007
    ERROR_CODE = 0x603F
    CONTROLWORD = 0x6040
    STATUSWORD = 0x6041
    QUICK_STOP_OPTION = 0x605A
    SHUTDOWN_OPTION = 0x605B
    DISABLE_OPERATION_OPTION = 0x605C
    HALT_OPTION = 0x605D
    FAULT_REACTION_OPTION = 0x605E
    MODES_OF_OPERATION = 0x6060
    MODES_OF_OPERATION_DISPLAY = 0x6061
    POSITION_ACTUAL = 0x6064  # increments
    VELOCITY_ACTUAL = 0x606C  # increments/s
    TARGET_TORQUE = 0x6071  # ‰ of rated torque
    MAX_TORQUE = 0x6072  # ‰ of rated torque
    MAX_CURRENT = 0x6073  # ‰ of rated current
    RATED_CURRENT = 0x6075  # mA
    RATED_TORQUE = 0x6076  # mN·m
    TORQUE_ACTUAL = 0x6077  # ‰ of rated torque
    CURRENT_ACTUAL = 0x6078  # ‰ of rated current
    TORQUE_SLOPE = 0x6087  # ‰ of rated torque per s
    POSITION_ENCODER_RESOLUTION = 0x608F  # sub 1 increments, sub 2 motor revolutions
    INTERPOLATION_PERIOD = 0x60C2  # sub 1 value, sub 2 index: value·10^index s
    SUPPORTED_DRIVE_MODES = 0x6502


class AbortConnectionOption(IntEnum):
    """0x6007: reaction to a lost connection (heartbeat consumer timeout)."""

    NO_ACTION = 0
    FAULT = 1
    DISABLE_VOLTAGE = 2
    QUICK_STOP = 3


class ErrorBehaviour(IntEnum):
    """0x1029:01: NMT state after a communication error (CiA 301)."""

    PRE_OPERATIONAL = 0
    NO_CHANGE = 1
    STOPPED = 2


def load_od(node_id: int = DEFAULT_NODE_ID) -> ObjectDictionary:
    """The drive's object dictionary for ``node_id`` (parsed once per node id; read-only)."""
    return load_eds(EDS_PATH, node_id)
