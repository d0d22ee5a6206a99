"""The collision monitor and the frozen-feedback check, cycle by cycle."""

from __future__ import annotations

import itertools
import math

import pytest

from sea_hil.safety.collision import CollisionMonitor, CollisionParams, ContactState, Detector
from sea_hil.safety.watchdog import TripReason, Watchdog, WatchdogLimits

J_A, K_F, G0 = 0.345, 125.478, 8.856


def monitor(**kw: object) -> CollisionMonitor:
    params = dict(
        period_s=1e-3, motor_inertia_kg_m2=0.294, link_inertia_kg_m2=J_A,
        spring_nm_per_rad=K_F, gravity_torque_nm=G0, sigma_includes_gravity=False,
        filter_rad_s=1e6,  # no lag: the tests feed steady values
    )
    params.update(kw)
    return CollisionMonitor(CollisionParams(**params))  # type: ignore[arg-type]


def feed(m: CollisionMonitor, tau: float, spring_nm: float = 0.0, q: float = 0.5,
         n: int = 1, q_d: float = 1.0):  # type: ignore[no-untyped-def]
    """``n`` cycles in which the link torque is ``tau`` and the net spring torque ``S``."""
    theta = q + (spring_nm + G0 * math.sin(q)) / K_F
    st = None
    for _ in range(n):
        m.reference(q_d)
        st = m.update(q, theta, 0.0, -tau / J_A, True)
    assert st is not None
    return st


@pytest.mark.parametrize("ratio", [0.5, 0.75, 1.25, 1.5])
def test_a_load_mismatch_within_the_range_is_never_a_contact(ratio: float) -> None:
    """Free motion with a true load ρ·m0 reads τ̂ = S·(1 − 1/ρ): inside the band."""
    for s in (-60.0, -20.0, 0.0, 20.0, 60.0):
        m = monitor(filter_rad_s=1e6)
        st = feed(m, s * (1 - 1 / ratio), spring_nm=s, n=10)
        assert st.state is ContactState.FREE and st.excess_nm == pytest.approx(0.0, abs=1e-9)


def test_a_contact_needs_the_excess_for_confirm_cycles() -> None:
    m = monitor()
    assert feed(m, 20.0, n=2).state is ContactState.FREE  # a two-sample glitch
    assert feed(m, 0.0, n=1).state is ContactState.FREE
    st = feed(m, 20.0, n=3)
    assert st.state is ContactState.CONTACT and st.contacts == 1 and st.compliant
    assert m.current_cap_permille == 300.0


def test_a_static_push_is_detected_at_threshold_over_one_minus_the_heavy_margin() -> None:
    """On a wall S = τ̂; the heavy-load margin is S·(1 − 1/1.5) = S/3: 22.5 N·m."""
    assert feed(monitor(), 22.0, spring_nm=22.0, n=10).state is ContactState.FREE
    assert feed(monitor(), 23.0, spring_nm=23.0, n=10).state is ContactState.CONTACT


def test_the_clamp_is_one_sided_and_backs_off_at_most_max_retreat() -> None:
    m = monitor(retreat_speed_rad_s=1.0, max_retreat_rad=0.01)
    feed(m, 30.0, q=0.8, n=3, q_d=1.5)  # contact while moving up into it
    # the request into the contact is held at the clamp, which backs off while pushed
    outs = []
    for _ in range(50):
        outs.append(m.reference(1.5))
        m.update(0.8, 0.8 + 30.0 / K_F, 0.0, -30.0 / J_A, True)
    assert outs[0] == pytest.approx(0.8) and outs[-1] == pytest.approx(0.79, abs=1.1e-3)
    assert all(b <= a for a, b in itertools.pairwise(outs))
    # a request away from the contact passes untouched
    assert m.reference(0.2) == 0.2


def test_release_then_slow_approach_then_free() -> None:
    m = monitor(release_time_s=0.01, approach_speed_rad_s=10.0)  # 0.01 rad per cycle
    feed(m, 30.0, q=0.8, n=3, q_d=0.9)
    st = feed(m, 0.0, q=0.8, n=10, q_d=0.9)
    assert st.state is ContactState.RECOVER and st.event is not None
    refs = [m.reference(0.9)]
    for _ in range(20):
        m.update(0.8, 0.8 + G0 * math.sin(0.8) / K_F, 0.0, 0.0, True)
        refs.append(m.reference(0.9))
    assert m.state is ContactState.FREE and refs[-1] == 0.9
    steps = [b - a for a, b in itertools.pairwise(refs) if b != a]
    assert max(steps) <= 0.01 + 1e-12  # the re-approach is rate limited


def test_non_finite_samples_change_nothing() -> None:
    m = monitor()
    feed(m, 10.0, n=5)
    before = m.update(0.5, 0.6, 0.0, -10.0 / J_A, True)
    for bad in (math.nan, math.inf):
        st = m.update(bad, 0.6, 0.0, 0.0, True)
        assert st.torque_nm == before.torque_nm and math.isfinite(st.torque_nm)
        st = m.update(0.5, 0.6, 0.0, bad, True)
        assert math.isfinite(st.torque_nm)
    assert m.reference(math.nan) != m.reference(math.nan)  # NaN passes as NaN, no clamp
    assert m.state is ContactState.FREE


def test_the_residual_reads_an_external_torque_through_its_first_order_lag() -> None:
    m = monitor(detector=Detector.RESIDUAL, residual_gain_rad_s=100.0)
    q, theta = 0.5, 0.5 + (G0 * math.sin(0.5) + 10.0) / K_F  # spring holds G + 10 N·m
    for _ in range(100):  # at rest: the 10 N·m go into something outside
        st = m.update(q, theta, 0.0, math.nan, True)
    assert st.torque_nm == pytest.approx(10.0, rel=1e-3)
    assert st.detector is Detector.RESIDUAL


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
