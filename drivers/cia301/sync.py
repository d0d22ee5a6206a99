"""SYNC frame (CiA 301 §7.2.5): COB-ID 0x080, no data (or one counter byte 1..240)."""

from __future__ import annotations

import can

from drivers.cia301.cob_id import FunctionCode

SYNC_COB_ID = int(FunctionCode.SYNC)


def make_sync(counter: int | None = None) -> can.Message:
    """SYNC frame; ``counter`` (1..240) adds the optional counter byte."""
    if counter is None:
        data = b""
    elif 1 <= counter <= 240:
        data = bytes((counter,))
    else:
        raise ValueError(f"SYNC counter must be 1..240, got {counter}")
    return can.Message(arbitration_id=SYNC_COB_ID, is_extended_id=False, data=data)


def is_sync_payload(data: bytes | bytearray) -> bool:
    """True for a valid SYNC payload: empty, or one counter byte 1..240."""
    return len(data) == 0 or (len(data) == 1 and 1 <= data[0] <= 240)
