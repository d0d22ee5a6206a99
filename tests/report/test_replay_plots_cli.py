"""replay bit for bit, plots, --compare, demo's report, and the error paths."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers import cli

from sea_hil.cli import build_parser
from sea_hil.record import Recorder, add_sea_channels
from sea_hil.report.log import load_run
from sea_hil.report.replay import replay

from .conftest import LoggedRun

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


# ----------------------------------------------------------------- replay


def test_replay_reproduces_every_command(
    l1_run: LoggedRun, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = cli(capsys, "replay", str(l1_run.path))
    assert code == 0, out
    assert "2000 cycles" in out and "bit for bit" in out


def test_replay_catches_a_changed_gain(
    l1_run: LoggedRun, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = cli(capsys, "replay", str(l1_run.path), "--set",
                       "controller.l1.adaptive_gain=12", "--json")
    assert code == 1
    res = json.loads(out)
    m = res["first_mismatch"]
    # C(s) is strictly proper: u2 at cycle 0 is 0 whatever K_a; cycle 1 is the first to differ
    assert m["cycle"] == 1 and m["field"] == "torque_request_nm"
    assert m["difference"] == pytest.approx(m["replayed"] - m["logged"], rel=1e-9)
    assert m["difference"] != 0.0
    assert res["overrides"] == {"controller.l1.adaptive_gain": 12}
    assert res["mismatched_cycles"] > 1900
    code, out, _ = cli(capsys, "replay", str(l1_run.path), "--set",
                       "controller.l1.adaptive_gain=12")
    assert code == 1
    assert "MISMATCH at cycle 1" in out and "torque_request_nm logged" in out


def test_replay_sees_a_change_of_one_ulp_in_the_gain(l1_run: LoggedRun) -> None:
    gain = 10.0
    res = replay(load_run(l1_run.path), {"controller.l1.adaptive_gain": gain + 2e-15})
    assert not res.ok and res.first_mismatch is not None and res.first_mismatch.cycle >= 1


def test_replay_of_an_rrc_run(rrc_run: LoggedRun, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli(capsys, "replay", str(rrc_run.path))[0] == 0
    code, out, _ = cli(capsys, "replay", str(rrc_run.path), "--set",
                       "safety.current_limit_permille=1000", "--set",
                       "safety.i2t_derated_permille=1000", "--json")
    assert code == 1  # RRC's first command (≈ 2260 ‰) is clamped lower now
    assert json.loads(out)["first_mismatch"]["field"] == "current_cmd_permille"
    code, out, _ = cli(capsys, "replay", str(rrc_run.path), "--set", "scenario.target_deg=45",
                       "--json")
    assert code == 1  # the reference is rebuilt from the scenario and checked first
    m = json.loads(out)["first_mismatch"]
    assert m["cycle"] == 0 and m["field"] == "q_d_rad"


# ----------------------------------------------------------------- plots and compare


def assert_png(path: Path) -> None:
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert width >= 1000 and height >= 800
    assert 30_000 < len(data) < 5_000_000


def test_report_plot_writes_a_png(
    l1_run: LoggedRun, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out_png = tmp_path / "figs" / "l1.png"
    code, out, _ = cli(capsys, "report", str(l1_run.path), "--plot", str(out_png))
    assert code == 0 and str(out_png) in out
    assert_png(out_png)


def test_compare_side_by_side(
    l1_run: LoggedRun, rrc_run: LoggedRun, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    png = tmp_path / "cmp.png"
    code, out, _ = cli(capsys, "report", str(rrc_run.path), "--compare", str(l1_run.path),
                       "--json", "--plot", str(png))
    assert code == 0
    c = json.loads(out)
    assert c["a"] == rrc_run.summary and c["b"] == l1_run.summary
    rows = {r["metric"]: r for r in c["table"]}
    assert rows["controller"]["a"] == "rrc" and rows["controller"]["b"] == "l1rrc"
    se = rows["static_error_deg"]
    assert se["difference"] == pytest.approx(se["b"] - se["a"])
    assert "timing.compute_us.p99" in rows  # lockstep timing is compared too
    assert_png(png)
    code, out, _ = cli(capsys, "report", str(rrc_run.path), "--compare", str(l1_run.path))
    assert code == 0
    assert "B − A" in out and "static error (°)" in out and "rrc" in out and "l1rrc" in out


# ----------------------------------------------------------------- demo


def test_demo_writes_its_report_next_to_its_logs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    short = tmp_path / "short.yaml"
    short.write_text("scenario:\n  duration_s: 0.25\n")
    base = tmp_path / "runs" / "demo.mcap"
    code, _out, err = cli(capsys, "demo", "--config", str(short), "--out", str(base))
    assert code == 0
    logs = sorted(base.parent.glob("demo-*kg.mcap"))
    assert len(logs) == 9
    md, png = base.parent / "demo-report.md", base.parent / "demo-report.png"
    assert str(md) in err
    text = md.read_text()
    table = [line for line in text.splitlines() if line.startswith("|")]
    assert len(table) == 2 + 9  # header, rule, one row per (controller, load)
    assert {line.split("|")[1].strip() for line in table[2:]} == {"rrc", "l1rrc", "l1rrc-gc"}
    assert "](demo-report.png)" in text
    assert_png(png)
    for log in logs:  # each log has its outcome and replays bit for bit
        run = load_run(log)
        assert run.outcome is not None
        assert replay(run).ok, log


# ----------------------------------------------------------------- errors and help


def test_missing_file_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for cmd in ("report", "replay"):
        code, out, err = cli(capsys, cmd, str(tmp_path / "nope.mcap"))
        assert code == 2 and out == ""
        assert err.count("\n") == 1 and "no such file" in err


def test_not_an_mcap_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not an MCAP file at all\n" * 10)
    code, _, err = cli(capsys, "report", str(junk))
    assert code == 2 and err.count("\n") == 1 and "not an MCAP file" in err


def test_log_without_metadata_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bare = tmp_path / "bare.mcap"
    with Recorder(bare) as rec:
        add_sea_channels(rec)
    for cmd in ("report", "replay"):
        code, _, err = cli(capsys, cmd, str(bare))
        assert code == 2 and err.count("\n") == 1 and "sea_hil.config" in err


def test_bad_set_exits_2(l1_run: LoggedRun, capsys: pytest.CaptureFixture[str]) -> None:
    for bad in ("controller.l1.nope=1", "controller.l1=3", "no-equals-sign",
                "controller.l1.adaptive_gain=fast"):
        code, _, err = cli(capsys, "replay", str(l1_run.path), "--set", bad)
        assert code == 2 and err.count("\n") == 1 and "--set" in err, bad


def test_help_texts_explain(capsys: pytest.CaptureFixture[str]) -> None:
    parser = build_parser()
    for cmd, words in (("report", ("--compare", "--plot", "lockstep", "truncated")),
                       ("replay", ("bit", "--set", "mismatch", "adaptive_gain"))):
        with pytest.raises(SystemExit) as exc:
            parser.parse_args([cmd, "--help"])
        assert exc.value.code == 0
        text = capsys.readouterr().out
        for w in words:
            assert w in text, (cmd, w)
