"""Recorder: exact counts read back by mcap's own reader, schemas obeyed, drops counted."""

from __future__ import annotations

import json
import threading
import time
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import pytest
from jsonschema import Draft202012Validator
from mcap.reader import make_reader
from record_child import complete_chunks, make_frames, make_state, make_timing

from sea_hil.errors import SeaHilError
from sea_hil.record import (
    ChannelSpec,
    JointState,
    JointStates,
    LogEvent,
    LogLevel,
    LogReader,
    NullRecorder,
    Recorder,
    RecordError,
    TopicStats,
    add_sea_channels,
    read_messages,
)

CYCLES = 2000
EVENTS = 25
PERIOD_NS = 1_000_000
CONFIG = b"controller: l1rrc\nperiod_s: 0.001\n"


def record_run(path: Path, **options: Any) -> Recorder:
    """2000 cycles of state + timing + 5 frames, joint states every 10th, 25 events."""
    with Recorder(
        path,
        metadata={"sea_hil.run": {"git_commit": "abc", "bus_channel": "vcan0"}},
        attachments=[("config.yaml", "application/yaml", CONFIG)],
        **options,
    ) as recorder:
        channels = add_sea_channels(recorder)
        recorder.add_metadata("sea_hil.controller", {"K_a": 10.0, "omega": 19.071})
        for k in range(CYCLES):
            t_ns = k * PERIOD_NS
            assert recorder.put(channels.state, t_ns, make_state(k))
            assert recorder.put(channels.timing, t_ns, make_timing(k))
            for frame in make_frames(k):
                assert recorder.put(channels.frames, t_ns, frame)
            if k % 10 == 0:
                joints = (JointState("link", 0.1, 0.2, 0.3), JointState("motor", 0.1))
                recorder.put(channels.joint_states, t_ns, JointStates(t_ns, joints))
            if k % (CYCLES // EVENTS) == 0:
                recorder.put(channels.events, t_ns, LogEvent(t_ns, LogLevel.INFO, f"cycle {k}"))
    return recorder


EXPECTED = {
    "/sea/state": CYCLES,
    "/sea/timing": CYCLES,
    "/can/frames": 5 * CYCLES,
    "/joint_states": CYCLES // 10,
    "/sea/events": EVENTS,
}


@pytest.fixture(scope="module")
def run_file(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Recorder]:
    path = tmp_path_factory.mktemp("run") / "run.mcap"
    return path, record_run(path)


def test_mcap_reader_reads_exact_counts(run_file: tuple[Path, Recorder]) -> None:
    path, recorder = run_file
    with path.open("rb") as f:
        reader = make_reader(f)
        counts = Counter(channel.topic for _, channel, _ in reader.iter_messages())
        summary = reader.get_summary()
    assert counts == EXPECTED
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == sum(EXPECTED.values())
    by_topic = {c.topic: c.id for c in summary.channels.values()}
    for topic, count in EXPECTED.items():
        assert summary.statistics.channel_message_counts[by_topic[topic]] == count
    assert len(summary.chunk_indexes) > 10  # 128 KiB chunks
    assert {ci.compression for ci in summary.chunk_indexes} == {"zstd"}
    stats = recorder.stats
    assert {t: s.written for t, s in stats.topics.items()} == EXPECTED
    assert stats.written == sum(EXPECTED.values())
    assert stats.dropped == stats.failed == 0 and stats.error is None


def test_every_message_obeys_its_json_schema(run_file: tuple[Path, Recorder]) -> None:
    path, _ = run_file
    last_time: dict[str, int] = defaultdict(int)
    validators: dict[int, Any] = {}
    with path.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            assert schema is not None and schema.encoding == "jsonschema"
            assert channel.message_encoding == "json"
            if schema.id not in validators:
                document = json.loads(schema.data)
                Draft202012Validator.check_schema(document)
                assert document["type"] == "object"
                validators[schema.id] = Draft202012Validator(document)
            validators[schema.id].validate(json.loads(message.data))
            assert message.log_time >= last_time[channel.topic], "log time went backwards"
            assert message.publish_time == message.log_time
            last_time[channel.topic] = message.log_time


def test_our_reader_gives_messages_metadata_and_attachments(
    run_file: tuple[Path, Recorder],
) -> None:
    path, _ = run_file
    with LogReader(path) as log:
        assert log.complete and log.recovery is None
        states = list(log.messages("/sea/state"))
        everything = list(log.messages())
        metadata = log.metadata()
        attachments = log.attachments()
    assert [m.data["cycle"] for m in states] == list(range(CYCLES))
    assert [m.log_time_ns for m in states] == [k * PERIOD_NS for k in range(CYCLES)]
    assert len(everything) == sum(EXPECTED.values())
    times = [m.log_time_ns for m in everything]
    assert times == sorted(times)
    assert metadata == {
        "sea_hil.run": {"git_commit": "abc", "bus_channel": "vcan0"},
        "sea_hil.controller": {"K_a": "10.0", "omega": "19.071"},
    }
    assert [(a.name, a.media_type, a.data) for a in attachments] == [
        ("config.yaml", "application/yaml", CONFIG)
    ]


@pytest.mark.parametrize("compression", ["lz4", "none"])
def test_other_compressions_read_back(tmp_path: Path, compression: str) -> None:
    path = tmp_path / "run.mcap"
    record_run(path, compression=compression)
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    assert {ci.compression for ci in summary.chunk_indexes} == {
        "" if compression == "none" else "lz4"
    }
    assert Counter(m.topic for m in read_messages(path)) == EXPECTED


def blocking_channel(entered: threading.Event, release: threading.Event) -> ChannelSpec:
    def encode(payload: Any) -> dict[str, Any]:
        entered.set()
        release.wait(10)
        return {"value": payload}

    return ChannelSpec("/blocked", "test.Blocked", {"type": "object"}, encode)


def test_full_queue_drops_are_counted_and_puts_never_block(tmp_path: Path) -> None:
    entered, release = threading.Event(), threading.Event()
    recorder = Recorder(tmp_path / "drop.mcap", queue_size=4)
    try:
        channel = recorder.add_channel(blocking_channel(entered, release))
        assert recorder.put(channel, 0, 0)
        assert entered.wait(5)  # the writer is now stuck encoding record 0
        slowest = 0.0
        accepted = []
        for i in range(1, 1001):
            start = time.perf_counter()
            accepted.append(recorder.put(channel, i, i))
            slowest = max(slowest, time.perf_counter() - start)
        assert slowest < 0.05
        assert accepted == [True] * 4 + [False] * 996
        assert recorder.stats.topics["/blocked"].dropped == 996
    finally:
        release.set()
        recorder.close()
    stats = recorder.stats.topics["/blocked"]
    assert (stats.written, stats.dropped, stats.failed) == (5, 996, 0)
    assert stats.written + stats.dropped == 1001
    assert [m.data["value"] for m in read_messages(tmp_path / "drop.mcap")] == [0, 1, 2, 3, 4]


def test_puts_after_close_are_dropped_and_counted(tmp_path: Path) -> None:
    recorder = Recorder(tmp_path / "late.mcap")
    channels = add_sea_channels(recorder)
    recorder.put(channels.state, 0, make_state(0))
    recorder.close()
    recorder.close()  # idempotent
    assert not recorder.put(channels.state, 1, make_state(1))
    assert recorder.stats.topics["/sea/state"] == TopicStats(written=1, dropped=1, failed=0)
    with pytest.raises(RecordError):
        recorder.add_metadata("late", {})


def test_bad_payloads_and_times_are_counted_not_fatal(tmp_path: Path, caplog: Any) -> None:
    with Recorder(tmp_path / "bad.mcap") as recorder:
        channels = add_sea_channels(recorder)
        recorder.put(channels.state, 0, "not a state")
        recorder.put(channels.state, -5, make_state(0))
        recorder.put(channels.state, 1.5, make_state(0))  # type: ignore[arg-type]
        recorder.put(channels.state, 7, make_state(7))
    stats = recorder.stats.topics["/sea/state"]
    assert (stats.written, stats.dropped, stats.failed) == (1, 0, 3)
    assert [m.data["cycle"] for m in read_messages(tmp_path / "bad.mcap")] == [7]
    assert "record not written" in caplog.text


def test_a_chunk_closes_after_the_time_bound(tmp_path: Path) -> None:
    path = tmp_path / "slow.mcap"
    with Recorder(path, chunk_bytes=10**9, chunk_interval_s=0.05) as recorder:
        channels = add_sea_channels(recorder)
        for k in range(3):
            recorder.put(channels.state, k * PERIOD_NS, make_state(k))
        deadline = time.monotonic() + 5
        chunks = 0
        while chunks == 0 and time.monotonic() < deadline:
            time.sleep(0.02)
            chunks = complete_chunks(path.read_bytes())
        assert chunks == 1  # on disk while the recorder is still open


def test_existing_file_is_not_overwritten(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(RecordError) as excinfo:
        Recorder(path)
    assert isinstance(excinfo.value, SeaHilError) and isinstance(excinfo.value, OSError)
    assert path.read_bytes() == b"precious"
    Recorder(path, overwrite=True).close()
    with LogReader(path) as log:
        assert log.complete


def test_duplicate_topic_and_non_object_schema_are_refused(tmp_path: Path) -> None:
    with Recorder(tmp_path / "dup.mcap") as recorder:
        add_sea_channels(recorder)
        with pytest.raises(ValueError, match="already registered"):
            add_sea_channels(recorder)
        with pytest.raises(ValueError, match="type object"):
            recorder.add_channel(ChannelSpec("/x", "x", {"type": "array"}, lambda p: {}))


def test_null_recorder_has_the_same_surface() -> None:
    with NullRecorder() as recorder:
        channels = add_sea_channels(recorder)
        assert recorder.put(channels.state, 0, make_state(0))
        recorder.add_metadata("m", {"a": 1})
        recorder.add_attachment("a", "text/plain", b"")
    assert recorder.stats.written == 0 and set(recorder.stats.topics) == set(EXPECTED)
