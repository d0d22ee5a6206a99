"""Blocking SDO client over a plain ``can.BusABC``, for bring-up only (never at 1 kHz).

Why not ``canopen.SdoClient``: it needs a ``canopen.Network`` whose ``can.Notifier`` thread
reads the bus for as long as the network is connected, while our runtime owns the bus and
reads it itself in the 1 kHz loop. Handing the bus back and forth between a notifier and the
loop is fragile; the transfers are small state machines (:mod:`drivers.cia301.sdo_client`)
that are byte-tested and checked against canopen's own SDO server in the interop tests.

While it waits for a response the client calls ``on_idle()`` (if given) before each receive
attempt, so a test can pump an emulated device in the same thread, and hands frames that are
not its responses to ``on_other`` (e.g. ``host.receive``) so heartbeats and EMCYs seen during
bring-up are not lost. Time comes from ``clock_ns`` (default ``time.monotonic_ns``).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import can
from canopen.objectdictionary import ObjectDictionary, ObjectDictionaryError, ODVariable

from drivers.cia301.cob_id import FunctionCode, check_node_id, cob_id
from drivers.cia301.object_store import Value
from drivers.cia301.sdo_client import SdoDownload, SdoProtocolError, SdoUpload
from drivers.cia301.sdo_codec import AbortCode, SdoAborted
from drivers.errors import BusIoError, NodeError, NodeTimeout


class BusSdoClient:
    """SDO client of one node on ``bus``; typed reads/writes use the node's EDS ``od``."""

    def __init__(
        self,
        bus: can.BusABC,
        node_id: int,
        od: ObjectDictionary,
        *,
        timeout_s: float = 0.5,
        poll_s: float = 0.001,
        on_idle: Callable[[], None] | None = None,
        on_other: Callable[[can.Message], None] | None = None,
        clock_ns: Callable[[], int] = time.monotonic_ns,
    ) -> None:
        self.bus = bus
        self.node_id = check_node_id(node_id)
        self.od = od
        self.timeout_ns = int(timeout_s * 1e9)  # per response
        self.poll_s = poll_s
        self.on_idle = on_idle
        self.on_other = on_other
        self.clock_ns = clock_ns
        self._rx = cob_id(FunctionCode.SDO_TX, node_id)
        self._tx = cob_id(FunctionCode.SDO_RX, node_id)

    # --- typed access -------------------------------------------------------------------------

    def variable(self, index: int, subindex: int = 0) -> ODVariable:
        """EDS description of an object; raises ``NodeError`` if the EDS lacks it."""
        var = self.od.get_variable(index, subindex)
        if var is None:
            raise NodeError(f"node {self.node_id}: 0x{index:04X}:{subindex:02X} not in EDS")
        return var

    def read(self, index: int, subindex: int = 0) -> Value:
        """Upload and decode an object. Raises ``SdoAborted``/``NodeError``,
        ``NodeTimeout`` (no answer) or ``BusIoError`` (send/receive failed)."""
        var = self.variable(index, subindex)
        data = self.upload(index, subindex)
        try:
            value = var.decode_raw(data)
        except ObjectDictionaryError as exc:
            raise NodeError(
                f"node {self.node_id}: 0x{index:04X}:{subindex:02X} returned {data.hex()}"
            ) from exc
        return bytes(value) if isinstance(value, bytearray) else value

    def read_int(self, index: int, subindex: int = 0) -> int:
        """Upload an integer object; raises as :meth:`read`, ``NodeError`` if not an int."""
        value = self.read(index, subindex)
        if not isinstance(value, int):
            raise NodeError(f"node {self.node_id}: 0x{index:04X}:{subindex:02X} is not int")
        return value

    def write(self, index: int, subindex: int, value: Value) -> None:
        """Encode and download an object; raises as :meth:`read` (``ValueError`` if the value
        does not fit the EDS data type)."""
        self.download(index, subindex, bytes(self.variable(index, subindex).encode_raw(value)))

    # --- raw transfers --------------------------------------------------------------------------

    def upload(self, index: int, subindex: int) -> bytes:
        """Raw upload; raises ``SdoAborted``, ``NodeError``, ``NodeTimeout``, ``BusIoError``."""
        transfer = SdoUpload(index, subindex)
        self._run(transfer, transfer.request())
        return transfer.data

    def download(self, index: int, subindex: int, data: bytes) -> None:
        """Raw download; raises as :meth:`upload`."""
        transfer = SdoDownload(index, subindex, data)
        self._run(transfer, transfer.request())

    def _run(self, transfer: SdoUpload | SdoDownload, request: bytes | None) -> None:
        while request is not None:
            self._send(request)
            response = self._wait_response(transfer)
            try:
                request = transfer.on_response(response)
            except SdoProtocolError as exc:
                self._send(transfer.abort_request(exc.code))
                raise

    def _send(self, payload: bytes) -> None:
        msg = can.Message(arbitration_id=self._tx, is_extended_id=False, data=payload)
        try:
            self.bus.send(msg)
        except can.CanError as exc:
            raise BusIoError(f"node {self.node_id}: SDO send failed: {exc}") from exc

    def _wait_response(self, transfer: SdoUpload | SdoDownload) -> bytes:
        deadline = self.clock_ns() + self.timeout_ns
        while True:
            if self.on_idle is not None:
                self.on_idle()
            try:
                msg = self.bus.recv(timeout=self.poll_s)
            except can.CanError as exc:
                raise BusIoError(f"node {self.node_id}: SDO receive failed: {exc}") from exc
            if msg is not None:
                if msg.arbitration_id == self._rx and not (
                    msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame
                ):
                    return bytes(msg.data)
                if self.on_other is not None:
                    self.on_other(msg)
            if self.clock_ns() > deadline:
                self._send(transfer.abort_request(AbortCode.TIMEOUT))
                where = f"0x{transfer.index:04X}:{transfer.subindex:02X}"
                raise NodeTimeout(f"node {self.node_id}: no SDO response for {where}")


__all__ = ["BusSdoClient", "SdoAborted"]
