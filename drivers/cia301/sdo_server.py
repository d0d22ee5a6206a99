"""SDO server as a pure state machine: one 8-byte request in, at most one response out.

Serves expedited and segmented upload and download on an :class:`ObjectAccess` (normally an
:class:`~drivers.cia301.object_store.ObjectStore`). Block transfers and unknown command
specifiers are answered with abort 0x05040001; a new initiate request abandons a transfer in
progress; an abort from the client ends it silently.
"""

from __future__ import annotations

from typing import Protocol

from drivers.cia301 import sdo_codec as c
from drivers.cia301.sdo_codec import AbortCode, ClientCommand, SdoAborted


class ObjectAccess(Protocol):
    """SDO-side access to a node's objects; refusals raise ``SdoAborted``."""

    def read_raw(self, index: int, subindex: int) -> bytes: ...

    def write_raw(self, index: int, subindex: int, data: bytes) -> None: ...


class SdoServer:
    """Server side of the default SDO channel of one node."""

    def __init__(self, objects: ObjectAccess) -> None:
        self.objects = objects
        self._index = 0
        self._subindex = 0
        self._upload: bytes | None = None  # remaining data of a segmented upload
        self._download: bytearray | None = None  # data received in a segmented download
        self._download_size: int | None = None
        self._toggle = 0

    def reset(self) -> None:
        """Forget any transfer in progress (NMT reset)."""
        self._upload = None
        self._download = None

    def handle(self, request: bytes | bytearray) -> bytes | None:
        """Response to one request; ``None`` for an invalid frame or a client abort."""
        if len(request) != c.SDO_SIZE:
            return None
        ccs = c.command_specifier(request)
        try:
            if ccs == ClientCommand.INITIATE_UPLOAD:
                return self._initiate_upload(request)
            if ccs == ClientCommand.UPLOAD_SEGMENT:
                return self._upload_segment(request)
            if ccs == ClientCommand.INITIATE_DOWNLOAD:
                return self._initiate_download(request)
            if ccs == ClientCommand.DOWNLOAD_SEGMENT:
                return self._download_segment(request)
            if ccs == ClientCommand.ABORT:
                self.reset()
                return None
            if ccs in (ClientCommand.BLOCK_UPLOAD, ClientCommand.BLOCK_DOWNLOAD):
                self._index, self._subindex = c.multiplexer(request)
            raise SdoAborted(AbortCode.INVALID_COMMAND, self._index, self._subindex)
        except SdoAborted as exc:
            self.reset()
            return c.abort_frame(self._index, self._subindex, exc.code)

    def _initiate_upload(self, request: bytes | bytearray) -> bytes:
        self.reset()
        self._index, self._subindex = c.multiplexer(request)
        data = self.objects.read_raw(self._index, self._subindex)
        if not 1 <= len(data) <= 4:
            self._upload = data
            self._toggle = 0
        return c.upload_response(self._index, self._subindex, data)

    def _upload_segment(self, request: bytes | bytearray) -> bytes:
        if self._upload is None:
            raise SdoAborted(AbortCode.INVALID_COMMAND, self._index, self._subindex)
        if request[0] & c.TOGGLE != self._toggle:
            raise SdoAborted(AbortCode.TOGGLE_NOT_ALTERNATED, self._index, self._subindex)
        chunk, self._upload = self._upload[:7], self._upload[7:]
        last = not self._upload
        response = c.upload_segment_response(self._toggle, chunk, last)
        self._toggle ^= c.TOGGLE
        if last:
            self._upload = None
        return response

    def _initiate_download(self, request: bytes | bytearray) -> bytes:
        self.reset()
        self._index, self._subindex = c.multiplexer(request)
        command = request[0]
        if command & c.EXPEDITED:
            unused = (command >> 2) & 0x03 if command & c.SIZE_INDICATED else 0
            self.objects.write_raw(self._index, self._subindex, bytes(request[4 : 8 - unused]))
        else:
            self._download = bytearray()
            self._download_size = (
                int.from_bytes(request[4:8], "little") if command & c.SIZE_INDICATED else None
            )
            self._toggle = 0
        return c.download_response(self._index, self._subindex)

    def _download_segment(self, request: bytes | bytearray) -> bytes:
        if self._download is None:
            raise SdoAborted(AbortCode.INVALID_COMMAND, self._index, self._subindex)
        if request[0] & c.TOGGLE != self._toggle:
            raise SdoAborted(AbortCode.TOGGLE_NOT_ALTERNATED, self._index, self._subindex)
        chunk, last = c.segment_payload(request)
        self._download += chunk
        response = c.download_segment_response(self._toggle)
        self._toggle ^= c.TOGGLE
        if last:
            data = bytes(self._download)
            self._download = None
            if self._download_size is not None and self._download_size != len(data):
                raise SdoAborted(AbortCode.LENGTH_MISMATCH, self._index, self._subindex)
            self.objects.write_raw(self._index, self._subindex, data)
        return response
