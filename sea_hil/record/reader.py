"""Read sea-hil MCAP logs: decoded JSON messages, metadata and attachments.

A complete file (footer and summary present) is read with mcap's seeking reader through its
chunk index. A truncated file, left by a run that was killed, is read with ``recover=True``:
its records are scanned from the start up to the first incomplete one, and every message of
every complete chunk is returned; ``LogReader.recovery`` says where the file was cut. A chunk
that is complete but fails its CRC ends the readable part too (``recovery.reason`` says so).

Times are integer nanoseconds on the recording's clock (``log_time``, as the producer gave it).

Raises ``RecordError`` (``SeaHilError``, ``OSError``) for a file that cannot be opened, is
not MCAP, is truncated (without ``recover``), or holds a message that is not JSON.
"""

from __future__ import annotations

import heapq
import json
import os
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace
from typing import IO, Any, NamedTuple

from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Chunk, Message, Metadata
from mcap.stream_reader import MAGIC_SIZE, StreamReader, breakup_chunk

from sea_hil.record.errors import RecordError

_MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEADER = struct.Struct("<BQ")  # opcode, body length
_TIME = struct.Struct("<Q")


class LogMessage(NamedTuple):
    """One decoded message."""

    topic: str
    log_time_ns: int
    data: dict[str, Any]


class LogAttachment(NamedTuple):
    """One attachment (e.g. the configuration file)."""

    name: str
    media_type: str
    data: bytes
    log_time_ns: int


@dataclass(frozen=True)
class Recovery:
    """Where a truncated file was cut and what survived."""

    file_bytes: int  # size of the file
    valid_bytes: int  # bytes up to the end of the last complete record
    chunks: int  # complete chunks
    reason: str  # why reading stopped there


class _Scan(NamedTuple):
    recovery: Recovery
    start_times: list[int]  # earliest log time of each chunk (or loose message), file order


def _scan(stream: IO[bytes], size: int) -> _Scan:
    """Walk the record headers up to the first record that does not fit in the file."""
    head = stream.read(MAGIC_SIZE)
    if head != _MAGIC[: len(head)]:
        raise RecordError("not an MCAP file (bad magic)")
    if len(head) < MAGIC_SIZE:
        return _Scan(Recovery(size, 0, 0, "cut inside the magic"), [])
    position, times, chunks = MAGIC_SIZE, [], 0
    reason = "cut inside a record"
    while True:
        header = stream.read(_RECORD_HEADER.size)
        if len(header) < _RECORD_HEADER.size:
            reason = "cut at a record boundary" if not header else reason
            break
        opcode, length = _RECORD_HEADER.unpack(header)
        end = position + _RECORD_HEADER.size + length
        if end > size:
            break
        if opcode == Opcode.CHUNK:  # message_start_time is the first field
            times.append(_TIME.unpack(stream.read(_TIME.size))[0])
            chunks += 1
        elif opcode == Opcode.MESSAGE:  # channel id (2), sequence (4), log_time (8)
            times.append(_TIME.unpack(stream.read(6 + _TIME.size)[6:])[0])
        position = end
        stream.seek(position)
        if opcode == Opcode.FOOTER:
            reason = "cut after the footer"
            break
    return _Scan(Recovery(size, position, chunks, reason), times)


class _Prefix:
    """A read-only view of the first ``limit`` bytes of a stream (from its current offset)."""

    def __init__(self, stream: IO[bytes], limit: int) -> None:
        self._stream, self._left = stream, limit

    def read(self, size: int = -1) -> bytes:
        size = self._left if size < 0 else min(size, self._left)
        data = self._stream.read(size)
        self._left -= len(data)
        return data


def _decode(topic: str, data: bytes) -> dict[str, Any]:
    try:
        value = json.loads(data)
    except (UnicodeDecodeError, ValueError) as exc:
        raise RecordError(f"{topic}: message is not JSON: {exc}") from exc
    if not isinstance(value, dict):
        raise RecordError(f"{topic}: message is not a JSON object")
    return value


def _topic_set(topics: Iterable[str] | str | None) -> set[str] | None:
    if topics is None:
        return None
    return {topics} if isinstance(topics, str) else set(topics)


class LogReader:
    """An open sea-hil MCAP log.

    ``recover=False``: the file must be complete. ``recover=True``: a complete file is read
    as usual; a truncated one is read up to its last complete record, and ``recovery`` is set.
    """

    def __init__(self, path: str | os.PathLike[str], *, recover: bool = False) -> None:
        self.path = os.fspath(path)
        try:
            self._file: IO[bytes] = open(self.path, "rb")  # noqa: SIM115
            size = os.fstat(self._file.fileno()).st_size
        except OSError as exc:
            raise RecordError(f"{self.path}: cannot open: {exc}") from exc
        self.recovery: Recovery | None = None
        self._start_times: list[int] = []
        try:
            self._reader = make_reader(self._file)
            self._reader.get_summary()
            self.complete = True
        except Exception as exc:  # any failure here means: no usable footer and summary
            self.complete = False
            if not recover:
                self._file.close()
                raise RecordError(
                    f"{self.path}: incomplete MCAP file ({exc!r}); read it with recover=True"
                ) from exc
            self._file.seek(0)
            try:
                scan = _scan(self._file, size)
            except RecordError as err:
                self._file.close()
                raise RecordError(f"{self.path}: {err}") from err
            self.recovery, self._start_times = scan

    @property
    def truncated(self) -> bool:
        """True if the file has no valid footer and summary."""
        return not self.complete

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def __enter__(self) -> LogReader:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def messages(self, topics: Iterable[str] | str | None = None) -> Iterator[LogMessage]:
        """Decoded messages of ``topics`` (all if None) in log-time order (file order on ties)."""
        wanted = _topic_set(topics)
        if self.complete:
            for _schema, channel, message in self._reader.iter_messages(
                topics=None if wanted is None else sorted(wanted), log_time_order=True
            ):
                yield LogMessage(
                    channel.topic, message.log_time, _decode(channel.topic, message.data)
                )
        else:
            yield from self._recovered_messages(wanted)

    def metadata(self) -> dict[str, dict[str, str]]:
        """Metadata records by name (a later record of the same name wins)."""
        if self.complete:
            records: Iterable[Metadata] = self._reader.iter_metadata()
        else:
            records = (r for r in self._records() if isinstance(r, Metadata))
        return {r.name: dict(r.metadata) for r in records}

    def attachments(self) -> list[LogAttachment]:
        """Attachments in file order."""
        if self.complete:
            records: Iterable[Attachment] = self._reader.iter_attachments()
        else:
            records = (r for r in self._records() if isinstance(r, Attachment))
        return [LogAttachment(r.name, r.media_type, r.data, r.log_time) for r in records]

    # --- truncated files ---------------------------------------------------------------

    def _records(self) -> Iterator[Any]:
        """Records of the complete prefix, chunks not broken up (truncated files only)."""
        assert self.recovery is not None
        self._file.seek(0)
        prefix = _Prefix(self._file, self.recovery.valid_bytes)
        try:
            yield from StreamReader(prefix, emit_chunks=True).records  # type: ignore[arg-type]
        except EndOfFile:
            return

    def _recovered_messages(self, wanted: set[str] | None) -> Iterator[LogMessage]:
        # Merge in log-time order: a pending message is released once no later record
        # (whose earliest time the scan knows) can hold an earlier one.
        later_min = [*self._start_times[1:], 2**64]
        for i in range(len(later_min) - 2, -1, -1):
            later_min[i] = min(later_min[i], later_min[i + 1])
        channels: dict[int, Channel] = {}
        pending: list[tuple[int, int, int, LogMessage]] = []
        serial = data_records = good_chunks = 0
        for record in self._records():
            if isinstance(record, Chunk):
                try:
                    inner = breakup_chunk(record, validate_crc=True)
                except Exception as exc:  # a corrupt chunk ends the readable part
                    assert self.recovery is not None
                    self.recovery = replace(
                        self.recovery,
                        chunks=good_chunks,
                        reason=f"corrupt chunk after {good_chunks} good ones: {exc!r}",
                    )
                    break
                good_chunks += 1
            elif isinstance(record, Message | Channel):
                inner = [record]
            else:
                continue
            for item in inner:
                if isinstance(item, Channel):
                    channels[item.id] = item
                elif isinstance(item, Message):
                    topic = channels[item.channel_id].topic
                    if wanted is None or topic in wanted:
                        message = LogMessage(topic, item.log_time, _decode(topic, item.data))
                        heapq.heappush(pending, (item.log_time, data_records, serial, message))
                        serial += 1
            if isinstance(record, Chunk | Message):
                horizon = later_min[data_records]
                data_records += 1
                while pending and pending[0][0] < horizon:
                    yield heapq.heappop(pending)[3]
        while pending:
            yield heapq.heappop(pending)[3]


def read_messages(
    path: str | os.PathLike[str],
    topics: Iterable[str] | str | None = None,
    *,
    recover: bool = False,
) -> Iterator[LogMessage]:
    """Decoded messages of ``topics`` from the file at ``path``, in log-time order."""
    with LogReader(path, recover=recover) as log:
        yield from log.messages(topics)
