"""Closed-loop behaviour of RRC and L1-RRC against the paper's claims and the physics."""

from __future__ import annotations

import math
import time
from functools import cache
from typing import Any

import numpy as np
import pytest
from helpers import Trace, config, traced_sim

from sea_hil.sim import simulate

K_F, J_A, G0, M0 = 125.478, 0.345, 8.856, 1.5
OMEGA = math.sqrt(K_F / J_A)
TARGET = math.pi / 2


@cache
def run(kind: str, load_kg: float = 1.5, **extra: Any) -> Trace:
    return traced_sim(config(**{"controller.kind": kind, "plant.load_kg": load_kg}, **extra))


def test_rrc_step_follows_omega4_over_s_plus_omega_4() -> None:
    """Horizontal axis (no gravity), nominal load: q = ω⁴/(s+ω)⁴·q_d within 1 % of the step."""
    res = traced_sim(config(**{"controller.kind": "rrc", "plant.gravity_torque_nm": 0.0}))
    t = np.array([r.t_ns for r in res.records]) * 1e-9
    q = np.array([r.q_rad for r in res.records])
    wt = OMEGA * t
    ideal = TARGET * (1 - np.exp(-wt) * (1 + wt + wt**2 / 2 + wt**3 / 6))
    assert np.max(np.abs(q - ideal)) < 0.01 * TARGET
    assert res.metrics()["overshoot_pct"] < 0.1  # no conjugate poles: no overshoot


def _rrc_static_error_deg(load_kg: float) -> float:
    """Solve q − q_d = 5(G_nominal − G_true)·sin q / K_f for q (fixed point)."""
    dG = G0 - G0 * load_kg / M0
    q = TARGET
    for _ in range(50):
        q = TARGET + 5 * dG * math.sin(q) / K_F
    return math.degrees(q - TARGET)


@pytest.mark.parametrize("load_kg", [0.75, 2.25])
def test_rrc_static_error_follows_the_formula(load_kg: float) -> None:
    m = run("rrc", load_kg).metrics()
    expected = _rrc_static_error_deg(load_kg)
    assert abs(expected) > 9  # the mismatch matters: about 10°
    assert m["static_error_deg"] == pytest.approx(expected, abs=0.2)


@pytest.mark.parametrize("kind", ["l1rrc", "l1rrc-gc"])
@pytest.mark.parametrize("load_kg", [0.75, 1.5, 2.25])
def test_l1rrc_removes_static_error_without_overshoot(kind: str, load_kg: float) -> None:
    m = run(kind, load_kg).metrics()
    assert abs(m["static_error_deg"]) < 0.05
    assert m["overshoot_pct"] < 2.0
    assert m["faults"] == []


@pytest.mark.parametrize("T", [0.005, 0.02])
def test_l1rrc_other_filter_constants_are_stable_and_accurate(T: float) -> None:
    m = run("l1rrc", 1.5, **{"controller.l1.filter_T_s": T}).metrics()
    assert abs(m["static_error_deg"]) < 0.05
    assert m["overshoot_pct"] < 2.0


@pytest.mark.parametrize("load_kg", [0.75, 1.5, 2.25])
def test_l1rrc_is_slower_by_the_filter_delay_and_has_no_current_spike(load_kg: float) -> None:
    rrc, l1 = run("rrc", load_kg).metrics(), run("l1rrc", load_kg).metrics()
    assert 0.05 <= l1["t50_s"] - rrc["t50_s"] <= 0.2
    assert l1["peak_current_permille"] < rrc["peak_current_permille"]
    assert l1["peak_current_permille"] < 0.5 * rrc["peak_current_permille"]


def test_sigma22_estimates_the_true_gravity_acceleration() -> None:
    """Without gravity compensation σ̂22 learns −G_true(q)/J_a (the link-side disturbance)."""
    res = run("l1rrc", 2.25)
    tail = res.records[-200:]
    sigma22 = np.mean([r.estimates.sigma2[1] for r in tail])
    q = np.mean([r.q_rad for r in tail])
    expected = -G0 * 2.25 / M0 * math.sin(q) / J_A
    assert sigma22 == pytest.approx(expected, rel=0.02)


def test_rrc_spike_matches_the_initial_control_law() -> None:
    """The first command of RRC is J_m·K_p·(q_d − q) (the spike the paper shows), in ‰."""
    res = run("rrc", 1.5)
    expected_permille = 0.294 * (K_F / J_A) * TARGET / 0.094
    assert res.records[0].torque_request_nm / 0.094 == pytest.approx(expected_permille, rel=1e-6)


def test_runs_are_deterministic_and_never_read_the_clock(monkeypatch: pytest.MonkeyPatch) -> None:
    def forbidden(*_: object) -> float:
        raise AssertionError("the wall clock was read")

    cfg = config(
        **{"controller.kind": "l1rrc-gc", "plant.load_kg": 2.25, "scenario.duration_s": 1.0}
    )
    for name in ("time", "monotonic", "perf_counter", "time_ns", "monotonic_ns", "perf_counter_ns"):
        monkeypatch.setattr(time, name, forbidden)
    a = simulate(cfg)
    b = simulate(cfg)
    monkeypatch.undo()
    assert a.digest is not None and a.digest == b.digest
    assert a.metrics() == b.metrics()


def test_current_limit_is_respected_on_every_cycle() -> None:
    res = traced_sim(
        config(
            **{
                "controller.kind": "rrc",
                "safety.current_limit_permille": 800.0,
                "safety.i2t_derated_permille": 800.0,
            }
        )
    )
    currents = [abs(r.safe.current_permille) for r in res.records]
    assert max(currents) <= 800.0
    assert max(currents) == pytest.approx(800.0)  # the RRC spike was clamped
    assert any(r.safe.status.limiter.clamped for r in res.records)
