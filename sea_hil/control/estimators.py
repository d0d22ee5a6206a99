"""Velocity estimation from encoder positions and the motor-side disturbance observer."""

from __future__ import annotations

import math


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
