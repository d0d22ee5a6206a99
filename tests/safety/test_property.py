"""Property: whatever the observations (NaN, ±inf, huge values, stale samples, faults), the
safety layer's output is finite and within its limits, cycle after cycle."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

from helpers import config
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sea_hil import build
from sea_hil.config import Config
from sea_hil.safety.collision import ContactState
from sea_hil.safety.guard import Health
from sea_hil.signals import Estimates, Observation, TorqueRequest

NAN, INF = math.nan, math.inf
nasty = st.sampled_from([NAN, INF, -INF, 1e306, -1e306, 1e12, -1e12, 0.0, -0.0, 5e-324])
plain = st.floats(min_value=-10.0, max_value=10.0, allow_nan=False)
value = st.one_of(plain, plain, plain, nasty)  # mostly ordinary, often hostile


@dataclass(frozen=True)
class Step:
    q: float
    theta: float
    q_d: float
    torque: float
    dq: float
    dtheta: float
    sigma22: float
    dob: float
    fresh: bool
    health: Health


healthy = st.just(Health())
healths = st.one_of(
    healthy, healthy, healthy, healthy, healthy, healthy, healthy, healthy, healthy,
    st.builds(
        Health,
        fresh=st.booleans(),
        overrun=st.booleans(),
        drive_fault=st.one_of(st.none(), st.just("continuous over current")),
        drive_heartbeat_lost=st.booleans(),
        encoder_heartbeat_lost=st.booleans(),
        bus_error=st.one_of(st.none(), st.just("receive failed")),
    ),
)


def rare(x: st.SearchStrategy[float]) -> st.SearchStrategy[float]:
    """Mostly ``x``, sometimes hostile."""
    return st.one_of(x, x, x, x, x, x, x, x, x, nasty)


@st.composite
def steps(draw: st.DrawFn) -> Step:
    """Anything at all, positions included: the watchdog latches early and must hold."""
    return Step(
        q=draw(rare(plain)), theta=draw(rare(plain)), q_d=draw(rare(plain)),
        torque=draw(rare(st.floats(-500.0, 500.0))), dq=draw(value), dtheta=draw(value),
        sigma22=draw(rare(st.floats(-600.0, 600.0))), dob=draw(value),
        fresh=draw(st.booleans()), health=draw(healths),
    )


@st.composite
def walks(draw: st.DrawFn) -> list[Step]:
    """Plausible positions (a slow random walk, so the watchdog stays quiet and the
    collision monitor is exercised) under hostile estimates, commands and stale flags."""
    n = draw(st.integers(1, 80))
    q, deflection = draw(st.floats(-0.5, 2.0)), draw(st.floats(-0.2, 0.2))
    out = []
    for _ in range(n):
        q += draw(st.floats(-5e-4, 5e-4))
        deflection = max(-0.4, min(0.4, deflection + draw(st.floats(-5e-3, 5e-3))))
        out.append(Step(
            q=q, theta=q + deflection, q_d=draw(rare(st.floats(-1.0, 2.5))),
            torque=draw(rare(st.floats(-500.0, 500.0))), dq=draw(rare(st.floats(-5.0, 5.0))),
            dtheta=draw(rare(st.floats(-5.0, 5.0))),
            sigma22=draw(rare(st.floats(-600.0, 600.0))), dob=draw(rare(st.floats(-50, 50))),
            fresh=draw(st.sampled_from([True] * 9 + [False])), health=Health(),
        ))
    return out


@cache
def _config(kind: str, reaction: str, release_s: float) -> Config:
    return config(**{"controller.kind": kind, "collision.reaction": reaction,
                     "collision.release_time_s": release_s})


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=st.sampled_from(["rrc", "l1rrc", "l1rrc-gc"]),
    reaction=st.sampled_from(["comply", "stop"]),
    release_s=st.sampled_from([1.0, 0.005]),  # short: the recover state is reached too
    seq=st.one_of(st.lists(steps(), min_size=1, max_size=60), walks()),
)
def test_guard_output_is_finite_and_within_its_limits(
    kind: str, reaction: str, release_s: float, seq: list[Step]
) -> None:
    cfg = _config(kind, reaction, release_s)
    guard = build.make_guard(cfg)
    kt = cfg.plant.torque_constant_nm_per_permille
    limit = cfg.safety.current_limit_permille
    cap = cfg.collision.contact_current_permille
    latched = False
    for k, s in enumerate(seq):
        q_d = guard.reference(s.q_d)
        if math.isfinite(s.q_d):
            assert math.isfinite(q_d)
        obs = Observation(k * 1_000_000, s.q, s.theta, q_d, 0.0, 0.0, s.fresh)
        est = Estimates(s.dq, s.dtheta, s.dob, NAN, (NAN, s.sigma22, NAN), (NAN,) * 4, 0.0, 0.0)
        safe = guard.apply(TorqueRequest(s.torque), obs, s.health, est)
        i = safe.current_permille
        assert math.isfinite(i) and math.isfinite(safe.torque_nm)
        assert abs(i) <= limit and abs(i) <= safe.status.limiter.limit_permille
        assert safe.torque_nm == i * kt
        latched = latched or safe.quick_stop
        if latched:  # a fault latches: zero current from then on
            assert safe.quick_stop and i == 0.0 and safe.status.reason is not None
        c = safe.status.collision
        if c is not None:
            assert math.isfinite(c.torque_nm) and math.isfinite(c.excess_nm)
            if c.state is ContactState.CONTACT and reaction == "comply":
                assert abs(i) <= cap


@settings(max_examples=100, deadline=None)
@given(requests=st.lists(st.one_of(value, nasty), min_size=1, max_size=100),
       caps=st.lists(st.one_of(st.none(), value), min_size=1, max_size=100))
def test_limiter_output_is_finite_and_within_the_cap(
    requests: list[float], caps: list[float | None]
) -> None:
    lim = build.make_guard(_config("l1rrc", "comply", 1.0)).limiter
    for k, req in enumerate(requests):
        cap = caps[k % len(caps)]
        out = lim.apply(req, cap_permille=cap)
        assert math.isfinite(out.permille)
        assert abs(out.permille) <= out.limit_permille <= lim.limit_permille
        if cap is not None:
            assert abs(out.permille) <= max(0.0, cap) if math.isfinite(cap) else out.permille == 0
