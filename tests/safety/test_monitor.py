"""The collision monitor and the frozen-feedback check, cycle by cycle."""

from __future__ import annotations

import itertools
import math

import pytest

from sea_hil.safety.collision import (
    CollisionMonitor,
    CollisionParams,
    CollisionStatus,
    ContactState,
)
from sea_hil.safety.watchdog import TripReason, Watchdog, WatchdogLimits

J_A, K_F, G0 = 0.345, 125.478, 8.856


def monitor(**kw: object) -> CollisionMonitor:
    params: dict[str, object] = dict(
        period_s=1e-3, link_inertia_kg_m2=J_A, spring_nm_per_rad=K_F, gravity_torque_nm=G0,
        residual_gain_rad_s=1e6,  # no lag: the tests feed steady values
    )
    params.update(kw)
    return CollisionMonitor(CollisionParams(**params))  # type: ignore[arg-type]


def theta_of(q: float, tau: float, ratio: float = 1.0) -> float:
    """θ of a link at rest at q holding a load ρ·m0 and an external torque τ (N·m)."""
    return q + (ratio * G0 * math.sin(q) + tau) / K_F


def feed(m: CollisionMonitor, tau: float, q: float = 0.5, n: int = 1, q_d: float = 1.0,
         ratio: float = 1.0) -> CollisionStatus:
    """``n`` cycles at rest at q with the external link torque ``tau``."""
    st = None
    for _ in range(n):
        m.reference(q_d)
        st = m.update(q, theta_of(q, tau, ratio), 0.0, True)
    assert st is not None
    return st


@pytest.mark.parametrize("ratio", [0.25, 0.5, 2.0, 4.0])
def test_a_payload_in_the_range_is_learnt_not_a_contact(ratio: float) -> None:
    """A link moving slowly through q with a load ρ·m0: ρ̂ → ρ, never a contact. The prior
    ρ = 1 of weight ε keeps ρ̂ a fraction ε/(Σφ² + ε) ≈ 4 % of (1 − ρ) from ρ here."""
    m = monitor(residual_gain_rad_s=100.0)
    st = None
    for k in range(6000):  # a 0.25 Hz sine of ±60°, 6 s: the payload is seen at every q
        t = k * 1e-3
        w = 2 * math.pi * 0.25
        a = math.radians(60)
        q, dq, ddq = a * math.sin(w * t), a * w * math.cos(w * t), -a * w * w * math.sin(w * t)
        theta = q + ratio * (J_A * ddq + G0 * math.sin(q)) / K_F
        m.reference(q)
        st = m.update(q, theta, dq, True)
        assert st.state is ContactState.FREE, k
    assert st is not None and st.payload_kg == pytest.approx(1.5 * ratio, rel=0.15)


def test_a_contact_needs_the_excess_for_confirm_cycles() -> None:
    m = monitor()
    feed(m, 0.0, n=200)
    assert feed(m, 20.0, n=2).state is ContactState.FREE  # a two-sample glitch
    assert feed(m, 0.0, n=1).state is ContactState.FREE
    st = feed(m, 20.0, n=3)
    assert st.state is ContactState.CONTACT and st.contacts == 1 and m.freeze
    assert m.current_cap_permille == 300.0


def test_a_sudden_push_is_not_learnt_as_payload() -> None:
    """The payload estimate moves with τ_ρ = 2 s: a push of 10 N·m in one sample is τ̂."""
    m = monitor()
    feed(m, 0.0, n=500)
    before = m.payload_kg
    st = feed(m, 10.0, n=5)
    assert st.state is ContactState.CONTACT and st.torque_nm == pytest.approx(10.0, abs=0.2)
    assert m.payload_kg == pytest.approx(before, abs=1e-3)


def test_the_actual_sample_interval_is_used() -> None:
    """The residual's low-pass advances by dt: a late sample of 5 ms moves it as 5 would."""
    kw: dict[str, object] = {"residual_gain_rad_s": 100.0, "payload_time_constant_s": 1e12}
    a, b = monitor(**kw), monitor(**kw)
    feed(a, 0.0, n=100), feed(b, 0.0, n=100)
    sa = a.update(0.5, theta_of(0.5, 5.0), 0.0, True)
    sb = b.update(0.5, theta_of(0.5, 5.0), 0.0, True, dt_s=5e-3)
    assert sa.torque_nm == pytest.approx(5.0 * (1 - math.exp(-0.1)), rel=1e-9)
    assert sb.torque_nm == pytest.approx(5.0 * (1 - math.exp(-0.5)), rel=1e-9)


def test_the_clamp_is_one_sided_and_backs_off_at_most_max_retreat() -> None:
    m = monitor(retreat_speed_rad_s=1.0, max_retreat_rad=0.01)
    feed(m, 0.0, q=0.8, n=100, q_d=1.5)
    feed(m, 30.0, q=0.8, n=3, q_d=1.5)  # contact while moving up into it
    # the request into the contact is held at the clamp, which backs off while pushed
    outs = []
    for _ in range(50):
        outs.append(m.reference(1.5))
        m.update(0.8, theta_of(0.8, 30.0), 0.0, True)
    assert outs[0] == pytest.approx(0.8) and outs[-1] == pytest.approx(0.79, abs=1.1e-3)
    assert all(b <= a for a, b in itertools.pairwise(outs))
    # a request away from the contact passes untouched
    assert m.reference(0.2) == 0.2


def test_release_then_slow_approach_then_free() -> None:
    m = monitor(release_time_s=0.01, approach_speed_rad_s=10.0)  # 0.01 rad per cycle
    feed(m, 0.0, q=0.8, n=100, q_d=0.9)
    feed(m, 30.0, q=0.8, n=3, q_d=0.9)
    st = feed(m, 0.0, q=0.8, n=11, q_d=0.9)
    assert st.state is ContactState.RECOVER and not m.freeze
    refs = [m.reference(0.9)]
    for _ in range(20):
        m.update(0.8, theta_of(0.8, 0.0), 0.0, True)
        refs.append(m.reference(0.9))
    assert m.state is ContactState.FREE and refs[-1] == 0.9
    steps = [b - a for a, b in itertools.pairwise(refs) if b != a]
    assert max(steps) <= 0.01 + 1e-12  # the re-approach is rate limited


def test_non_finite_samples_change_nothing() -> None:
    m = monitor()
    feed(m, 3.0, n=5)
    before = m.update(0.5, theta_of(0.5, 3.0), 0.0, True)
    for bad in (math.nan, math.inf):
        st = m.update(bad, 0.6, 0.0, True)
        assert st.torque_nm == before.torque_nm and math.isfinite(st.torque_nm)
        st = m.update(0.5, 0.6, bad, True)
        assert math.isfinite(st.torque_nm)
    assert m.reference(math.nan) != m.reference(math.nan)  # NaN passes as NaN, no clamp
    assert m.state is ContactState.FREE


def limits(**kw: object) -> WatchdogLimits:
    base = dict(
        stale_feedback_cycles=3, overrun_streak_cycles=20, max_deflection_rad=1.0,
        link_min_rad=-4.0, link_max_rad=4.0, max_link_speed_rad_s=100.0,
    )
    base.update(kw)
    return WatchdogLimits(**base)  # type: ignore[arg-type]


def test_a_frozen_link_encoder_latches_once_the_motor_has_moved() -> None:
    wd = Watchdog(limits())
    for k in range(100):
        trip = wd.check(k, True, False, 0.25, 0.25 + k * 0.002, 0.0)  # θ: 0.11°/cycle
        if trip is not None:
            break
    assert trip is not None and trip.reason is TripReason.FEEDBACK_FROZEN
    assert "link encoder" in trip.detail and k == 27  # 3° of motor travel


def test_frozen_check_ignores_rest_and_stale_cycles() -> None:
    wd = Watchdog(limits())
    for k in range(200):  # both at rest: identical positions are no fault
        assert wd.check(k, True, False, 0.25, 0.3, 0.0) is None
    wd = Watchdog(limits())
    for k in range(200):  # held (stale) samples are identical by construction
        wd._stale = 0
        assert wd.check(k, False, False, 0.25, 0.3 + 0.001 * k, 0.0) is None
