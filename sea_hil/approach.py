"""Safe first motion: hold where the link is, move to the scenario's start, settle, then run.

A run never steps from an unknown position. At enable the reference is the measured link
position (phase ``hold``, ``dwell_s``); where that differs from the scenario's start by more
than a tolerance the reference moves there along a trapezoidal velocity profile limited in
speed and acceleration (``approach``), holds the start (``settle``, ``dwell_s``), and the
scenario then runs as written (``scenario``; its t = 0 is the first sample of that phase).

Pure functions of time, planned once; no clock, no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum


class Phase(Enum):
    """The phases of a run, in order; a run already at its start has only ``scenario``."""

    HOLD = "hold"
    APPROACH = "approach"
    SETTLE = "settle"
    SCENARIO = "scenario"


@dataclass(frozen=True)
class Profile:
    """A rest-to-rest move from ``start_rad`` to ``end_rad``: constant acceleration for
    ``accel_s``, constant speed for ``cruise_s``, constant deceleration for ``accel_s``.

    Speed never exceeds ``speed_rad_s``, acceleration never ``accel_rad_s2``.
    """

    start_rad: float
    end_rad: float
    speed_rad_s: float  # peak speed reached (≤ the limit; lower on a short move)
    accel_rad_s2: float
    accel_s: float
    cruise_s: float

    @property
    def duration_s(self) -> float:
        return 2.0 * self.accel_s + self.cruise_s

    def __call__(self, t_s: float) -> float:
        """Position at ``t_s`` after the start of the move, rad (clamped at both ends)."""
        sign = 1.0 if self.end_rad >= self.start_rad else -1.0
        a, v, ta, tc = self.accel_rad_s2, self.speed_rad_s, self.accel_s, self.cruise_s
        if t_s <= 0.0:
            return self.start_rad
        if t_s >= self.duration_s:
            return self.end_rad
        if t_s < ta:
            s = 0.5 * a * t_s * t_s
        elif t_s < ta + tc:
            s = 0.5 * a * ta * ta + v * (t_s - ta)
        else:
            r = self.duration_s - t_s  # time left: the deceleration mirrors the acceleration
            s = abs(self.end_rad - self.start_rad) - 0.5 * a * r * r
        return self.start_rad + sign * s


def plan(start_rad: float, end_rad: float, speed_rad_s: float, accel_rad_s2: float) -> Profile:
    """The fastest trapezoidal move within the limits (a triangle when the move is short).

    Raises ValueError for a speed or acceleration limit that is not > 0.
    """
    if not (speed_rad_s > 0.0 and accel_rad_s2 > 0.0):
        raise ValueError("speed and acceleration limits must be > 0")
    distance = abs(end_rad - start_rad)
    peak = min(speed_rad_s, math.sqrt(distance * accel_rad_s2))
    accel_s = peak / accel_rad_s2
    cruise_s = (distance - peak * accel_s) / peak if peak > 0.0 else 0.0
    return Profile(start_rad, end_rad, peak, accel_rad_s2, accel_s, max(0.0, cruise_s))


@dataclass(frozen=True)
class FirstMotion:
    """Hold at ``measured_rad`` for ``dwell_s``, move (``profile``), settle for ``dwell_s``."""

    measured_rad: float
    profile: Profile
    dwell_s: float

    @property
    def start_rad(self) -> float:
        """The scenario's start, where the approach ends."""
        return self.profile.end_rad

    @property
    def approach_s(self) -> float:
        """Time from enable until the scenario's t = 0, s."""
        return 2.0 * self.dwell_s + self.profile.duration_s

    def phase(self, t_s: float) -> Phase:
        """The phase at ``t_s`` after enable."""
        if t_s < self.dwell_s:
            return Phase.HOLD
        if t_s < self.dwell_s + self.profile.duration_s:
            return Phase.APPROACH
        if t_s < self.approach_s:
            return Phase.SETTLE
        return Phase.SCENARIO

    def reference(self, t_s: float) -> float:
        """q_d at ``t_s`` after enable, rad (the start from the end of the approach on)."""
        return self.profile(t_s - self.dwell_s)


def first_motion(
    measured_rad: float,
    start_rad: float,
    tolerance_rad: float,
    speed_rad_s: float,
    accel_rad_s2: float,
    dwell_s: float,
) -> FirstMotion | None:
    """The approach from ``measured_rad`` to ``start_rad``; None when the link is already
    within ``tolerance_rad`` of the start (the scenario runs at once, as in ``sim``)."""
    if abs(measured_rad - start_rad) <= tolerance_rad:
        return None
    return FirstMotion(measured_rad, plan(measured_rad, start_rad, speed_rad_s, accel_rad_s2),
                       dwell_s)  # fmt: skip


def hold_bound_rad(gravity_torque_nm: float, spring_nm_per_rad: float, q_rad: float) -> float:
    """How far the link may move while held at enable at ``q_rad``, rad: a tenth of the
    spring's static deflection under gravity, 0.1·G0·sin q / K_f (0.26° at 40° on the paper's
    plant). The hold is thus at least ten times stiffer than the bare spring; a controller
    that started cold (L1-RRC without gravity compensation, σ̂ = 0) would sag by
    5·G0·sin q / K_f (13° at 40°) until its adaptation caught up."""
    return 0.1 * gravity_torque_nm * abs(math.sin(q_rad)) / spring_nm_per_rad
