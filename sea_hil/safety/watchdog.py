"""Watchdog: turns unhealthy conditions into a latched fault with a recorded reason.

A fault latches until ``reset()``; while latched the guard commands zero current and the
runtime quick-stops the drive. Trips are data, never exceptions.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass


class TripReason(enum.Enum):
    STALE_FEEDBACK = "stale feedback"
    DRIVE_HEARTBEAT_LOST = "drive heartbeat lost"
    ENCODER_HEARTBEAT_LOST = "encoder heartbeat lost"
    DRIVE_FAULT = "drive fault"
    OVERRUN_STREAK = "loop overrun streak"
    DEFLECTION_LIMIT = "spring deflection limit"
    LINK_POSITION_LIMIT = "link position limit"
    LINK_SPEED_LIMIT = "link speed limit"
    INVALID_FEEDBACK = "invalid feedback"
    BUS_ERROR = "bus error"
    OPERATOR_STOP = "operator stop"
    FEEDBACK_FROZEN = "frozen feedback"
    COLLISION = "collision"


@dataclass(frozen=True)
class WatchdogLimits:
    stale_feedback_cycles: int  # this many cycles in a row without fresh feedback trip
    overrun_streak_cycles: int  # this many missed deadlines in a row trip
    max_deflection_rad: float  # |θ − q|
    link_min_rad: float
    link_max_rad: float
    max_link_speed_rad_s: float
    # Frozen encoder: one position bit-identical over this many fresh cycles while the other
    # travelled at least ``frozen_travel_rad`` (a live encoder always moves by increments).
    frozen_cycles: int = 20
    frozen_travel_rad: float = math.radians(3.0)


@dataclass(frozen=True, slots=True)
class Trip:
    reason: TripReason
    detail: str  # human-readable specifics, e.g. the EMCY name or the measured value
    t_ns: int


class Watchdog:
    """Checks one cycle's health and measurements; latches the first fault."""

    def __init__(self, limits: WatchdogLimits) -> None:
        self.limits = limits
        self.trip: Trip | None = None
        self._stale = 0
        self._overruns = 0
        self._frozen = _FrozenCheck(), _FrozenCheck()  # link, motor

    def reset(self) -> None:
        self.trip = None
        self._stale = 0
        self._overruns = 0
        self._frozen = _FrozenCheck(), _FrozenCheck()

    def _latch(self, reason: TripReason, detail: str, t_ns: int) -> Trip:
        if self.trip is None:
            self.trip = Trip(reason, detail, t_ns)
        return self.trip

    def latch(self, reason: TripReason, detail: str, t_ns: int) -> Trip:
        """Latch a fault found elsewhere (operator stop, bus error); keeps the first one."""
        return self._latch(reason, detail, t_ns)

    def check(
        self,
        t_ns: int,
        fresh: bool,
        overrun: bool,
        q_rad: float,
        theta_rad: float,
        link_speed_rad_s: float,
        owed: bool = True,
    ) -> Trip | None:
        """One cycle; returns the latched trip (old or new) or None.

        ``owed`` False: a cycle the controller skipped itself (no SYNC sent); it neither
        counts as stale nor ends a stale streak.
        """
        if self.trip is not None:
            return self.trip
        lim = self.limits
        if owed:
            self._stale = 0 if fresh else self._stale + 1
        if self._stale >= lim.stale_feedback_cycles:
            return self._latch(
                TripReason.STALE_FEEDBACK, f"no feedback for {self._stale} cycles", t_ns
            )
        self._overruns = self._overruns + 1 if overrun else 0
        if self._overruns >= lim.overrun_streak_cycles:
            return self._latch(
                TripReason.OVERRUN_STREAK, f"{self._overruns} deadlines missed in a row", t_ns
            )
        if not (math.isfinite(q_rad) and math.isfinite(theta_rad)):
            return self._latch(TripReason.INVALID_FEEDBACK, "non-finite position", t_ns)
        defl = theta_rad - q_rad
        if abs(defl) > lim.max_deflection_rad:
            return self._latch(
                TripReason.DEFLECTION_LIMIT, f"|θ − q| = {math.degrees(abs(defl)):.1f}°", t_ns
            )
        if fresh:
            link, motor = self._frozen
            for name, check, own, other in (
                ("link encoder", link, q_rad, theta_rad),
                ("motor position", motor, theta_rad, q_rad),
            ):
                travel = check.update(own, other)
                if check.same >= lim.frozen_cycles and travel >= lim.frozen_travel_rad:
                    return self._latch(
                        TripReason.FEEDBACK_FROZEN,
                        f"{name} unchanged for {check.same} cycles while the other side moved "
                        f"{math.degrees(travel):.1f}°",
                        t_ns,
                    )
        if not lim.link_min_rad <= q_rad <= lim.link_max_rad:
            return self._latch(
                TripReason.LINK_POSITION_LIMIT, f"q = {math.degrees(q_rad):.1f}°", t_ns
            )
        if not abs(link_speed_rad_s) <= lim.max_link_speed_rad_s:
            return self._latch(
                TripReason.LINK_SPEED_LIMIT,
                f"|q̇| = {math.degrees(abs(link_speed_rad_s)):.0f}°/s",
                t_ns,
            )
        return None


class _FrozenCheck:
    """Counts fresh samples with one position bit-identical, and the other's travel meanwhile."""

    __slots__ = ("_other", "_own", "same", "travel")

    def __init__(self) -> None:
        self._own: float | None = None
        self._other = 0.0
        self.same = 0
        self.travel = 0.0

    def update(self, own: float, other: float) -> float:
        if self._own is not None and own == self._own:
            self.same += 1
            self.travel += abs(other - self._other)
        else:
            self.same = 0
            self.travel = 0.0
        self._own, self._other = own, other
        return self.travel
