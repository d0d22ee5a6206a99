"""Crash safety: a run killed with SIGKILL leaves every complete chunk readable; a run
stopped with SIGINT leaves a complete file; a file cut anywhere recovers a clean prefix."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader
from record_child import complete_chunks, make_state

from sea_hil.record import LogReader, Recorder, RecordError, add_sea_channels, read_messages

CHILD = Path(__file__).with_name("record_child.py")


def start_child(path: Path, mode: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, str(CHILD), str(path), mode],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_for_chunks(path: Path, child: subprocess.Popen[str], chunks: int) -> None:
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        assert child.poll() is None, child.stderr.read() if child.stderr else ""
        if path.exists() and complete_chunks(path.read_bytes()) >= chunks:
            return
        time.sleep(0.05)
    child.kill()
    child.communicate()
    pytest.fail(f"no {chunks} complete chunks within 20 s")


def state_messages_in_complete_chunks(data: bytes) -> int:
    """Counted independently: mcap's StreamReader until the cut makes it raise."""
    topics: dict[int, str] = {}
    count = 0
    try:
        for record in StreamReader(io.BytesIO(data)).records:
            if isinstance(record, Channel):
                topics[record.id] = record.topic
            elif isinstance(record, Message):
                count += topics[record.channel_id] == "/sea/state"
    except Exception:
        pass
    return count


def test_sigkill_leaves_every_complete_chunk_readable(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    child = start_child(path, "kill")
    wait_for_chunks(path, child, 5)
    time.sleep(0.13)  # land somewhere inside a chunk
    os.kill(child.pid, signal.SIGKILL)
    child.communicate(timeout=20)
    assert child.returncode == -signal.SIGKILL

    with pytest.raises(RecordError, match="recover=True"):
        LogReader(path)
    with LogReader(path, recover=True) as log:
        cycles = [m.data["cycle"] for m in log.messages("/sea/state")]
        times = [m.log_time_ns for m in log.messages()]
        assert log.truncated and log.recovery is not None and log.recovery.chunks >= 5
        assert "sea_hil.run" in log.metadata()
        assert [a.name for a in log.attachments()] == ["config.yaml"]
    independent = state_messages_in_complete_chunks(path.read_bytes())
    assert len(cycles) > 0
    assert cycles == list(range(len(cycles)))  # a contiguous prefix 0..N-1
    assert len(cycles) >= independent > 0
    assert times == sorted(times)


def test_sigint_close_leaves_a_complete_file(tmp_path: Path) -> None:
    path = tmp_path / "stopped.mcap"
    child = start_child(path, "sigint")
    wait_for_chunks(path, child, 3)
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=20)
    assert child.returncode == 0, err
    report = json.loads(out)
    assert report["dropped"] == 0
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == report["written"] == 7 * report["cycles"]
    assert len(summary.chunk_indexes) == summary.statistics.chunk_count >= 3
    cycles = [m.data["cycle"] for m in read_messages(path, "/sea/state")]
    assert cycles == list(range(report["cycles"]))


@pytest.fixture(scope="module")
def small_file(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    path = tmp_path_factory.mktemp("cut") / "full.mcap"
    with Recorder(path, chunk_bytes=4096, metadata={"m": {"k": "v"}}) as recorder:
        channels = add_sea_channels(recorder)
        for k in range(300):
            recorder.put(channels.state, k * 1_000_000, make_state(k))
    return path.read_bytes()


def test_a_file_cut_anywhere_recovers_the_complete_chunks(
    small_file: bytes, tmp_path: Path
) -> None:
    total = len(small_file)
    cut_path = tmp_path / "cut.mcap"
    previous = 0
    for cut in [*range(0, 40), *range(40, total, 331), total - 1]:
        cut_path.write_bytes(small_file[:cut])
        with LogReader(cut_path, recover=True) as log:
            cycles = [m.data["cycle"] for m in log.messages()]
            assert log.recovery is not None and log.recovery.valid_bytes <= cut
        assert cycles == list(range(len(cycles)))
        assert len(cycles) >= state_messages_in_complete_chunks(small_file[:cut])
        assert len(cycles) >= previous  # more file, never fewer messages
        previous = len(cycles)
    assert previous == 300  # cut inside the trailing magic: everything is there


def test_not_an_mcap_file(tmp_path: Path) -> None:
    path = tmp_path / "junk.mcap"
    path.write_bytes(b"definitely not mcap")
    with pytest.raises(RecordError, match="not an MCAP file"):
        LogReader(path, recover=True)
