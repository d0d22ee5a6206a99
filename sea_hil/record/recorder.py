"""MCAP recorder: the control loop enqueues plain values, a background thread writes them.

``Recorder.put`` only enqueues a ``(channel, log_time_ns, payload, publish_time_ns)`` tuple
with ``put_nowait``; when ``queue_size`` records wait already, the record is dropped and counted
(``Recorder.stats``), never silently: real time never blocks. An offline run (``sim``,
lockstep) opens the recorder with ``block=True``: ``put`` then waits for room, and nothing is
dropped (the log is the run's record). The writer thread converts each payload with its
channel's ``encode`` callable, serialises it to JSON and adds it to the current chunk.

Crash safety: the writer closes the current chunk when it holds ``chunk_bytes``
(uncompressed) or has been open ``chunk_interval_s`` (wall clock), then flushes the file to
the OS (and fsyncs it if asked). A process killed with SIGKILL therefore leaves a file whose
complete chunks are all readable (``sea_hil.record.reader`` with ``recover=True``); at most
the last ``chunk_interval_s`` of records are lost. ``close()`` writes the summary and index.

Times are integer nanoseconds on the producer's clock (the run's clock: ns since its start
in lockstep mode, ``time.monotonic_ns()`` in real-time mode).

Raises ``RecordError`` (``SeaHilError``, ``OSError``) when the file cannot be created or
written; ``ValueError`` for a bad channel (duplicate topic, schema not an object).
"""

from __future__ import annotations

import json
import logging
import os
import queue
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import IO, Any, Protocol

from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from sea_hil.record.errors import RecordError
from sea_hil.record.metadata import package_version

_log = logging.getLogger(__name__)

Encoder = Callable[[Any], dict[str, Any]]
#: Message records cost 31 bytes of framing on top of their data in the chunk.
_MESSAGE_OVERHEAD = 31
_BATCH = 256  # records taken from the queue per lock hold
_BLOCK_POLL_S = 0.0005  # a blocking put checks for room this often
_STOP = object()
_dumps = json.JSONEncoder(separators=(",", ":"), allow_nan=False, check_circular=False).encode


@dataclass(frozen=True)
class ChannelSpec:
    """A channel to register: JSON messages of ``schema`` made from payloads by ``encode``."""

    topic: str
    schema_name: str  # e.g. "foxglove.Log"; Foxglove recognises well-known names
    schema: Mapping[str, Any]  # a JSON Schema whose root has "type": "object"
    encode: Encoder  # payload → JSON-able dict; runs on the writer thread


class Channel:
    """A registered channel: the handle given to ``put``, and its counters."""

    __slots__ = ("dropped", "encode", "failed", "id", "topic", "written")

    def __init__(self, channel_id: int, topic: str, encode: Encoder) -> None:
        self.id = channel_id
        self.topic = topic
        self.encode = encode
        self.written = 0  # records in the file (writer thread)
        self.dropped = 0  # records not written: queue full, recorder closed or write error
        self.failed = 0  # records whose encoding raised or whose time was invalid

    def __repr__(self) -> str:
        return f"Channel({self.id}, {self.topic!r})"


@dataclass(frozen=True)
class TopicStats:
    """Record counts of one topic."""

    written: int
    dropped: int
    failed: int


@dataclass(frozen=True)
class RecorderStats:
    """Record counts per topic and in total; ``error`` is a fatal write error, if any."""

    topics: Mapping[str, TopicStats]
    written: int
    dropped: int
    failed: int
    queued: int  # records waiting in the queue
    error: str | None


def _stats(channels: Iterable[Channel], queued: int, error: str | None) -> RecorderStats:
    topics = {c.topic: TopicStats(c.written, c.dropped, c.failed) for c in channels}
    return RecorderStats(
        topics=topics,
        written=sum(s.written for s in topics.values()),
        dropped=sum(s.dropped for s in topics.values()),
        failed=sum(s.failed for s in topics.values()),
        queued=queued,
        error=error,
    )


class RecordSink(Protocol):
    """What the runtime needs of a recorder: ``Recorder`` or ``NullRecorder``."""

    def add_channel(self, spec: ChannelSpec) -> Channel: ...
    def put(
        self,
        channel: Channel,
        log_time_ns: int,
        payload: object,
        publish_time_ns: int | None = None,
    ) -> bool: ...
    def add_metadata(self, name: str, data: Mapping[str, object]) -> None: ...
    def add_attachment(
        self, name: str, media_type: str, data: bytes, log_time_ns: int = 0
    ) -> None: ...
    @property
    def stats(self) -> RecorderStats: ...
    def close(self) -> None: ...


def _compression(name: str | None) -> CompressionType:
    """``"zstd"``, ``"lz4"``, ``"none"``, or None for the best one installed."""
    if name is None:
        for candidate, module in (("zstd", "zstandard"), ("lz4", "lz4.frame")):
            try:
                __import__(module)
            except ImportError:
                continue
            return _compression(candidate)
        return CompressionType.NONE
    table = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}
    table["none"] = CompressionType.NONE
    if name not in table:
        raise ValueError(f"unknown compression {name!r}; expected zstd, lz4 or none")
    return table[name]


def _library() -> str:
    return f"sea-hil/{package_version()}; {LIBRARY_IDENTIFIER}"


class Recorder:
    """Writes an MCAP file from a background thread; ``put`` never blocks (unless ``block``).

    ``queue_size`` bounds the records waiting for the writer (exactly with one producer
    thread; each further producer thread may overshoot it by one record).

    ``metadata`` (name → key → value, keys and values passed through ``str``) and ``attachments``
    (name, media type, bytes) are written right after the header; more can be added while
    running. Use as a context manager, or call ``close()`` (idempotent). Do not call
    ``close()`` from a signal handler: set a flag there and close after the loop.

    Raises ``RecordError`` if the file exists (unless ``overwrite``) or cannot be written.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        metadata: Mapping[str, Mapping[str, object]] | None = None,
        attachments: Iterable[tuple[str, str, bytes]] = (),
        queue_size: int = 16384,  # records; ≈ 2.3 s at 1 kHz with 7 records per cycle
        chunk_bytes: int = 128 * 1024,  # uncompressed bytes that close a chunk
        chunk_interval_s: float = 0.25,  # wall-clock age that closes a chunk
        compression: str | None = None,  # "zstd", "lz4", "none"; None: best installed
        fsync: bool = False,  # also fsync after each chunk (power loss, not just SIGKILL)
        overwrite: bool = False,
        block: bool = False,  # put waits for room instead of dropping (offline runs only)
    ) -> None:
        if queue_size < 1 or chunk_bytes < 1 or chunk_interval_s <= 0:
            raise ValueError("queue_size, chunk_bytes and chunk_interval_s must be positive")
        self.path = os.fspath(path)
        # SimpleQueue: put_nowait is C code, several times cheaper than queue.Queue's; the
        # bound is kept by put() (exact for one producer thread per recorder).
        self._queue: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._queue_size = queue_size
        self._qsize, self._put_nowait = self._queue.qsize, self._queue.put_nowait
        self._chunk_bytes = chunk_bytes
        self._chunk_interval_s = chunk_interval_s
        self._fsync = fsync
        self._block = block
        self._lock = threading.Lock()  # guards the mcap Writer and the file
        self._drop_lock = threading.Lock()
        self._channels: dict[str, Channel] = {}
        self._schemas: dict[tuple[str, str], int] = {}
        self._error: BaseException | None = None
        self._closed = False
        self._in_chunk = 0  # bytes in the open chunk
        self._chunk_since: float | None = None  # monotonic s when the open chunk got data
        compression_type = _compression(compression)
        try:
            self._file: IO[bytes] = open(self.path, "wb" if overwrite else "xb")  # noqa: SIM115
        except OSError as exc:
            raise RecordError(f"{self.path}: cannot create the MCAP file: {exc}") from exc
        try:
            self._writer = Writer(self._file, chunk_size=2**62, compression=compression_type)
            self._writer.start(profile="", library=_library())
            for name, data in (metadata or {}).items():
                self._writer.add_metadata(name, _strings(data))
            for name, media_type, blob in attachments:
                self._writer.add_attachment(0, 0, name, media_type, bytes(blob))
            self._file.flush()
        except OSError as exc:
            self._file.close()
            raise RecordError(f"{self.path}: cannot write the MCAP header: {exc}") from exc
        self._thread = threading.Thread(target=self._run, name="sea-hil-recorder", daemon=True)
        self._thread.start()

    # --- producer side -----------------------------------------------------------------

    def put(
        self,
        channel: Channel,
        log_time_ns: int,
        payload: object,
        publish_time_ns: int | None = None,
    ) -> bool:
        """Enqueue one record; False if it was dropped (queue full or recorder closed).

        With ``block`` a full queue makes it wait for room (dropped only when closed or failed).
        ``log_time_ns``: the sample time of the record, ns (≥ 0) on the run's clock;
        ``publish_time_ns`` defaults to it. ``payload`` must be immutable.
        """
        if self._qsize() < self._queue_size and not self._closed:
            self._put_nowait((channel, log_time_ns, payload, publish_time_ns))
            return True
        if self._block:
            while self._qsize() >= self._queue_size and not self._closed and self._error is None \
                    and self._thread.is_alive():
                time.sleep(_BLOCK_POLL_S)
            if not self._closed and self._error is None:
                self._put_nowait((channel, log_time_ns, payload, publish_time_ns))
                return True
        with self._drop_lock:
            channel.dropped += 1
        return False

    def add_channel(self, spec: ChannelSpec) -> Channel:
        """Register a JSON channel; allowed before and while recording."""
        if spec.schema.get("type") != "object":
            raise ValueError(f"{spec.topic}: the schema's root must have type object")
        with self._lock:
            self._check_open()
            if spec.topic in self._channels:
                raise ValueError(f"{spec.topic}: channel already registered")
            data = json.dumps(spec.schema, ensure_ascii=False)
            key = (spec.schema_name, data)
            if key not in self._schemas:
                self._schemas[key] = self._writer.register_schema(
                    spec.schema_name, "jsonschema", data.encode()
                )
            channel_id = self._writer.register_channel(spec.topic, "json", self._schemas[key])
            channel = Channel(channel_id, spec.topic, spec.encode)
            self._channels[spec.topic] = channel
        return channel

    def add_metadata(self, name: str, data: Mapping[str, object]) -> None:
        """Write a metadata record now (values passed through ``str``)."""
        with self._lock:
            self._check_open()
            self._guarded(self._writer.add_metadata, name, _strings(data))

    def add_attachment(self, name: str, media_type: str, data: bytes, log_time_ns: int = 0) -> None:
        """Write an attachment now (e.g. the configuration file, ``application/yaml``)."""
        with self._lock:
            self._check_open()
            self._guarded(self._writer.add_attachment, 0, log_time_ns, name, media_type, data)

    @property
    def stats(self) -> RecorderStats:
        """A snapshot of the record counts."""
        error = None if self._error is None else repr(self._error)
        return _stats(list(self._channels.values()), self._queue.qsize(), error)

    def close(self) -> None:
        """Write everything queued, then the summary and index; close the file. Idempotent.

        Raises ``RecordError`` if writing failed at any point of the run (once).
        """
        with self._drop_lock:
            if self._closed:
                return
            self._closed = True
        self._queue.put(_STOP)
        self._thread.join()
        self._drop_queued()
        with self._lock:
            if self._error is None:
                self._guarded(self._writer.finish)
            try:
                self._file.close()
            except OSError as exc:
                self._error = self._error or exc
        if self._error is not None:
            raise RecordError(f"{self.path}: writing the MCAP file failed: {self._error}")

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # --- writer thread -----------------------------------------------------------------

    def _run(self) -> None:
        try:
            self._loop()
        except BaseException as exc:  # a bug here must not pass unnoticed
            with self._lock:
                self._fail(exc)
            raise

    def _loop(self) -> None:
        get, get_nowait = self._queue.get, self._queue.get_nowait
        while True:
            timeout = None
            if self._chunk_since is not None:
                timeout = max(0.0, self._chunk_since + self._chunk_interval_s - time.monotonic())
            try:
                batch = [get(timeout=timeout)]
            except queue.Empty:
                with self._lock:
                    self._close_chunk()
                continue
            while len(batch) < _BATCH:
                try:
                    batch.append(get_nowait())
                except queue.Empty:
                    break
            with self._lock:
                for item in batch:
                    if item is _STOP:
                        return
                    self._write(*item)
                if self._chunk_since is not None and (
                    time.monotonic() - self._chunk_since >= self._chunk_interval_s
                ):
                    self._close_chunk()

    def _write(self, channel: Channel, log_time: Any, payload: object, publish: Any) -> None:
        if self._error is not None:
            with self._drop_lock:
                channel.dropped += 1
            return
        publish = log_time if publish is None else publish
        try:
            if not (_is_time(log_time) and _is_time(publish)):
                raise ValueError(f"times must be integer ns ≥ 0, got {log_time!r}, {publish!r}")
            data = _dumps(channel.encode(payload)).encode()
        except Exception as exc:  # a producer's bad value must not stop the recording
            channel.failed += 1
            if channel.failed == 1:
                _log.warning("%s: record not written (more are counted): %r", channel.topic, exc)
            return
        if self._guarded(self._writer.add_message, channel.id, log_time, data, publish, sync=False):
            channel.written += 1
            if self._chunk_since is None:
                self._chunk_since = time.monotonic()
            self._in_chunk += _MESSAGE_OVERHEAD + len(data)
            if self._in_chunk >= self._chunk_bytes:
                self._close_chunk()
        else:
            with self._drop_lock:
                channel.dropped += 1

    def _close_chunk(self) -> None:
        """Finish the open chunk and push it to the OS (caller holds ``_lock``)."""
        if self._chunk_since is None or self._error is not None:
            return
        self._guarded(self._writer.flush)
        self._chunk_since, self._in_chunk = None, 0

    def _guarded(self, operation: Callable[..., object], *args: object, sync: bool = True) -> bool:
        """Run a Writer operation, then (``sync``) push the file to the OS; caller holds
        ``_lock``. The first failure stops the recording and is kept for ``close()``."""
        try:
            operation(*args)
            if sync:
                self._file.flush()
                if self._fsync:
                    os.fsync(self._file.fileno())
        except (OSError, ValueError) as exc:
            self._fail(exc)
            return False
        return True

    def _fail(self, exc: BaseException) -> None:
        if self._error is None:
            self._error = exc
            _log.error("%s: recording stopped: %r", self.path, exc)

    def _drop_queued(self) -> None:
        while True:
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                return
            if item is not _STOP:
                with self._drop_lock:
                    item[0].dropped += 1

    def _check_open(self) -> None:
        if self._closed:
            raise RecordError(f"{self.path}: the recorder is closed")


def _strings(data: Mapping[str, object]) -> dict[str, str]:
    return {str(k): str(v) for k, v in data.items()}


def _is_time(value: object) -> bool:
    return isinstance(value, int) and 0 <= value < 2**64


class NullRecorder:
    """A recorder that records nothing (recording switched off; benchmark baseline)."""

    def __init__(self) -> None:
        self._channels: dict[str, Channel] = {}

    def add_channel(self, spec: ChannelSpec) -> Channel:
        """Return a handle for ``spec``; nothing is registered anywhere."""
        channel = Channel(len(self._channels) + 1, spec.topic, spec.encode)
        self._channels[spec.topic] = channel
        return channel

    def put(
        self,
        channel: Channel,
        log_time_ns: int,
        payload: object,
        publish_time_ns: int | None = None,
    ) -> bool:
        """Discard the record."""
        return True

    def add_metadata(self, name: str, data: Mapping[str, object]) -> None:
        """Discard the metadata."""

    def add_attachment(self, name: str, media_type: str, data: bytes, log_time_ns: int = 0) -> None:
        """Discard the attachment."""

    @property
    def stats(self) -> RecorderStats:
        """All zero."""
        return _stats(self._channels.values(), 0, None)

    def close(self) -> None:
        """Nothing to close."""

    def __enter__(self) -> NullRecorder:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
