"""``with_trajectory``: the one-string reference spec of ``run --trajectory``."""

from __future__ import annotations

from pathlib import Path

import pytest

from sea_hil.config import Config
from sea_hil.errors import ConfigError, UsageError
from sea_hil.trajectory import with_trajectory


def test_kinds_set_their_scenario_keys() -> None:
    cfg = Config()
    step = with_trajectory(cfg, "step:30").scenario
    assert (step.trajectory, step.target_deg) == ("step", 30.0)
    ramp = with_trajectory(cfg, "ramp:20:45").scenario
    assert (ramp.trajectory, ramp.target_deg, ramp.ramp_speed_dps) == ("ramp", 20.0, 45.0)
    sine = with_trajectory(cfg, "sine:10:2").scenario
    assert (sine.trajectory, sine.target_deg, sine.sine_frequency_hz) == ("sine", 10.0, 2.0)
    bare = with_trajectory(cfg, "ramp").scenario
    assert (bare.trajectory, bare.target_deg) == ("ramp", cfg.scenario.target_deg)


@pytest.mark.parametrize("spec", ["step", "step:1:2", "ramp:1:2:3", "sine:x", "wave:1"])
def test_malformed_specs_are_usage_errors(spec: str) -> None:
    with pytest.raises(UsageError, match="--trajectory"):
        with_trajectory(Config(), spec)


def test_a_csv_file_is_checked_before_use(tmp_path: Path) -> None:
    good = tmp_path / "ok.csv"
    good.write_text("t_s,q_d_deg\n0,0\n1,10\n", encoding="utf-8")
    sc = with_trajectory(Config(), str(good)).scenario
    assert (sc.trajectory, sc.file) == ("file", str(good))
    bad = tmp_path / "bad.csv"
    bad.write_text("0,0\n0,1\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="time must increase"):
        with_trajectory(Config(), str(bad))
