"""The safe first motion's planner (sea_hil/approach.py) and the controllers' reset(at=)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sea_hil import build
from sea_hil.approach import Phase, first_motion, hold_bound_rad, plan
from sea_hil.config import Config, override
from sea_hil.errors import ConfigError
from sea_hil.signals import Observation

T = 1e-3
REL = 1e-6  # float rounding of the differenced samples


def sampled(f: object, duration_s: float) -> np.ndarray:
    return np.array([f(k * T) for k in range(round(duration_s / T) + 3)])  # type: ignore[operator]


@pytest.mark.parametrize(
    ("start", "end", "speed", "accel"),
    [(40.0, 0.0, 30.0, 60.0), (0.0, 3.0, 30.0, 60.0), (-20.0, 90.0, 90.0, 500.0), (5, 5.2, 1, 1)],
)
def test_profile_respects_its_limits_and_ends_at_rest(
    start: float, end: float, speed: float, accel: float
) -> None:
    p = plan(math.radians(start), math.radians(end), math.radians(speed), math.radians(accel))
    q = sampled(p, p.duration_s)
    v = np.diff(q) / T
    a = np.diff(v) / T
    assert np.abs(v).max() <= math.radians(speed) * (1 + REL)
    assert np.abs(a).max() <= math.radians(accel) * (1 + REL)
    assert q[0] == math.radians(start) and q[-1] == math.radians(end)
    assert np.all(np.diff(q) * math.copysign(1, end - start) >= 0)  # monotonic
    # the fastest such move: a triangle when it is short, else a trapezoid at full speed
    d = math.radians(abs(end - start))
    v_max, a_max = math.radians(speed), math.radians(accel)
    best = 2 * math.sqrt(d / a_max) if d * a_max < v_max**2 else d / v_max + v_max / a_max
    assert p.duration_s == pytest.approx(best)


def test_first_motion_phases_and_tolerance() -> None:
    r = math.radians
    assert first_motion(r(0.3), 0.0, r(0.5), r(30), r(60), 0.5) is None
    m = first_motion(r(40), 0.0, r(0.5), r(30), r(60), 0.5)
    assert m is not None
    d = m.profile.duration_s
    assert [m.phase(t) for t in (0.0, 0.49, 0.5, 0.5 + d - 1e-3, 0.5 + d, m.approach_s)] == [
        Phase.HOLD, Phase.HOLD, Phase.APPROACH, Phase.APPROACH, Phase.SETTLE, Phase.SCENARIO
    ]
    assert m.reference(0.2) == r(40) and m.reference(m.approach_s) == 0.0
    assert m.approach_s == pytest.approx(1.0 + d)


def test_plan_rejects_zero_limits() -> None:
    with pytest.raises(ValueError):
        plan(0.0, 1.0, 0.0, 1.0)


def test_config_start_measured_and_soft_limits() -> None:
    cfg = override(Config(), "t", **{"scenario.start_deg": "measured"})
    assert cfg.scenario.start_deg == "measured"
    with pytest.raises(ConfigError, match=r"scenario\.start_deg: expected number or 'measured'"):
        override(Config(), "t", **{"scenario.start_deg": "here"})
    with pytest.raises(ConfigError, match="reference_margin_deg"):
        override(Config(), "t", **{"safety.reference_margin_deg": 90.0,
                                   "safety.link_min_deg": -10.0, "safety.link_max_deg": 10.0})
    s = Config().safety
    assert (s.link_min_deg, s.link_max_deg) == (-135.0, 135.0)
    assert build.reference_limits_rad(Config()) == (math.radians(-130), math.radians(130))


def hold_bound(cfg: Config, q0_rad: float) -> float:
    p = cfg.plant
    return hold_bound_rad(p.gravity_torque_nm, p.spring_stiffness_nm_per_rad, q0_rad)


@pytest.mark.parametrize("kind", ["rrc", "l1rrc", "l1rrc-gc"])
def test_reset_at_a_measured_position_holds_the_link(kind: str) -> None:
    """On the model (no CAN): reset(at=(q, θ)) at rest at 40° and q_d = 40° held: the command
    is the holding torque from the first sample and the link stays put."""
    cfg = override(Config(), "t", **{"controller.kind": kind, "plant.initial_position_deg": 40.0})
    model, ctrl = build.make_model(cfg), build.make_controller(cfg)
    q0 = model.state.q_rad
    ctrl.reset(at=(q0, model.state.theta_rad))
    last, worst = 0.0, 0.0
    for k in range(1000):
        s = model.state
        last = ctrl.step(Observation(k * 1_000_000, s.q_rad, s.theta_rad, q0,
                                     s.current_permille, last, True)).torque_nm  # fmt: skip
        if k == 0:  # the holding torque at once: the spring's, G(q0)
            assert last == pytest.approx(cfg.plant.gravity_torque_nm * math.sin(q0), rel=1e-3)
        model.step(last / cfg.plant.torque_constant_nm_per_permille)
        worst = max(worst, abs(model.state.q_rad - q0))
    assert worst < hold_bound(cfg, q0)


def test_reset_at_zero_is_the_cold_start() -> None:
    """At rest at 0° (no gravity torque) reset(at=) equals power-up for every law."""
    for kind in ("rrc", "l1rrc", "l1rrc-gc"):
        cfg = override(Config(), "t", **{"controller.kind": kind})
        a, b = build.make_controller(cfg), build.make_controller(cfg)
        b.reset(at=(0.0, 0.0))
        for k in range(5):
            obs = Observation(k * 1_000_000, 0.001 * k, 0.002 * k, 0.5, 0.0, 0.1 * k, True)
            assert a.step(obs).torque_nm == pytest.approx(b.step(obs).torque_nm, abs=1e-9)
