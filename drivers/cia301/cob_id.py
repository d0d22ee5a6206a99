"""COB-IDs of CiA 301's predefined connection set.

A COB-ID is ``function code + node id`` for node services (EMCY, PDOs, SDO, heartbeat) and
the bare function code for broadcast services (NMT 0x000, SYNC 0x080). Node ids are 1..127.
"""

from __future__ import annotations

from enum import IntEnum

NODE_ID_MIN = 1
NODE_ID_MAX = 127
NMT_BROADCAST_NODE = 0  # node id 0 in an NMT command addresses every node


class FunctionCode(IntEnum):
    """Base COB-IDs (function codes) of the predefined connection set (CiA 301 §7.3.5)."""

    NMT = 0x000
    SYNC = 0x080
    EMCY = 0x080  # plus node id; SYNC is the same code with node id 0
    TPDO1 = 0x180
    RPDO1 = 0x200
    TPDO2 = 0x280
    RPDO2 = 0x300
    TPDO3 = 0x380
    RPDO3 = 0x400
    TPDO4 = 0x480
    RPDO4 = 0x500
    SDO_TX = 0x580  # server → client (response)
    SDO_RX = 0x600  # client → server (request)
    HEARTBEAT = 0x700


def check_node_id(node_id: int) -> int:
    """Return ``node_id`` if it is a valid CANopen node id (1..127); else raise ``ValueError``."""
    if not NODE_ID_MIN <= node_id <= NODE_ID_MAX:
        raise ValueError(f"CANopen node id must be {NODE_ID_MIN}..{NODE_ID_MAX}, got {node_id}")
    return node_id


def cob_id(function: FunctionCode, node_id: int) -> int:
    """COB-ID of a node service: ``function + node_id``."""
    return int(function) + check_node_id(node_id)


def node_of(cob: int) -> int:
    """Node id part (low 7 bits) of an 11-bit COB-ID."""
    return cob & 0x7F
