"""The plant model against physics: equilibria, natural frequencies, step-size convergence."""

from __future__ import annotations

import math

import pytest

from sea_hil.model.encoder import quantise, to_increments
from sea_hil.model.sea import SeaModel, SeaParams, SeaState


def free(params: SeaParams) -> SeaParams:
    return SeaParams(
        **{
            **params.__dict__,
            "viscous_friction_nm_s_per_rad": 0.0,
            "nominal_gravity_torque_nm": 0.0,
        }
    )


def test_static_state_is_an_equilibrium_with_true_gravity() -> None:
    p = SeaParams(load_kg=2.25)
    m = SeaModel(p, 1e-3)
    s0 = m.static_state(math.pi / 2)
    m.reset(s0)
    assert m.spring_torque_nm() == pytest.approx(8.856 * 2.25 / 1.5)
    for _ in range(200):
        s = m.step(s0.current_permille)
    assert s.q_rad == pytest.approx(math.pi / 2, abs=1e-9)
    assert s.dq_rad_s == pytest.approx(0.0, abs=1e-9)


def test_two_mass_oscillation_frequency() -> None:
    """Without friction and gravity the antiresonance-free mode is ω² = K_f(1/J_a + 1/J_m)."""
    p = free(SeaParams())
    m = SeaModel(p, 1e-4, substeps=4)
    m.reset(SeaState(theta_rad=0.01))
    qs = []
    for _ in range(20000):  # 2 s
        qs.append(m.step(0.0).q_rad - m.state.theta_rad)
    crossings = [i for i in range(1, len(qs)) if qs[i - 1] < 0 <= qs[i]]
    period_s = (crossings[-1] - crossings[0]) / (len(crossings) - 1) * 1e-4
    expected = 2 * math.pi / math.sqrt(125.478 * (1 / 0.345 + 1 / 0.294))
    assert period_s == pytest.approx(expected, rel=2e-3)


def test_load_scales_inertia_and_gravity() -> None:
    p = SeaParams(load_kg=0.75)
    assert p.link_inertia_kg_m2 == pytest.approx(0.345 / 2)
    assert p.gravity_torque_nm == pytest.approx(8.856 / 2)


def test_current_loop_is_first_order() -> None:
    p = SeaParams(current_loop_bandwidth_rad_s=1000.0)
    m = SeaModel(p, 1e-3, substeps=10)
    m.reset(SeaState())
    s = m.step(100.0)  # 1 ms = one time constant
    assert s.current_permille == pytest.approx(100 * (1 - math.exp(-1)), rel=1e-5)


def test_wall_pushes_only_when_penetrated() -> None:
    p = SeaParams(
        wall_position_rad=math.radians(45),
        wall_stiffness_nm_per_rad=1000.0,
        wall_damping_nm_s_per_rad=2.0,
    )
    m = SeaModel(p, 1e-3)
    m.reset(SeaState())
    assert m.contact_torque_nm(math.radians(44), 1.0) == 0.0
    assert m.contact_torque_nm(math.radians(46), 0.0) == pytest.approx(1000 * math.radians(1))
    # leaving the wall fast: the damper may not pull the link
    assert m.contact_torque_nm(math.radians(45.01), -50.0) == 0.0


def _open_loop(substeps: int, wall: bool) -> list[SeaState]:
    """A current profile that swings the loaded link (into a stiff wall) and back."""
    p = SeaParams(
        load_kg=2.25,
        coulomb_friction_nm=0.5,
        wall_position_rad=math.radians(40) if wall else None,
        wall_stiffness_nm_per_rad=5000.0,
        wall_damping_nm_s_per_rad=5.0,
    )
    m = SeaModel(p, 1e-3, substeps=substeps)
    m.reset(SeaState())
    return [m.step(800.0 if k < 400 else -300.0) for k in range(1000)]


def _max_diff(a: list[SeaState], b: list[SeaState]) -> float:
    return max(
        abs(x.q_rad - y.q_rad) + abs(x.theta_rad - y.theta_rad) for x, y in zip(a, b, strict=True)
    )


def test_two_integration_step_sizes_agree() -> None:
    # smooth dynamics (gravity, viscous and smoothed Coulomb friction): RK4 is converged
    assert _max_diff(_open_loop(10, False), _open_loop(40, False)) < 1e-6  # rad
    # the wall's kink costs RK4 its order, still well below an encoder count of 0.01°
    hit = _open_loop(10, True)
    assert any(s.q_rad > math.radians(40) for s in hit)
    assert _max_diff(hit, _open_loop(40, True)) < math.radians(0.03)


def test_encoder_quantisation() -> None:
    n = 2**17
    assert to_increments(2 * math.pi, n) == n
    assert abs(quantise(0.123456, n) - 0.123456) <= math.pi / n
