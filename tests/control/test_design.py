"""The paper's design facts, checked against the math (not against our own outputs)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sea_hil.control import design

J_A, K_F = 0.345, 125.478  # Table 1
OMEGA = math.sqrt(K_F / J_A)


def test_omega_is_computed_not_the_printed_value() -> None:
    g = design.RrcGains.from_plant(J_A, K_F)
    assert g.omega_rad_s == pytest.approx(19.071, abs=5e-4)  # Table 1 prints 19.068
    assert g.K_p == pytest.approx(K_F / J_A)
    assert g.K_r == pytest.approx(4 / J_A)
    assert g.K_v == pytest.approx(4 * OMEGA)


def test_A_m_is_the_printed_matrix_and_has_quadruple_pole_at_minus_omega() -> None:
    A_m, B_m, B_um = design.closed_loop(J_A, K_F)
    g = design.RrcGains.from_plant(J_A, K_F)
    printed = np.array(  # eq. (10)
        [
            [0, 1, 0, 0],
            [-K_F / J_A, 0, K_F / J_A, 0],
            [0, 0, 0, 1],
            [g.K_r * K_F, 0, -g.K_r * K_F - g.K_p, -g.K_v],
        ]
    )
    np.testing.assert_allclose(A_m, printed, rtol=1e-12)
    # characteristic polynomial (s + ω)⁴ = s⁴ + 4ωs³ + 6ω²s² + 4ω³s + ω⁴
    expected = [1, 4 * OMEGA, 6 * OMEGA**2, 4 * OMEGA**3, OMEGA**4]
    np.testing.assert_allclose(np.poly(A_m), expected, rtol=1e-9)
    # a quadruple root is ill-conditioned: eigenvalues within ε^(1/4)-ish of −ω
    np.testing.assert_allclose(np.linalg.eigvals(A_m).real, -OMEGA, rtol=1e-3)
    assert B_m[:, 0].tolist() == [0, 0, 0, 1]
    assert np.linalg.matrix_rank(np.hstack([B_m, B_um])) == 4


def test_reference_gain_equals_omega_squared() -> None:
    A_m, B_m, _ = design.closed_loop(J_A, K_F)
    assert design.reference_gain(A_m, B_m) == pytest.approx(OMEGA**2, rel=1e-9)


@pytest.mark.parametrize("T", [0.005, 0.01, 0.02])
def test_lowpass_stable_iff_Ka_below_8_over_9T(T: float) -> None:
    bound = 8 / (9 * T)
    for K_a, stable in ((0.98 * bound, True), (1.02 * bound, False)):
        roots = np.roots(design.lowpass_denominator(T, K_a))
        assert bool(np.max(roots.real) < 0) is stable
        assert design.lowpass_is_stable(T, K_a) is stable


def test_lowpass_mean_delay_is_one_over_Ka() -> None:
    # mean delay of a unity-DC-gain filter = −C'(0); for C = K_a/(s(Ts+1)³+K_a) it is 1/K_a
    T, K_a = 0.01, 10.0
    den = design.lowpass_denominator(T, K_a)

    def C(s: float) -> float:
        return K_a / float(np.polyval(den, s))

    h = 1e-6  # central difference for C'(0)
    assert C(0.0) == pytest.approx(1.0, rel=1e-12)
    assert -(C(h) - C(-h)) / (2 * h) == pytest.approx(1 / K_a, rel=1e-6)


def test_unmatched_path_for_link_disturbance_is_the_papers_polynomial() -> None:
    # σ22 enters q̈; H_m⁻¹H_um,2 = (s² + 4ωs + 5ω²)/ω² (the Δ term of eq. 6, over ω²)
    A_m, B_m, B_um = design.closed_loop(J_A, K_F)
    rows = design.unmatched_numerators(A_m, B_m, B_um)
    np.testing.assert_allclose(rows[1], [0, 1 / OMEGA**2, 4 / OMEGA, 5], rtol=1e-9, atol=1e-12)


def test_adaptive_filter_has_unit_dc_gain_and_the_lowpass_poles() -> None:
    A_m, B_m, B_um = design.closed_loop(J_A, K_F)
    A_c, B_c, C_c = design.adaptive_filter(A_m, B_m, B_um, 0.01, 10.0)
    dc = -(C_c @ np.linalg.solve(A_c, B_c))[0]
    assert dc[0] == pytest.approx(1.0, rel=1e-9)  # C(0) = 1
    assert dc[2] == pytest.approx(5.0, rel=1e-9)  # C(0)·H_m⁻¹H_um,2(0) = 5ω²/ω²
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(A_c)),
        np.sort_complex(np.roots(design.lowpass_denominator(0.01, 10.0))),
        rtol=1e-9,
    )


def test_zoh_matches_the_exponential_series() -> None:
    A_m, B_m, _ = design.closed_loop(J_A, K_F)
    Ad, Bd = design.zoh(A_m, B_m, 1e-3)
    eye = np.eye(4)
    series, term = eye.copy(), eye.copy()
    for n in range(1, 40):  # Taylor series of e^{AT}
        term = term @ A_m * 1e-3 / n
        series = series + term
    np.testing.assert_allclose(Ad, series, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(Bd, np.linalg.solve(A_m, Ad - eye) @ B_m, rtol=1e-9, atol=1e-15)


def test_piecewise_constant_law_identifies_a_constant_disturbance() -> None:
    """With x̃ fed back each sample, d̂ settles to e^{A_m T}·d and x̃ to −Φ·d (eq. 14)."""
    T = 1e-3
    A_m, _, _ = design.closed_loop(J_A, K_F)
    Ad, Phi = design.zoh(A_m, np.eye(4), T)
    M = design.adaptation_matrix(A_m, T)
    d = np.array([0.1, -25.0, 0.3, 4.0])
    x = np.zeros(4)
    x_hat = np.zeros(4)
    for _ in range(50):
        d_hat = M @ (x_hat - x)
        x = Ad @ x + Phi @ d
        x_hat = Ad @ x_hat + Phi @ d_hat
    np.testing.assert_allclose(M @ (x_hat - x), Ad @ d, rtol=1e-9)
