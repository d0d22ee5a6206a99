"""The speed observer's design facts, computed independently of its own code path."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from sea_hil.config import parse_config
from sea_hil.control.design import Array
from sea_hil.control.estimators import (
    MAX_BANDWIDTH_RAD_S,
    DifferenceEstimator,
    EstimatorSpec,
    TrackingObserver,
    TwoMassObserver,
    abg_gains,
    current_noise,
    difference_impulse_response,
    link_bandwidth,
    make_estimator,
)
from sea_hil.errors import ConfigError

T = 1e-3
W_O = 150.0  # the default bandwidth, rad/s
J_M, J_A, K_F, G0, K_T = 0.294, 0.345, 125.478, 8.856, 0.094  # Table 1, K_t in N·m/‰
K_V = 4.0 * math.sqrt(K_F / J_A)
C = np.array([[1.0, 0.0, 0.0]])


def error_matrix(obs: TrackingObserver, dt: float | None = None) -> Array:
    """(I − L·C)·A: the estimation error's transition over one interval."""
    A, _, L = obs.matrices(dt)
    F: Array = (np.eye(3) - L @ C) @ A
    return F


@pytest.mark.parametrize("dt", [None, 0.3e-3, 1.7e-3, 20e-3])
def test_poles_are_the_designed_bandwidth(dt: float | None) -> None:
    obs = TrackingObserver(T, W_O)
    z = math.exp(-W_O * (dt or T))
    F = error_matrix(obs, dt)
    np.testing.assert_allclose(np.poly(F), np.poly([z, z, z]), rtol=1e-9, atol=1e-12)
    # a triple root is ill-conditioned: eigenvalues within ε^(1/3)-ish of z
    eig = np.linalg.eigvals(F)
    np.testing.assert_allclose(-np.log(np.abs(eig)) / (dt or T), W_O, rtol=1e-3)


def test_gains_are_the_ackermann_gains() -> None:
    """The closed form equals pole placement for the pair (A, C·A) by Ackermann's formula."""
    obs = TrackingObserver(T, W_O)
    A, _, L = obs.matrices()
    z = math.exp(-W_O * T)
    obsv = np.vstack([C @ A, C @ A @ A, C @ A @ A @ A])
    phi = np.linalg.matrix_power(A - z * np.eye(3), 3)
    ackermann = phi @ np.linalg.solve(obsv, np.array([[0.0], [0.0], [1.0]]))
    np.testing.assert_allclose(L, ackermann, rtol=1e-9)
    assert obs.matrices(T)[2].tolist() == L.tolist()  # dt = the period: the same gains
    assert abg_gains(W_O, T) == tuple(L[:, 0].tolist())


@pytest.mark.parametrize("accel", [0.0, 3.0])
def test_ramp_and_parabola_are_tracked_without_steady_state_error(accel: float) -> None:
    """Type 3: a ramp (and a constant acceleration the model does not know) give no error."""
    obs = TrackingObserver(T, W_O)
    obs.reset(0.2)
    v0 = 1.5
    for k in range(1, 400):
        t = k * T
        speed = obs.update(0.2 + v0 * t + 0.5 * accel * t * t, 0.0)
    assert speed == pytest.approx(v0 + accel * t, abs=1e-9)
    assert obs.p == pytest.approx(0.2 + v0 * t + 0.5 * accel * t * t, abs=1e-12)
    assert obs.a == pytest.approx(accel, abs=1e-6)


def test_jittered_intervals_track_a_ramp_exactly() -> None:
    rng = np.random.default_rng(3)
    obs = TrackingObserver(T, W_O)
    obs.reset(0.0)
    t = 0.0
    for _ in range(600):
        dt = T * float(rng.uniform(0.2, 3.0))
        t += dt
        speed = obs.update(-0.7 * t, 0.0, dt)
    assert speed == pytest.approx(-0.7, abs=1e-9)


def test_known_acceleration_gives_no_lag() -> None:
    """With the model's acceleration as input, the estimate follows a fast motion exactly."""
    obs = TrackingObserver(T, W_O)
    obs.reset(0.0)
    p = v = 0.0
    for k in range(50):
        u = 500.0 * math.sin(0.3 * k)  # held over the interval, as the observer assumes
        p, v = p + T * v + 0.5 * T * T * u, v + T * u
        assert obs.update(p, u) == pytest.approx(v, abs=1e-9)


def test_speed_noise_variance_matches_monte_carlo() -> None:
    """Var(v̂) for uniform quantisation noise (σ = q/√12): from the filter's matrices (a
    discrete Lyapunov equation), from its impulse response, and from a Monte-Carlo run."""
    obs = TrackingObserver(T, W_O)
    _, _, L = obs.matrices()
    F = error_matrix(obs)
    q = 2 * math.pi / 2**17
    sigma2 = q * q / 12
    P = scipy.linalg.solve_discrete_lyapunov(F, sigma2 * (L @ L.T))
    h = obs.speed_impulse_response()
    assert P[1, 1] == pytest.approx(sigma2 * float(np.sum(h * h)), rel=1e-6)
    rng = np.random.default_rng(7)
    noise = rng.uniform(-q / 2, q / 2, 200_000)
    obs.reset(0.0)
    speeds = np.array([obs.update(float(n), 0.0) for n in noise])[1000:]
    # 200k samples, correlation time ~ 3/(ω_o·T) = 20 samples: the variance is within ~2 %
    assert float(np.var(speeds)) == pytest.approx(P[1, 1], rel=0.05)


def test_default_bandwidth_follows_from_the_ripple_budget() -> None:
    """The worst-case current ripple from the motor encoder is within half of 25 ‰ at the
    default bandwidth, and the backward difference's bound covers its measured 114.5 ‰."""
    assert EstimatorSpec().bandwidth_rad_s == W_O

    def bound(h: Array) -> tuple[float, float]:
        return current_noise(h, T, J_M, K_T, K_V, 500.0, 2**17)

    pp, rms = bound(TrackingObserver(T, W_O).speed_impulse_response())
    assert pp == pytest.approx(9.5, abs=0.1) and pp <= 12.5
    assert rms == pytest.approx(1.04, abs=0.01)
    assert bound(TrackingObserver(T, 2 * W_O).speed_impulse_response())[0] > 25.0
    assert 114.5 < bound(difference_impulse_response(T))[0] == pytest.approx(149.6, abs=0.1)
    assert W_O > 5 * K_V / 4  # well above the reference model's ω = 19.1 rad/s


def test_two_mass_observer_at_rest_stays_at_rest() -> None:
    """Reset at rest with a heavier load than nominal: the holding torque keeps v̂ = 0."""
    est = TwoMassObserver(J_M, J_A, K_F, G0, T, W_O)
    q = math.pi / 2
    theta = q + 1.3 * G0 / K_F  # the spring holds 1.3 × the nominal gravity
    est.reset((q, theta))
    for _ in range(100):
        assert est.update(q, theta, K_F * (theta - q)) == (0.0, 0.0)
    link, motor = est.axes()
    assert link.accel_rad_s2 == pytest.approx(-0.3 * G0 / J_A)  # the load mismatch
    assert motor.accel_rad_s2 == 0.0


def test_cold_start_gives_zero_speed_and_difference_kind_is_the_old_estimator() -> None:
    est = make_estimator(EstimatorSpec(), T, J_M, J_A, K_F, G0)
    assert est.update(0.1, 0.2, 0.0) == (0.0, 0.0)
    diff = make_estimator(EstimatorSpec("difference", 0.0), T, J_M, J_A, K_F, G0)
    assert isinstance(diff, DifferenceEstimator) and diff.axes() is None
    diff.reset((0.0, 0.0))
    assert diff.update(1e-3, 2e-3, 0.0) == pytest.approx((1.0, 2.0))
    with pytest.raises(ValueError, match="bandwidth"):
        TrackingObserver(T, 0.0)


def test_config_section_and_the_replaced_key() -> None:
    cfg = parse_config("controller:\n  estimator: {kind: difference, bandwidth_rad_s: 0}\n")
    assert cfg.controller.estimator.kind == "difference"
    assert parse_config("").controller.estimator.bandwidth_rad_s == W_O
    with pytest.raises(ConfigError, match=r"velocity_cutoff_rad_s: replaced by controller\."
                       r"estimator \(.*kind: difference, bandwidth_rad_s: 300\)"):  # fmt: skip
        parse_config("controller:\n  velocity_cutoff_rad_s: 300\n", "x.yaml")
    with pytest.raises(ConfigError, match="bandwidth_rad_s: must be > 0 for kind 'observer'"):
        parse_config("controller:\n  estimator: {bandwidth_rad_s: 0}\n")
    with pytest.raises(ConfigError, match=r"bandwidth_rad_s: must be ≤ 5000"):
        parse_config("controller:\n  estimator: {bandwidth_rad_s: 6000}\n")


def test_link_axis_bandwidth_scales_with_the_encoders() -> None:
    """Same RMS speed noise on both axes: ‖h_v‖₂·2π/N equal at ω_l = ω_o·(N_l/N_m)^(2/3)."""
    w_link = link_bandwidth(W_O, 2**17, 2**19)
    assert w_link == pytest.approx(378.0, abs=0.1)

    def noise(w: float, n: int) -> float:
        h = TrackingObserver(T, w).speed_impulse_response()
        return float(np.sqrt(np.sum(h * h))) / n

    # ∝ ω^(3/2) holds for ω_o·T ≪ 1; at ω_o·T = 0.38 the discrete filter is 5 % quieter
    assert noise(w_link, 2**19) == pytest.approx(noise(W_O, 2**17), rel=0.1)
    assert link_bandwidth(W_O, 2**20, 2**19) == W_O  # never slower than the motor axis
    assert link_bandwidth(W_O, 2**17, 2**31 - 1) == MAX_BANDWIDTH_RAD_S
