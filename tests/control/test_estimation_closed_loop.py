"""The observer in the loop: steady-state current ripple, and the Fig. 5 figures kept."""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
import pytest
from helpers import Trace, config, traced_sim

from sea_hil import build
from sea_hil.config import Config
from sea_hil.control.base import Controller
from sea_hil.control.estimators import SpeedEstimator
from sea_hil.model.sea import SeaModel
from sea_hil.sim import simulate

# `sea-hil sim --compare --json` before the observer (backward differences), commit 459686f:
# (static error °, t50 s, peak current ‰)
BEFORE = {
    ("rrc", 0.75): (9.9555, 0.158, 2261.2),
    ("rrc", 1.5): (-0.0019, 0.195, 2261.2),
    ("rrc", 2.25): (-9.9584, 0.227, 2261.2),
    ("l1rrc", 0.75): (0.0002, 0.299, 333.6),
    ("l1rrc", 1.5): (-0.0007, 0.302, 380.4),
    ("l1rrc", 2.25): (-0.0007, 0.316, 439.2),
    ("l1rrc-gc", 0.75): (0.0007, 0.292, 341.2),
    ("l1rrc-gc", 1.5): (0.0000, 0.299, 393.0),
    ("l1rrc-gc", 2.25): (0.0003, 0.313, 449.3),
}
# Peak current (‰) of the same runs with the true speeds (the plant's, at the sample) and
# ideal encoders: what the laws ask for when the speed is known. The backward difference's
# peak was above it: for L1-RRC by its quantisation chatter (+14…+21 %; with ideal encoders
# it gives 274.7, 329.2, 385.2 / 287.0, 342.9, 399.3), for RRC also by its half-period lag
# through the DOb (2244.9 with ideal encoders, +17 %).
TRUE_SPEED_PEAK = {
    "rrc": (1926.7, 1926.7, 1926.7),
    "l1rrc": (275.5, 329.7, 385.7),
    "l1rrc-gc": (287.9, 342.8, 399.7),
}
LOADS = (0.75, 1.5, 2.25)


@cache
def run(kind: str, load_kg: float = 1.5) -> Trace:
    return traced_sim(config(**{"controller.kind": kind, "plant.load_kg": load_kg}))


def tail_ripple_permille(res: Trace, seconds: float = 0.5) -> float:
    n = round(seconds / res.config.controller.period_s)
    current = np.array([r.safe.current_permille for r in res.records[-n:]])
    return float(np.ptp(current))


@pytest.mark.parametrize("kind", ["l1rrc", "rrc", "l1rrc-gc"])
def test_steady_state_current_ripple_within_25_permille(kind: str) -> None:
    """Issue 14: L1-RRC, 1.5 kg, 0 → 90°, last 0.5 s of 3 s, default encoders (17/19 bit):
    ≤ 25 ‰ p-p (114.5 ‰ with backward differences); likewise for the other laws."""
    res = run(kind)
    assert res.config.scenario.duration_s == 3.0 and res.config.scenario.target_deg == 90.0
    assert res.config.encoders.motor_increments_per_rev == 2**17
    assert tail_ripple_permille(res) <= 25.0


def test_backward_difference_still_chatters() -> None:
    """The comparison the bandwidth was derived against: kind 'difference' is the old path."""
    cfg = config(**{"controller.estimator.kind": "difference",
                    "controller.estimator.bandwidth_rad_s": 0.0})  # fmt: skip
    assert tail_ripple_permille(traced_sim(cfg)) == pytest.approx(114.5, abs=0.1)


@pytest.mark.parametrize("kind", ["rrc", "l1rrc", "l1rrc-gc"])
@pytest.mark.parametrize("i_load", range(3))
def test_fig5_figures_are_kept(kind: str, i_load: int) -> None:
    """Static error within 0.01° and t50 within 10 ms of the figures before (the acceptance
    line of issue 14); peak current within 10 % of the true-speed figure. Not of the figure
    before: that one carried the old estimator's chatter and lag (see TRUE_SPEED_PEAK); the
    observer's peak is 10–20 % below it, and never above it."""
    load = LOADS[i_load]
    static, t50, peak = BEFORE[(kind, load)]
    m = run(kind, load).metrics()
    assert m["static_error_deg"] == pytest.approx(static, abs=0.01)
    assert m["t50_s"] == pytest.approx(t50, abs=0.010)
    assert m["peak_current_permille"] == pytest.approx(TRUE_SPEED_PEAK[kind][i_load], rel=0.10)
    assert m["peak_current_permille"] <= peak
    assert m["faults"] == []


class _TrueSpeeds(SpeedEstimator):
    """The plant's own speeds at the sample instant (for the reference figures only)."""

    def __init__(self, model: SeaModel) -> None:
        self._model = model

    def reset(self, at: tuple[float, float] | None = None) -> None:
        pass

    def update(
        self, q_rad: float, theta_rad: float, torque_nm: float, dt_s: float | None = None
    ) -> tuple[float, float]:
        s = self._model.state
        return s.dq_rad_s, s.dtheta_rad_s


def test_true_speed_reference_is_reproduced(monkeypatch: pytest.MonkeyPatch) -> None:
    """TRUE_SPEED_PEAK is a run, not a guess: RRC at the nominal load, ideal encoders."""
    models: list[SeaModel] = []
    make_model, make_controller = build.make_model, build.make_controller

    def model_of(cfg: Config) -> SeaModel:
        models.append(make_model(cfg))
        return models[-1]

    def controller_of(cfg: Config) -> Controller:
        c = make_controller(cfg)
        c.speeds = _TrueSpeeds(models[-1])
        return c

    monkeypatch.setattr(build, "make_model", model_of)
    monkeypatch.setattr(build, "make_controller", controller_of)
    ideal: dict[str, Any] = {
        "controller.kind": "rrc",
        "encoders.motor_increments_per_rev": 2**31 - 1,
        "encoders.link_increments_per_rev": 2**31 - 1,
    }
    m = simulate(config(**ideal)).metrics()
    assert m["peak_current_permille"] == pytest.approx(TRUE_SPEED_PEAK["rrc"][1], abs=0.1)
