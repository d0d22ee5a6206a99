"""Speed estimation from quantised encoders, and the motor-side disturbance observer.

Every law reads its speeds from one :class:`SpeedEstimator` built by :func:`make_estimator`
(``controller.estimator`` in the configuration): RRC, L1-RRC and, through the controller's
estimates, the collision monitor.

``observer`` (the default): :class:`TwoMassObserver`, one :class:`TrackingObserver` per axis,
each driven by the acceleration the nominal two-mass model predicts from known torques:

    motor:  J_m·θ̈ = τ_m − K_f(θ − q) + J_m·a_θ    (τ_m: the torque that acted; a_θ: friction)
    link:   J_a·q̈ = K_f(θ − q) − G0·sin q + J_a·a_q (a_q: load mismatch, contact)

The unmodelled accelerations a_θ, a_q are observer states, so what the model leaves out (the
friction f_m·θ̇, a payload other than the nominal) biases no speed at steady state.

Noise the design assumes. Encoders quantise to q_e = 2π/N rad: motor N = 2¹⁷ (object 0x608F,
q_e = 47.9 µrad), link N = 2¹⁹ (12.0 µrad). As noise: uniform on ±q_e/2, σ = q_e/√12
(13.8 µrad motor, 3.5 µrad link), white where the shaft moves across many increments; held
still the error is constant or toggles by one increment.

Bandwidth (derived, not fitted). The speed estimate is v̂ = H_v(z)·y, H_v ≈
s·(3ω_o²s + ω_o³)/(s + ω_o)³ (all three observer poles at −ω_o). Motor-speed noise reaches
the commanded current through the velocity gain and the DOb (whose torque input cancels
against the motor's response): i = (J_m/K_t)·(K_v + g_ob·s/(s + g_ob))·v̂; the DOb dominates
(g_ob = 500 ≫ K_v = 4ω = 76 s⁻¹). For a quantisation error within ±q_e/2 the current's
worst-case p-p is ‖h‖₁·q_e and, as white uniform noise, its RMS ‖h‖₂·q_e/√12, with h the
impulse response of that path (:func:`current_noise`; J_m = 0.294 kg·m², K_t = 0.094 N·m/‰,
T_s = 1 ms, motor encoder 2¹⁷):

    speed estimate          worst-case p-p (‰)   RMS (‰)
    backward difference          150               27      (114.5 ‰ p-p measured)
    observer ω_o = 400            40               5.3
    observer ω_o = 270            23               2.8
    observer ω_o = 200            15               1.7
    observer ω_o = 150             9.5             1.0      (8.9 ‰ p-p measured)
    observer ω_o = 100             5.1             0.5

The steady-state budget is 25 ‰ p-p; the motor encoder gets at most half of it (the rest:
the link encoder through the L1 law, the current's own 1 ‰ rounding, the plant), so
ω_o ≤ 175 rad/s, and ω_o = 150 rad/s. That is 7.9·ω (ω = √(K_f/J_a) = 19.1 rad/s, the
reference model's quadruple pole): what the model leaves out is tracked within ~1/ω_o =
7 ms, against the loop's 1/ω = 52 ms, so RRC still follows ω⁴/(s + ω)⁴. The link axis gets
the same RMS speed noise: ‖h_v‖₂ ∝ ω_o^{3/2}, so ω_link = ω_o·(N_link/N_motor)^{2/3} =
378 rad/s (:func:`link_bandwidth`). Its speed reaches the current only through the L1 law
(8.9 ‰ p-p; 9.0 with the link axis at 150 rad/s), and the collision monitor sees an impact
within ~1 ms of when it did with the backward difference (7–14 ms after contact at
K_e ≥ 1000; 11–18 ms with the link at 150 rad/s). Equal worst-case noise (×4: 600 rad/s)
was faster still, but then a sample one period late (``delay=1``) read as a contact.

Discretisation. Per axis x = [p, v, a]: ṗ = v, v̇ = u + a, ȧ = 0, y = p, u = the model's
known acceleration, held over the sample interval. The transition and input for an interval
dt are polynomials in dt, hence exact for any dt; the correction uses the current
measurement ("current estimator": x_k = x⁻_k + L·(y_k − p⁻_k)) with the gains that put all
three poles of (I − L·C)·A at z = e^{−ω_o·dt}, in closed form (the α-β-γ filter):

    α = 1 − z³,  β = 3c² − 1.5c³,  γ = c³,  c = 1 − z;   L = [α, β/dt, γ/dt²]

For the nominal period they are computed once at construction; for another interval (a late
or jittered sample) they are recomputed from dt (one exp), so the poles stay at e^{−ω_o·dt}
for every dt: no approximation error beyond the held-input assumption (the known
acceleration uses the positions at the start of the interval; the a state absorbs the rest).

``difference``: the old backward difference (p_k − p_{k−1})/dt, low-passed when
``bandwidth_rad_s`` > 0, kept to compare with.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Literal

import numpy as np

from sea_hil.control.design import Array

EstimatorKind = Literal["observer", "difference"]
_C = np.array([[1.0, 0.0, 0.0]])  # the measured state: position


@dataclass(frozen=True)
class AxisState:
    """One axis of an estimate: position (rad), speed (rad/s), unmodelled acceleration (rad/s²)."""

    position_rad: float
    speed_rad_s: float
    accel_rad_s2: float


def abg_gains(bandwidth_rad_s: float, dt_s: float) -> tuple[float, float, float]:
    """Gains (α, β/dt, γ/dt²) placing the three poles of the current estimator at
    z = e^{−ω_o·dt} (see the module docstring)."""
    z = math.exp(-bandwidth_rad_s * dt_s)
    c = 1.0 - z
    return 1.0 - z**3, (3.0 * c * c - 1.5 * c**3) / dt_s, c**3 / (dt_s * dt_s)


class TrackingObserver:
    """One axis: position, speed and unmodelled acceleration from a quantised position and a
    known acceleration u (rad/s²), poles at −``bandwidth_rad_s`` (see the module docstring)."""

    def __init__(self, period_s: float, bandwidth_rad_s: float) -> None:
        if bandwidth_rad_s <= 0.0:
            raise ValueError(f"observer bandwidth must be > 0 rad/s, got {bandwidth_rad_s}")
        self.period_s = period_s
        self.bandwidth_rad_s = bandwidth_rad_s
        self._gains = abg_gains(bandwidth_rad_s, period_s)  # nominal period: once
        self.p = self.v = self.a = 0.0

    def reset(self, position_rad: float, accel_rad_s2: float = 0.0) -> None:
        """At rest at ``position_rad`` with the unmodelled acceleration ``accel_rad_s2``."""
        self.p, self.v, self.a = position_rad, 0.0, accel_rad_s2

    def update(self, position_rad: float, accel_in: float, dt_s: float | None = None) -> float:
        """Advance over the interval in which ``accel_in`` (rad/s²) was held and correct
        with the position measured at its end; returns the speed (rad/s). ``dt_s``: the
        interval when it is not the nominal period (None: the period)."""
        if dt_s is None:
            dt, (g_p, g_v, g_a) = self.period_s, self._gains
        else:
            dt, (g_p, g_v, g_a) = dt_s, abg_gains(self.bandwidth_rad_s, dt_s)
        acc = accel_in + self.a
        p = self.p + dt * (self.v + 0.5 * dt * acc)
        v = self.v + dt * acc
        r = position_rad - p
        self.p, self.v, self.a = p + g_p * r, v + g_v * r, self.a + g_a * r
        return self.v

    def state(self) -> AxisState:
        return AxisState(self.p, self.v, self.a)

    def speed_impulse_response(self) -> Array:
        """h_v: the speed estimate's response (rad/s) to a unit position impulse (rad) at the
        nominal period, until it has decayed below 1e-12 of its first value."""
        A, _, L = self.matrices()
        F = (np.eye(3) - L @ _C) @ A
        n = math.ceil(40.0 / (self.bandwidth_rad_s * self.period_s)) + 10
        x, h = L[:, 0], np.empty(n)
        for k in range(n):
            h[k] = x[1]
            x = F @ x
        return h

    def matrices(self, dt_s: float | None = None) -> tuple[Array, Array, Array]:
        """(A, B, L) of x_k = (I − L·C)·(A·x_{k−1} + B·u) + L·y_k, C = [1, 0, 0]."""
        dt = self.period_s if dt_s is None else dt_s
        A = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        B = np.array([[0.5 * dt * dt], [dt], [0.0]])
        gains = self._gains if dt_s is None else abg_gains(self.bandwidth_rad_s, dt)
        return A, B, np.array([[g] for g in gains])


def difference_impulse_response(period_s: float) -> Array:
    """h_v of the plain backward difference: [1/T, −1/T]."""
    return np.array([1.0, -1.0]) / period_s


def current_noise(
    h_speed: Array,
    period_s: float,
    motor_inertia_kg_m2: float,
    torque_constant_nm_per_permille: float,
    velocity_gain_1_s: float,
    dob_bandwidth_rad_s: float,
    increments_per_rev: int,
) -> tuple[float, float]:
    """(worst-case p-p, RMS) of the commanded current (‰) that the motor encoder's
    quantisation causes through a speed estimate with impulse response ``h_speed``.

    Path: i = (J_m/K_t)·(K_v + g·a(1 − z⁻¹)/(1 − a·z⁻¹))·v̂, a = e^{−g·T}: the velocity
    feedback and the DOb, whose torque input cancels against the motor's response, leaving
    J_m·g·s/(s + g) on the speed (valid above the position loop's bandwidth, where the noise
    lies). With h the impulse response of that path from the measured position, a position
    error within ±q/2 (q = 2π/N) gives at most ‖h‖₁·q p-p; as white uniform noise
    (σ = q/√12) an RMS of ‖h‖₂·σ.
    """
    n = len(h_speed) + math.ceil(40.0 / (dob_bandwidth_rad_s * period_s))
    a = math.exp(-dob_bandwidth_rad_s * period_s)
    high_pass = np.empty(n)  # impulse response of a(1 − z⁻¹)/(1 − a·z⁻¹)
    high_pass[0] = a
    high_pass[1:] = a * (a - 1.0) * a ** np.arange(n - 1)
    path = velocity_gain_1_s * np.pad(h_speed, (0, n - len(h_speed)))
    path += dob_bandwidth_rad_s * np.convolve(high_pass, h_speed)[:n]
    h = path * motor_inertia_kg_m2 / torque_constant_nm_per_permille
    q = 2.0 * math.pi / increments_per_rev
    return float(np.sum(np.abs(h)) * q), float(np.sqrt(np.sum(h * h)) * q / math.sqrt(12.0))


class SpeedEstimator(ABC):
    """Link and motor speed from the measured positions and the torque that acted."""

    @abstractmethod
    def reset(self, at: tuple[float, float] | None = None) -> None:
        """Forget the history; ``at``: the measured (q, θ), rad, of a link at rest there."""

    @abstractmethod
    def update(
        self, q_rad: float, theta_rad: float, torque_nm: float, dt_s: float | None = None
    ) -> tuple[float, float]:
        """One sample (q, θ) and the motor torque that acted since the previous one (N·m);
        returns (q̇, θ̇) in rad/s. ``dt_s``: the interval when not the nominal period."""

    def axes(self) -> tuple[AxisState, AxisState] | None:
        """(link, motor) position, speed and unmodelled acceleration; None if not estimated."""
        return None


class TwoMassObserver(SpeedEstimator):
    """A :class:`TrackingObserver` per axis driven by the nominal two-mass model; the link
    axis at ``link_bandwidth_rad_s`` (None: ``bandwidth_rad_s``)."""

    def __init__(
        self,
        motor_inertia_kg_m2: float,
        link_inertia_kg_m2: float,
        spring_nm_per_rad: float,
        gravity_torque_nm: float,
        period_s: float,
        bandwidth_rad_s: float,
        link_bandwidth_rad_s: float | None = None,
    ) -> None:
        self._J_m, self._J_a = motor_inertia_kg_m2, link_inertia_kg_m2
        self._K_f, self._G0 = spring_nm_per_rad, gravity_torque_nm
        self.link = TrackingObserver(period_s, link_bandwidth_rad_s or bandwidth_rad_s)
        self.motor = TrackingObserver(period_s, bandwidth_rad_s)
        self._prev: tuple[float, float] | None = None  # (q, θ) of the previous sample

    def reset(self, at: tuple[float, float] | None = None) -> None:
        self._prev = None
        if at is not None:
            self._start(*at)

    def _start(self, q: float, theta: float) -> None:
        # At rest: the link's unmodelled acceleration cancels the model's (load mismatch);
        # the motor's model is complete at rest (friction is zero) when the spring holds it.
        self.link.reset(q, -self._link_accel(q, theta))
        self.motor.reset(theta, 0.0)
        self._prev = (q, theta)

    def _link_accel(self, q: float, theta: float) -> float:
        return (self._K_f * (theta - q) - self._G0 * math.sin(q)) / self._J_a

    def update(
        self, q_rad: float, theta_rad: float, torque_nm: float, dt_s: float | None = None
    ) -> tuple[float, float]:
        if self._prev is None:
            self._start(q_rad, theta_rad)
            return 0.0, 0.0
        q0, th0 = self._prev
        u_motor = (torque_nm - self._K_f * (th0 - q0)) / self._J_m
        dq = self.link.update(q_rad, self._link_accel(q0, th0), dt_s)
        dtheta = self.motor.update(theta_rad, u_motor, dt_s)
        self._prev = (q_rad, theta_rad)
        return dq, dtheta

    def axes(self) -> tuple[AxisState, AxisState]:
        return self.link.state(), self.motor.state()


class BackwardDifference:
    """Speed from successive positions: v_k = (p_k − p_{k−1})/T, optionally low-passed.

    The plain difference is the exact mean speed over the last period (half a period of
    delay). With ``cutoff_rad_s`` > 0 a first-order low-pass (exact ZOH pole) follows it,
    which trades delay for less quantisation noise. The first sample gives zero speed.
    """

    def __init__(self, period_s: float, cutoff_rad_s: float = 0.0) -> None:
        self._inv_T = 1.0 / period_s
        self._a = math.exp(-cutoff_rad_s * period_s) if cutoff_rad_s > 0 else 0.0
        self._prev: float | None = None
        self._v = 0.0

    def reset(self, at: float | None = None) -> None:
        """Forget the history; ``at``: a position (rad) the next sample is differenced with
        (at rest there), None: the next sample gives zero speed."""
        self._prev = at
        self._v = 0.0

    def update(self, position: float, dt_s: float | None = None) -> float:
        """Feed the position of this sample (rad); returns the speed estimate (rad/s).

        ``dt_s``: the time since the previous sample when it is not the nominal period
        (real time on a jittery host); None uses the period.
        """
        if self._prev is None:
            raw = 0.0
        elif dt_s is None:
            raw = (position - self._prev) * self._inv_T
        else:
            raw = (position - self._prev) / dt_s
        self._prev = position
        self._v = self._a * self._v + (1.0 - self._a) * raw
        return self._v


class DifferenceEstimator(SpeedEstimator):
    """Backward differences on both axes (the estimator before the observer)."""

    def __init__(self, period_s: float, cutoff_rad_s: float = 0.0) -> None:
        self._dq = BackwardDifference(period_s, cutoff_rad_s)
        self._dtheta = BackwardDifference(period_s, cutoff_rad_s)

    def reset(self, at: tuple[float, float] | None = None) -> None:
        self._dq.reset(None if at is None else at[0])
        self._dtheta.reset(None if at is None else at[1])

    def update(
        self, q_rad: float, theta_rad: float, torque_nm: float, dt_s: float | None = None
    ) -> tuple[float, float]:
        return self._dq.update(q_rad, dt_s), self._dtheta.update(theta_rad, dt_s)


MAX_BANDWIDTH_RAD_S = 5000.0  # 5/T_s at 1 ms: the poles at z = e^{−5}, nearly deadbeat


@dataclass(frozen=True)
class EstimatorSpec:
    """Which estimator, and its bandwidth: observer poles (> 0), or the difference's low-pass
    cutoff (0: none), rad/s. ``link_bandwidth_rad_s``: the link axis's, None: the same."""

    kind: EstimatorKind = "observer"
    bandwidth_rad_s: float = 150.0
    link_bandwidth_rad_s: float | None = None


def link_bandwidth(bandwidth_rad_s: float, motor_increments: int, link_increments: int) -> float:
    """The link axis's bandwidth for the same RMS speed noise (rad/s) as the motor's: the
    noise is ‖h_v‖₂·2π/(N·√12) with ‖h_v‖₂ ∝ ω_o^{3/2}, so ω_link = ω_o·(N_link/N_motor)^{2/3};
    never below ω_o (a finer motor encoder does not slow the link axis: ω_o is what the loop
    needs) nor above :data:`MAX_BANDWIDTH_RAD_S`."""
    scaled = bandwidth_rad_s * math.pow(link_increments / motor_increments, 2.0 / 3.0)
    return min(max(scaled, bandwidth_rad_s), MAX_BANDWIDTH_RAD_S)


def make_estimator(
    spec: EstimatorSpec,
    period_s: float,
    motor_inertia_kg_m2: float,
    link_inertia_kg_m2: float,
    spring_nm_per_rad: float,
    gravity_torque_nm: float,
) -> SpeedEstimator:
    """The estimator ``spec`` names, for this nominal plant and period."""
    if spec.kind == "difference":
        return DifferenceEstimator(period_s, spec.bandwidth_rad_s)
    return TwoMassObserver(
        motor_inertia_kg_m2,
        link_inertia_kg_m2,
        spring_nm_per_rad,
        gravity_torque_nm,
        period_s,
        spec.bandwidth_rad_s,
        spec.link_bandwidth_rad_s,
    )


class DisturbanceObserver:
    """τ̂_DOb = g/(s+g)·(τ_m − J_m·s·θ̇) (eq. 3), discretised exactly for held inputs.

    Estimates the motor-side load torque (friction plus spring) from the torque that acted on
    the motor and its speed. ``torque_nm`` must be the torque that acted over the same period
    as the speed sample (the caller aligns the delays). Implemented with the usual
    pseudo-derivative: w = g/(s+g)·(τ + g·J_m·θ̇), τ̂ = w − g·J_m·θ̇.
    """

    def __init__(self, motor_inertia_kg_m2: float, bandwidth_rad_s: float, period_s: float):
        self._gJ = bandwidth_rad_s * motor_inertia_kg_m2
        self._g = bandwidth_rad_s
        self._a = math.exp(-bandwidth_rad_s * period_s)
        self._w = 0.0
        self.estimate_nm = 0.0

    def reset(self, estimate_nm: float = 0.0) -> None:
        """Start from ``estimate_nm`` (N·m) with the motor at rest."""
        self._w = estimate_nm
        self.estimate_nm = estimate_nm

    def update(self, torque_nm: float, speed_rad_s: float, dt_s: float | None = None) -> float:
        """Advance one period (or ``dt_s``, s: the pole e^{−g·dt} exact for that interval);
        returns τ̂_DOb (N·m) valid for the next command."""
        a = self._a if dt_s is None else math.exp(-self._g * dt_s)
        self._w = a * self._w + (1.0 - a) * (torque_nm + self._gJ * speed_rad_s)
        self.estimate_nm = self._w - self._gJ * speed_rad_s
        return self.estimate_nm
