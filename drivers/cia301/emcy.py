"""EMCY frame codec (CiA 301 §7.2.7): COB-ID 0x080 + node, 8 bytes.

Layout: error code u16 LE, error register u8 (0x1001), five manufacturer-specific bytes.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import can

from drivers.cia301.cob_id import FunctionCode, cob_id
from drivers.cia301.error_codes import error_name

_EMCY = struct.Struct("<HB5s")
EMCY_SIZE = _EMCY.size  # 8 bytes


@dataclass(frozen=True, slots=True)
class EmcyFrame:
    """Payload of one emergency message."""

    error_code: int  # u16, CiA 301/402 error code; 0x00xx = error reset
    error_register: int  # u8, 0x1001 at the time of the error
    manufacturer: bytes = bytes(5)  # five manufacturer-specific bytes

    @property
    def is_reset(self) -> bool:
        """True for an "error reset / no error" EMCY (code 0x00xx)."""
        return self.error_code & 0xFF00 == 0

    @property
    def name(self) -> str:
        """Readable name of the error code."""
        return error_name(self.error_code)

    def encode(self) -> bytes:
        """8 payload bytes; raises ``ValueError`` if a field is out of range."""
        if len(self.manufacturer) != 5:
            raise ValueError("EMCY manufacturer field must be 5 bytes")
        if not (0 <= self.error_code <= 0xFFFF and 0 <= self.error_register <= 0xFF):
            raise ValueError("EMCY error code must be u16 and error register u8")
        return _EMCY.pack(self.error_code, self.error_register, self.manufacturer)

    @classmethod
    def decode(cls, data: bytes | bytearray) -> EmcyFrame:
        """Decode 8 payload bytes; raises ``ValueError`` on another length."""
        if len(data) != EMCY_SIZE:
            raise ValueError(f"EMCY payload must be {EMCY_SIZE} bytes, got {len(data)}")
        code, register, manufacturer = _EMCY.unpack(bytes(data))
        return cls(code, register, manufacturer)


def make_emcy(node_id: int, frame: EmcyFrame) -> can.Message:
    """EMCY frame of ``node_id``."""
    return can.Message(
        arbitration_id=cob_id(FunctionCode.EMCY, node_id),
        is_extended_id=False,
        data=frame.encode(),
    )
