"""What a run logs, read back independently, and the report recomputed from the log alone."""

from __future__ import annotations

import json
import shutil
import struct
import threading
from pathlib import Path

import can
import pytest
from helpers import cli, config
from jsonschema import Draft202012Validator
from mcap.reader import make_reader

from sea_hil.cli.output import to_json
from sea_hil.record.schemas import STATE_FIELDS
from sea_hil.report.log import load_run
from sea_hil.report.report import report_of
from sea_hil.runtime.clock import RealTimeClocks
from sea_hil.runtime.controller import ControllerNode, RunOptions
from sea_hil.runtime.emulator import PlantEmulator
from sea_hil.runtime.session import open_recorder, record_outcome, run_summary
from sea_hil.summary.run import OUTCOME, Outcome

from .conftest import LoggedRun


def test_one_state_message_per_cycle(l1_run: LoggedRun) -> None:
    log = load_run(l1_run.path)
    assert len(log.states) == len(l1_run.records) == 2000
    assert [s["cycle"] for s in log.states] == list(range(2000))
    assert [s["t_ns"] for s in log.states] == [k * 1_000_000 for k in range(2000)]
    assert list(log.states[0]) == [f.name for f in STATE_FIELDS]
    assert len(log.timing) == 2000


def test_report_json_equals_the_runs_own_json(
    l1_run: LoggedRun, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = cli(capsys, "report", str(l1_run.path), "--json")
    assert code == 0
    assert json.loads(out) == l1_run.summary
    assert l1_run.summary["mode"] == "lockstep" and l1_run.summary["cycles"] == 2000


def test_logged_floats_round_trip_bit_for_bit(l1_run: LoggedRun) -> None:
    """JSON carries every double exactly (repr), which is what makes replay bit-exact."""
    log = load_run(l1_run.path)
    for rec, s in zip(l1_run.records, log.states, strict=True):
        for name in ("q_rad", "theta_rad", "q_d_rad", "torque_request_nm", "torque_cmd_nm",
                     "current_cmd_permille", "sigma1"):
            assert struct.pack("<d", getattr(rec, name)) == struct.pack("<d", s[name]), name
        assert s["fresh"] is rec.fresh and s["t_ns"] == rec.t_ns


def test_file_reads_with_the_mcap_packages_own_reader(l1_run: LoggedRun) -> None:
    with l1_run.path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        for schema in summary.schemas.values():
            assert schema.encoding == "jsonschema"
            doc = json.loads(schema.data)
            Draft202012Validator.check_schema(doc)
            assert doc["type"] == "object"
        last: dict[str, int] = {}
        counts: dict[str, int] = {}
        validators: dict[int, Draft202012Validator] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert channel.message_encoding == "json"
            assert message.log_time >= last.get(channel.topic, 0), channel.topic
            last[channel.topic] = message.log_time
            n = counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if n % 97 == 1:  # a sample of every topic obeys its schema
                v = validators.setdefault(schema.id, Draft202012Validator(json.loads(schema.data)))
                v.validate(json.loads(message.data))
        assert counts["/sea/state"] == counts["/sea/timing"] == 2000
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert {"sea_hil.run", "sea_hil.config", "sea_hil.controller", OUTCOME} <= set(meta)
    outcome = meta[OUTCOME]
    assert outcome["mode"] == "lockstep" and outcome["exit_reason"] == "completed"
    assert outcome["send_errors"] == "0" and int(outcome["frames_tx"]) > 4000
    assert int(outcome["frames_rx"]) > 6000 and outcome["cycles"] == "2000"


def test_outcome_record_round_trips() -> None:
    o = Outcome("realtime", "interrupted", 1234, 1, 2, 3, 4, 5, 500_000, 1.2345678901234567,
                6, 800.0, "SCHED_FIFO 50", "CPU 3", None, 7)
    assert Outcome.from_metadata(o.to_metadata(), "x") == o


def test_report_text_and_timing(l1_run: LoggedRun, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = cli(capsys, "report", str(l1_run.path))
    assert code == 0
    assert "l1rrc, load 1.5 kg" in out and "lockstep" in out
    assert "static error" in out and "faults" in out
    assert "period error p50/p99/max" in out and "missed deadlines" in out
    assert "not in --json" in out  # lockstep: the wall-clock timing is shown, not summarised


def test_sim_log_reports_what_sim_printed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A tight deflection limit trips in the step; against a wall; report == `sim --json`."""
    path = tmp_path / "sim.mcap"
    tight = tmp_path / "tight.yaml"
    tight.write_text("safety:\n  max_deflection_deg: 4.0\n")
    args = ["--config", str(tight), "--wall-deg", "80", "--duration", "0.8"]
    code, out, _ = cli(capsys, "sim", *args, "--json", "--out", str(path))
    assert code == 1
    sim = json.loads(out)
    assert sim["faults"][0]["reason"] == "deflection_limit"
    assert sim["peak_contact_torque_nm"] is not None
    code, out, _ = cli(capsys, "report", str(path), "--json")
    assert code == 0 and json.loads(out) == sim
    assert cli(capsys, "replay", str(path))[0] == 0  # the watchdog's trip is recomputed


def test_drive_fault_run_report_and_replay(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A fault from outside the watchdog (the drive's EMCY) is fed into the replay."""
    from drivers.cia301.error_codes import ErrorCode

    from .conftest import logged_run

    def arm(emu: PlantEmulator) -> None:
        def inject(e: PlantEmulator) -> None:
            if e.stats.syncs == 300:
                e.inject_fault(int(ErrorCode.CONTINUOUS_OVER_CURRENT))

        emu.on_sync = inject

    run = logged_run(tmp_path / "fault.mcap", config(**{"scenario.duration_s": 0.6}), arm)
    assert run.result.exit_reason == "fault" and run.summary["faults"][0]["reason"] == "drive_fault"
    code, out, _ = cli(capsys, "report", str(run.path), "--json")
    assert code == 0 and json.loads(out) == run.summary
    code, out, _ = cli(capsys, "report", str(run.path))
    assert "FAULT drive_fault" in out and "safety fault" in out  # the metric and the event
    code, out, _ = cli(capsys, "replay", str(run.path))
    assert code == 0, out
    assert "fault fed in from the log" in out


def test_realtime_run_report_equals_its_json(tmp_path: Path) -> None:
    """Real time (emulator on its own thread): timing and bus figures come back from the log."""
    cfg = config(**{"scenario.duration_s": 0.4})
    path = tmp_path / "rt.mcap"
    ctrl = can.Bus(interface="virtual", channel="report-rt", receive_own_messages=False)
    emu_bus = can.Bus(interface="virtual", channel="report-rt", receive_own_messages=False)
    stop: list[int] = []
    emu = PlantEmulator(cfg, emu_bus, lockstep=False)
    emu.boot()
    thread = threading.Thread(target=emu.serve, args=(lambda: bool(stop),), name="emu")
    thread.start()
    sink = open_recorder(path, cfg, ["sea-hil", "run"], None)
    try:
        node = ControllerNode(cfg, ctrl, RealTimeClocks(round(cfg.controller.period_s * 1e9)),
                              RunOptions(recorder=sink, realtime_scheduling=False))
        res = node.execute()
        record_outcome(sink, res)
    finally:
        stop.append(1)
        thread.join()
        sink.close()
        ctrl.shutdown()
        emu_bus.shutdown()
    live = run_summary(res)
    live["log"] = str(path)
    log = load_run(path)
    assert log.mode == "realtime"
    got = report_of(log)
    assert json.loads(to_json(got)) == json.loads(to_json(live))
    assert {"timing", "bus"} <= set(got) and got["bus"]["frames_tx"] == res.bus.frames_tx


def test_truncated_log_is_reported_in_recovery_mode(
    l1_run: LoggedRun, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cut = tmp_path / "cut.mcap"
    data = l1_run.path.read_bytes()
    cut.write_bytes(data[: len(data) * 6 // 10])
    code, out, _ = cli(capsys, "report", str(cut))
    assert code == 0
    assert "truncated log read in recovery mode" in out
    code, out, _ = cli(capsys, "report", str(cut), "--json")
    m = json.loads(out)
    assert 0 < m["cycles"] < 2000 and m["exit"] == "unknown" and m["bus"]["send_errors"] is None
    assert any("truncated" in n for n in m["notes"])
    code, out, _ = cli(capsys, "replay", str(cut))
    assert code == 0 and "recovered cycles" in out


def test_copy_of_a_log_reports_the_same(l1_run: LoggedRun, tmp_path: Path) -> None:
    other = tmp_path / "copy.mcap"
    shutil.copy(l1_run.path, other)
    a, b = report_of(load_run(l1_run.path)), report_of(load_run(other))
    assert a.pop("log") != b.pop("log") and a == b
