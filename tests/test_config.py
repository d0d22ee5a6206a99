"""Strict configuration: every bad input is exit code 2 with one line naming file and key."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
from helpers import REPO, cli

from sea_hil.config import Config, load_config


@pytest.mark.parametrize(
    ("text", "key", "words"),
    [
        ("plant:\n  motor_inertia_kg_m2: 0.3\n  bogus: 1\n", "plant.bogus", "unknown key"),
        ("plant:\n  substeps: ten\n", "plant.substeps", "expected an integer"),
        ("plant:\n  link_inertia_kg_m2: -0.345\n", "plant.link_inertia_kg_m2", "must be > 0"),
        ("controller:\n  kind: pid\n", "controller.kind", "expected one of"),
        (
            "controller:\n  l1: {filter_T_s: 0.01, adaptive_gain: 100}\n",
            "controller.l1.adaptive_gain",
            "unstable",
        ),
        ("safety:\n  current_limit_permille: 5000\n", "safety.current_limit_permille", "rating"),
        ("plant: 3\n", "plant", "expected a mapping"),
    ],
)
def test_bad_values_name_file_and_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, key: str, words: str
) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    code, out, err = cli(capsys, "config", "check", str(f))
    assert code == 2
    assert out == ""
    line = err.strip()
    assert "\n" not in line
    assert str(f) in line and key in line and words in line


def test_yaml_syntax_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "broken.yaml"
    f.write_text("plant:\n  motor_inertia_kg_m2: [0.3\n")
    code, _, err = cli(capsys, "sim", "--config", str(f))
    assert code == 2
    assert f"{f}:" in err and "YAML syntax error" in err and "\n" not in err.strip()


def test_missing_file(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = cli(capsys, "sim", "--config", "/nonexistent/x.yaml")
    assert code == 2
    assert "/nonexistent/x.yaml: no such file" in err


def test_bad_override_from_the_command_line(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = cli(capsys, "sim", "--load-kg", "-2")
    assert code == 2 and "--load-kg: plant.load_kg: must be > 0" in err
    code, _, err = cli(capsys, "sim", "--duration", "-1")
    assert code == 2 and "--duration" in err


def test_shipped_files_load_and_paper_file_equals_defaults() -> None:
    files = sorted((REPO / "config").rglob("*.yaml"))
    assert len(files) >= 10
    for f in files:
        load_config(f)
    assert load_config(REPO / "config" / "sea-paper.yaml") == Config()


def test_files_merge_in_order() -> None:
    cfg = load_config(
        [
            REPO / "config/sea-paper.yaml",
            REPO / "config/controllers/l1rrc-T20ms.yaml",
            REPO / "config/scenarios/load-0.75.yaml",
        ]
    )
    assert cfg.controller.l1.filter_T_s == 0.02
    assert cfg.plant.load_kg == 0.75
    assert cfg.plant.motor_inertia_kg_m2 == 0.294


def test_config_check_prints_resolved_yaml(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = cli(capsys, "config", "check", str(REPO / "config/scenarios/wall.yaml"))
    assert code == 0
    assert "position_deg: 45.0" in out and "motor_inertia_kg_m2: 0.294" in out


def test_sim_json_has_the_documented_keys(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = cli(capsys, "sim", "--controller", "l1rrc", "--duration", "1.5", "--json")
    assert code == 0
    m = json.loads(out)
    for key in (
        "static_error_deg",
        "overshoot_pct",
        "rise_time_s",
        "settling_time_s",
        "t50_s",
        "peak_current_permille",
        "peak_link_speed_dps",
        "peak_contact_torque_nm",
        "cycles",
        "faults",
        "current_limit_permille",
    ):
        assert key in m
    assert m["cycles"] == 1500 and m["faults"] == []


def test_sim_compare_table(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = cli(capsys, "sim", "--compare", "--duration", "1.0", "--json")
    rows = json.loads(out)
    assert code == 0
    assert {(r["controller"], r["load_kg"]) for r in rows} == {
        (c, m) for c in ("rrc", "l1rrc", "l1rrc-gc") for m in (0.75, 1.5, 2.25)
    }


def test_wall_options_reach_the_plant(capsys: pytest.CaptureFixture[str]) -> None:
    _, out, _ = cli(
        capsys,
        "sim",
        "--controller",
        "rrc",
        "--wall-deg",
        "45",
        "--wall-stiffness",
        "100",
        "--duration",
        "1",
        "--json",
    )
    m = json.loads(out)
    assert m["peak_contact_torque_nm"] > 1.0


def test_config_dataclasses_are_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        Config().plant.load_kg = 3  # type: ignore[misc]
