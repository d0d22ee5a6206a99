"""SDO client transfers as pure state machines over 8-byte payloads.

A transfer yields its first request with :meth:`request`, then takes each server response in
:meth:`on_response`, which returns the next request or ``None`` when the transfer is done.
It never touches a bus: :mod:`drivers.cia301.bus_sdo` does the I/O.
"""

from __future__ import annotations

from drivers.cia301 import sdo_codec as c
from drivers.cia301.sdo_codec import AbortCode, SdoAborted, ServerCommand


class SdoProtocolError(SdoAborted):
    """The server answered out of protocol; the client must send an abort with ``code``."""


class _Transfer:
    """Common part of an upload or download of one object."""

    def __init__(self, index: int, subindex: int) -> None:
        self.index = index
        self.subindex = subindex
        self.done = False
        self._toggle = 0

    def abort_request(self, code: int) -> bytes:
        """Abort frame for this transfer (sent by the client on a protocol error or timeout)."""
        return c.abort_frame(self.index, self.subindex, code)

    def _fail(self, code: AbortCode) -> SdoProtocolError:
        self.done = True
        return SdoProtocolError(code, self.index, self.subindex)

    def _check_common(self, data: bytes | bytearray) -> int:
        """Validate a response and return its server command specifier; raise on abort."""
        if len(data) != c.SDO_SIZE:
            raise self._fail(AbortCode.INVALID_COMMAND)
        scs = c.command_specifier(data)
        if scs == ServerCommand.ABORT:
            self.done = True
            raise SdoAborted(c.abort_code(data), self.index, self.subindex)
        return scs

    def _check_multiplexer(self, data: bytes | bytearray) -> None:
        if c.multiplexer(data) != (self.index, self.subindex):
            raise self._fail(AbortCode.INVALID_COMMAND)


class SdoUpload(_Transfer):
    """Read one object (expedited or segmented upload); the value is in :attr:`data`."""

    def __init__(self, index: int, subindex: int) -> None:
        super().__init__(index, subindex)
        self.data = b""
        self._size: int | None = None
        self._buffer = bytearray()
        self._segmented = False

    def request(self) -> bytes:
        """Initiate upload request."""
        return c.initiate_upload_request(self.index, self.subindex)

    def on_response(self, data: bytes | bytearray) -> bytes | None:
        """Next request, or ``None`` when :attr:`data` holds the value.

        Raises ``SdoAborted`` on an abort from the server and ``SdoProtocolError`` on an
        out-of-protocol response.
        """
        scs = self._check_common(data)
        if not self._segmented:
            if scs != ServerCommand.INITIATE_UPLOAD:
                raise self._fail(AbortCode.INVALID_COMMAND)
            self._check_multiplexer(data)
            command = data[0]
            if command & c.EXPEDITED:
                unused = (command >> 2) & 0x03 if command & c.SIZE_INDICATED else 0
                self.data = bytes(data[4 : 8 - unused])
                self.done = True
                return None
            if command & c.SIZE_INDICATED:
                self._size = int.from_bytes(data[4:8], "little")
            self._segmented = True
            return c.upload_segment_request(self._toggle)
        if scs != ServerCommand.UPLOAD_SEGMENT:
            raise self._fail(AbortCode.INVALID_COMMAND)
        if data[0] & c.TOGGLE != self._toggle:
            raise self._fail(AbortCode.TOGGLE_NOT_ALTERNATED)
        chunk, last = c.segment_payload(data)
        self._buffer += chunk
        if not last:
            self._toggle ^= c.TOGGLE
            return c.upload_segment_request(self._toggle)
        if self._size is not None and self._size != len(self._buffer):
            raise self._fail(AbortCode.LENGTH_MISMATCH)
        self.data = bytes(self._buffer)
        self.done = True
        return None


class SdoDownload(_Transfer):
    """Write one object (expedited for 1..4 bytes, else segmented download)."""

    def __init__(self, index: int, subindex: int, data: bytes) -> None:
        super().__init__(index, subindex)
        self._remaining = bytes(data)
        self._segmented = not 1 <= len(data) <= 4
        self._initiated = False
        self._last_sent = False

    def request(self) -> bytes:
        """Initiate download request (expedited or segmented)."""
        return c.initiate_download_request(self.index, self.subindex, self._remaining)

    def on_response(self, data: bytes | bytearray) -> bytes | None:
        """Next request, or ``None`` when the server has confirmed the write.

        Raises ``SdoAborted`` on an abort from the server and ``SdoProtocolError`` on an
        out-of-protocol response.
        """
        scs = self._check_common(data)
        if not self._initiated:
            if scs != ServerCommand.INITIATE_DOWNLOAD:
                raise self._fail(AbortCode.INVALID_COMMAND)
            self._check_multiplexer(data)
            self._initiated = True
            if not self._segmented:
                self.done = True
                return None
            return self._next_segment()
        if scs != ServerCommand.DOWNLOAD_SEGMENT:
            raise self._fail(AbortCode.INVALID_COMMAND)
        if data[0] & c.TOGGLE != self._toggle:
            raise self._fail(AbortCode.TOGGLE_NOT_ALTERNATED)
        self._toggle ^= c.TOGGLE
        if self._last_sent:
            self.done = True
            return None
        return self._next_segment()

    def _next_segment(self) -> bytes:
        chunk, self._remaining = self._remaining[:7], self._remaining[7:]
        self._last_sent = not self._remaining
        return c.download_segment_request(self._toggle, chunk, self._last_sent)

