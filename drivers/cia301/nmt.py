"""NMT commands, NMT states and the heartbeat/boot-up frame (CiA 301 §7.2.8).

NMT command frame: COB-ID 0x000, 2 bytes ``[command specifier, node id]`` (node 0 = all).
Heartbeat frame: COB-ID 0x700 + node, 1 byte, the producer's NMT state; the boot-up message
is a heartbeat frame carrying state 0x00.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import can

from drivers.cia301.cob_id import NMT_BROADCAST_NODE, FunctionCode, cob_id


class NmtCommand(IntEnum):
    """NMT command specifiers."""

    START = 0x01
    STOP = 0x02
    ENTER_PRE_OPERATIONAL = 0x80
    RESET_NODE = 0x81
    RESET_COMMUNICATION = 0x82


class NmtState(IntEnum):
    """NMT states as carried in the heartbeat byte."""

    BOOT_UP = 0x00
    STOPPED = 0x04
    OPERATIONAL = 0x05
    PRE_OPERATIONAL = 0x7F


#: State an NMT slave is in after executing a command; resets pass through boot-up and
#: end in pre-operational (CiA 301 Figure 48).
STATE_AFTER_COMMAND: dict[NmtCommand, NmtState] = {
    NmtCommand.START: NmtState.OPERATIONAL,
    NmtCommand.STOP: NmtState.STOPPED,
    NmtCommand.ENTER_PRE_OPERATIONAL: NmtState.PRE_OPERATIONAL,
    NmtCommand.RESET_NODE: NmtState.PRE_OPERATIONAL,
    NmtCommand.RESET_COMMUNICATION: NmtState.PRE_OPERATIONAL,
}

_NMT_STATES = {int(s) for s in NmtState}
_NMT_COMMANDS = {int(c) for c in NmtCommand}


@dataclass(frozen=True, slots=True)
class NmtRequest:
    """A decoded NMT command frame; ``node_id`` 0 addresses every node."""

    command: NmtCommand
    node_id: int

    def addresses(self, node_id: int) -> bool:
        """True if this command is meant for ``node_id``."""
        return self.node_id in (NMT_BROADCAST_NODE, node_id)


def make_nmt(command: NmtCommand, node_id: int) -> can.Message:
    """NMT command frame for ``node_id`` (0 = broadcast)."""
    if not 0 <= node_id <= 127:
        raise ValueError(f"NMT node id must be 0..127, got {node_id}")
    return can.Message(
        arbitration_id=int(FunctionCode.NMT),
        is_extended_id=False,
        data=bytes((int(command), node_id)),
    )


def decode_nmt(data: bytes | bytearray) -> NmtRequest | None:
    """Decode an NMT command payload; ``None`` if it is not a valid 2-byte command."""
    if len(data) != 2 or data[0] not in _NMT_COMMANDS or data[1] > 127:
        return None
    return NmtRequest(NmtCommand(data[0]), data[1])


def make_heartbeat(node_id: int, state: NmtState) -> can.Message:
    """Heartbeat (or, with ``NmtState.BOOT_UP``, boot-up) frame of ``node_id``."""
    return can.Message(
        arbitration_id=cob_id(FunctionCode.HEARTBEAT, node_id),
        is_extended_id=False,
        data=bytes((int(state),)),
    )


def decode_heartbeat(data: bytes | bytearray) -> NmtState | None:
    """NMT state in a heartbeat payload (bit 7 is reserved and ignored); ``None`` if invalid."""
    if len(data) != 1:
        return None
    value = data[0] & 0x7F
    return NmtState(value) if value in _NMT_STATES else None
