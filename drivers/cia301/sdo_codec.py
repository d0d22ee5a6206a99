"""SDO frame codec (CiA 301 §7.2.4): expedited and segmented transfers, abort codes.

Every SDO frame is 8 bytes: a command byte, then (for initiate and abort frames) the
multiplexer ``index u16 LE, subindex u8`` and four data bytes. Requests go to 0x600 + node,
responses come from 0x580 + node. Block transfer is not implemented (a server answers it with
abort 0x05040001, which CiA 301 allows).
"""

from __future__ import annotations

import struct
from enum import IntEnum

from drivers.errors import NodeError

SDO_SIZE = 8
_MUX = struct.Struct("<BHB")  # command, index, subindex
_MUX_U32 = struct.Struct("<BHBL")  # command, index, subindex, u32 (size or abort code)


class ClientCommand(IntEnum):
    """Client command specifiers (bits 7..5 of a request's command byte)."""

    DOWNLOAD_SEGMENT = 0
    INITIATE_DOWNLOAD = 1
    INITIATE_UPLOAD = 2
    UPLOAD_SEGMENT = 3
    ABORT = 4
    BLOCK_UPLOAD = 5
    BLOCK_DOWNLOAD = 6


class ServerCommand(IntEnum):
    """Server command specifiers (bits 7..5 of a response's command byte)."""

    UPLOAD_SEGMENT = 0
    DOWNLOAD_SEGMENT = 1
    INITIATE_UPLOAD = 2
    INITIATE_DOWNLOAD = 3
    ABORT = 4


TOGGLE = 0x10  # toggle bit t of segment frames
EXPEDITED = 0x02  # bit e of initiate frames
SIZE_INDICATED = 0x01  # bit s of initiate frames
LAST_SEGMENT = 0x01  # bit c of segment frames


class AbortCode(IntEnum):
    """SDO abort codes (CiA 301 Table 22)."""

    TOGGLE_NOT_ALTERNATED = 0x05030000
    TIMEOUT = 0x05040000
    INVALID_COMMAND = 0x05040001
    OUT_OF_MEMORY = 0x05040005
    UNSUPPORTED_ACCESS = 0x06010000
    WRITE_ONLY = 0x06010001
    READ_ONLY = 0x06010002
    NO_OBJECT = 0x06020000
    CANNOT_MAP = 0x06040041
    PDO_LENGTH_EXCEEDED = 0x06040042
    PARAMETER_INCOMPATIBLE = 0x06040043
    INTERNAL_INCOMPATIBLE = 0x06040047
    HARDWARE_ERROR = 0x06060000
    LENGTH_MISMATCH = 0x06070010
    LENGTH_TOO_HIGH = 0x06070012
    LENGTH_TOO_LOW = 0x06070013
    NO_SUBINDEX = 0x06090011
    INVALID_VALUE = 0x06090030
    VALUE_TOO_HIGH = 0x06090031
    VALUE_TOO_LOW = 0x06090032
    GENERAL = 0x08000000
    CANNOT_STORE = 0x08000020
    LOCAL_CONTROL = 0x08000021
    DEVICE_STATE = 0x08000022
    NO_DATA = 0x08000024


ABORT_NAMES: dict[int, str] = {
    AbortCode.TOGGLE_NOT_ALTERNATED: "toggle bit not alternated",
    AbortCode.TIMEOUT: "SDO protocol timed out",
    AbortCode.INVALID_COMMAND: "client/server command specifier not valid or unknown",
    AbortCode.OUT_OF_MEMORY: "out of memory",
    AbortCode.UNSUPPORTED_ACCESS: "unsupported access to an object",
    AbortCode.WRITE_ONLY: "attempt to read a write only object",
    AbortCode.READ_ONLY: "attempt to write a read only object",
    AbortCode.NO_OBJECT: "object does not exist in the object dictionary",
    AbortCode.CANNOT_MAP: "object cannot be mapped to the PDO",
    AbortCode.PDO_LENGTH_EXCEEDED: "number and length of mapped objects exceed PDO length",
    AbortCode.PARAMETER_INCOMPATIBLE: "general parameter incompatibility",
    AbortCode.INTERNAL_INCOMPATIBLE: "general internal incompatibility in the device",
    AbortCode.HARDWARE_ERROR: "access failed due to a hardware error",
    AbortCode.LENGTH_MISMATCH: "data type does not match, length does not match",
    AbortCode.LENGTH_TOO_HIGH: "data type does not match, length too high",
    AbortCode.LENGTH_TOO_LOW: "data type does not match, length too low",
    AbortCode.NO_SUBINDEX: "sub-index does not exist",
    AbortCode.INVALID_VALUE: "invalid value for parameter",
    AbortCode.VALUE_TOO_HIGH: "value of parameter written too high",
    AbortCode.VALUE_TOO_LOW: "value of parameter written too low",
    AbortCode.GENERAL: "general error",
    AbortCode.CANNOT_STORE: "data cannot be transferred or stored to the application",
    AbortCode.LOCAL_CONTROL: "data cannot be stored because of local control",
    AbortCode.DEVICE_STATE: "data cannot be stored because of the present device state",
    AbortCode.NO_DATA: "no data available",
}


def abort_name(code: int) -> str:
    """Readable name of an SDO abort code."""
    return ABORT_NAMES.get(code, f"unknown abort code 0x{code:08X}")


class SdoAborted(NodeError):
    """An SDO transfer was aborted (by the peer, or by us on a protocol error).

    On a server this is how an object refuses an access; on a client it reports the abort.
    """

    def __init__(self, code: int, index: int = 0, subindex: int = 0) -> None:
        self.code = code
        self.index = index
        self.subindex = subindex
        super().__init__(
            f"SDO abort 0x{code:08X} at 0x{index:04X}:{subindex:02X}: {abort_name(code)}"
        )


def command_specifier(data: bytes | bytearray) -> int:
    """Command specifier (bits 7..5) of an SDO frame."""
    return data[0] >> 5


def multiplexer(data: bytes | bytearray) -> tuple[int, int]:
    """``(index, subindex)`` of an initiate or abort frame."""
    _, index, subindex = _MUX.unpack_from(bytes(data))
    return index, subindex


def abort_frame(index: int, subindex: int, code: int) -> bytes:
    """Abort transfer frame (either direction): ``80 ii ii ss cc cc cc cc``."""
    return _MUX_U32.pack(ClientCommand.ABORT << 5, index, subindex, code)


def abort_code(data: bytes | bytearray) -> int:
    """Abort code of an abort frame."""
    return int(_MUX_U32.unpack_from(bytes(data))[3])


# --- client → server -------------------------------------------------------------------------


def initiate_upload_request(index: int, subindex: int) -> bytes:
    """``40 ii ii ss 00 00 00 00``."""
    return _MUX.pack(ClientCommand.INITIATE_UPLOAD << 5, index, subindex) + bytes(4)


def initiate_download_request(index: int, subindex: int, data: bytes) -> bytes:
    """Expedited (1..4 bytes: ``23/27/2B/2F``) or segmented initiate (``21`` + size)."""
    if 1 <= len(data) <= 4:
        unused = 4 - len(data)
        command = ClientCommand.INITIATE_DOWNLOAD << 5 | unused << 2 | EXPEDITED | SIZE_INDICATED
        return _MUX.pack(command, index, subindex) + data + bytes(unused)
    command = ClientCommand.INITIATE_DOWNLOAD << 5 | SIZE_INDICATED
    return _MUX_U32.pack(command, index, subindex, len(data))


def download_segment_request(toggle: int, chunk: bytes, last: bool) -> bytes:
    """Download segment: ``000t nnnc`` + up to 7 data bytes (``n`` = unused bytes)."""
    unused = 7 - len(chunk)
    command = ClientCommand.DOWNLOAD_SEGMENT << 5 | toggle | unused << 1 | int(last)
    return bytes((command,)) + chunk + bytes(unused)


def upload_segment_request(toggle: int) -> bytes:
    """Upload segment request: ``60`` or ``70`` (toggle set), 7 reserved bytes."""
    return bytes((ClientCommand.UPLOAD_SEGMENT << 5 | toggle,)) + bytes(7)


# --- server → client -------------------------------------------------------------------------


def upload_response(index: int, subindex: int, data: bytes) -> bytes:
    """Initiate upload response: expedited ``43/47/4B/4F`` for 1..4 bytes, else ``41`` + size."""
    if 1 <= len(data) <= 4:
        unused = 4 - len(data)
        command = ServerCommand.INITIATE_UPLOAD << 5 | unused << 2 | EXPEDITED | SIZE_INDICATED
        return _MUX.pack(command, index, subindex) + data + bytes(unused)
    command = ServerCommand.INITIATE_UPLOAD << 5 | SIZE_INDICATED
    return _MUX_U32.pack(command, index, subindex, len(data))


def upload_segment_response(toggle: int, chunk: bytes, last: bool) -> bytes:
    """Upload segment response: ``000t nnnc`` + up to 7 data bytes."""
    unused = 7 - len(chunk)
    command = ServerCommand.UPLOAD_SEGMENT << 5 | toggle | unused << 1 | int(last)
    return bytes((command,)) + chunk + bytes(unused)


def download_response(index: int, subindex: int) -> bytes:
    """Initiate download response: ``60 ii ii ss 00 00 00 00``."""
    return _MUX.pack(ServerCommand.INITIATE_DOWNLOAD << 5, index, subindex) + bytes(4)


def download_segment_response(toggle: int) -> bytes:
    """Download segment response: ``20`` or ``30`` (toggle set), 7 reserved bytes."""
    return bytes((ServerCommand.DOWNLOAD_SEGMENT << 5 | toggle,)) + bytes(7)


def segment_payload(data: bytes | bytearray) -> tuple[bytes, bool]:
    """``(data bytes, last)`` of a segment frame (either direction)."""
    unused = (data[0] >> 1) & 0x07
    return bytes(data[1 : 8 - unused]), bool(data[0] & LAST_SEGMENT)
