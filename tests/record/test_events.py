"""The event schema (record/events.py): one definition, in the log, in every ``--json``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers import cli
from jsonschema import Draft202012Validator
from record_child import make_state

from sea_hil.record import LogLevel, Recorder, add_sea_channels, read_messages
from sea_hil.record.events import (
    EVENT_JSON_SCHEMA,
    EVENT_SCHEMA,
    Event,
    EventKind,
    event_of_log,
    kind_of_text,
)
from sea_hil.record.schemas import EVENTS, TIMING


def test_an_event_round_trips_through_the_log(tmp_path: Path) -> None:
    event = Event(314_000_000, EventKind.COLLISION, LogLevel.WARNING, "collision at q = 47.9°",
                  {"state": "contact", "torque_nm": 30.7, "cycle": 314, "nan": float("nan")})
    path = tmp_path / "e.mcap"
    with Recorder(path) as rec:
        channels = add_sea_channels(rec)
        rec.put(channels.events, event.t_ns, event.to_log())
    (msg,) = list(read_messages(path, "/sea/events"))
    back = event_of_log(msg.log_time_ns, msg.data)
    assert back.kind is EventKind.COLLISION and back.level is LogLevel.WARNING
    assert back.values == {"state": "contact", "torque_nm": 30.7, "cycle": 314, "nan": None}
    Draft202012Validator(EVENTS.schema).validate(msg.data)  # still a foxglove.Log
    Draft202012Validator(EVENT_JSON_SCHEMA).validate(back.to_json())


def test_older_logs_get_a_kind_from_the_text() -> None:
    old = {"timestamp": {"sec": 0, "nsec": 5}, "level": 4, "message": "safety fault: drive "
           "fault: OVER_CURRENT", "name": "sea-hil", "file": "", "line": 0}
    assert event_of_log(5, old).kind is EventKind.TRIP and event_of_log(5, old).values == {}
    assert kind_of_text("stop requested: SIGINT") is EventKind.STOP
    assert kind_of_text("drive OPERATION ENABLED") is EventKind.BRINGUP
    assert kind_of_text("something else") is EventKind.LOG


def test_the_schemas_carry_their_versions() -> None:
    assert EVENT_SCHEMA == "sea_hil.event/1" and EVENT_JSON_SCHEMA["$id"] == EVENT_SCHEMA
    assert EVENTS.schema["$comment"].startswith(EVENT_SCHEMA)
    assert TIMING.schema["$comment"] == "sea_hil.timing/1"


def test_a_wall_run_lists_its_contact_in_events(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "wall.mcap"
    code, out, _ = cli(capsys, "sim", "--wall-deg", "45", "--duration", "1.5", "--json",
                       "--out", str(path))
    assert code == 0
    sim = json.loads(out)
    contacts = [e for e in sim["events"] if e["kind"] == "collision"
                and e["values"]["state"] == "contact"]
    assert contacts and contacts[0]["level"] == "warning" and 0.2 < contacts[0]["t_s"] < 0.6
    for e in sim["events"]:
        Draft202012Validator(EVENT_JSON_SCHEMA).validate(e)
    code, out, _ = cli(capsys, "report", str(path), "--json")
    assert code == 0 and json.loads(out)["events"] == sim["events"]


def test_a_blocking_recorder_drops_nothing(tmp_path: Path) -> None:
    """Offline runs wait for the writer: a queue of 4 records, 3000 records put, none lost."""
    path = tmp_path / "b.mcap"
    with Recorder(path, queue_size=4, block=True) as rec:
        channels = add_sea_channels(rec)
        assert all(rec.put(channels.state, k, make_state(k)) for k in range(3000))
    assert rec.stats.dropped == 0 and rec.stats.written == 3000
    assert len(list(read_messages(path, "/sea/state"))) == 3000
