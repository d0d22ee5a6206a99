"""The guard: watchdog, then current limiter, applied to every command of every cycle.

Command (N·m) ─► watchdog (latched fault → zero current, quick stop) ─► N·m → ‰ through K_t
─► current limiter ─► SafeCommand.
"""

from __future__ import annotations

from dataclasses import dataclass

from sea_hil.safety.limiter import CurrentLimiter, LimitedCurrent
from sea_hil.safety.watchdog import FaultReason, Trip, Watchdog
from sea_hil.signals import Command, Observation


@dataclass(frozen=True, slots=True)
class Health:
    """What the runtime knows about the devices and the loop in this cycle."""

    fresh: bool = True  # new feedback arrived for this cycle
    overrun: bool = False  # the previous cycle missed its deadline
    drive_fault: str | None = None  # decoded EMCY / FAULT state of the drive
    drive_heartbeat_lost: bool = False
    encoder_heartbeat_lost: bool = False
    bus_error: str | None = None


@dataclass(frozen=True, slots=True)
class SafetyStatus:
    reason: FaultReason | None  # None: healthy
    detail: str
    limiter: LimitedCurrent

    @property
    def ok(self) -> bool:
        return self.reason is None


@dataclass(frozen=True, slots=True)
class SafeCommand:
    current_permille: float  # what goes to the drive, ‰ of rated
    torque_nm: float  # the same as motor torque, N·m
    quick_stop: bool  # a fault is latched: the drive must quick-stop
    status: SafetyStatus


class Guard:
    """Owns the watchdog and the limiter; one ``apply`` per cycle."""

    def __init__(
        self,
        watchdog: Watchdog,
        limiter: CurrentLimiter,
        torque_constant_nm_per_permille: float,
        period_s: float,
    ) -> None:
        self.watchdog = watchdog
        self.limiter = limiter
        self._kt = torque_constant_nm_per_permille
        self._inv_T = 1.0 / period_s
        self._prev_q: float | None = None

    def reset(self) -> None:
        self.watchdog.reset()
        self.limiter.reset()
        self._prev_q = None

    @property
    def trip(self) -> Trip | None:
        return self.watchdog.trip

    def apply(self, cmd: Command, obs: Observation, health: Health) -> SafeCommand:
        """Limit ``cmd`` for this cycle; never raises, whatever the inputs."""
        speed = 0.0
        if self._prev_q is not None and obs.fresh:
            speed = (obs.q_rad - self._prev_q) * self._inv_T
        if obs.fresh:
            self._prev_q = obs.q_rad
        wd = self.watchdog
        if health.drive_fault is not None:
            wd.latch(FaultReason.DRIVE_FAULT, health.drive_fault, obs.t_ns)
        if health.drive_heartbeat_lost:
            wd.latch(FaultReason.DRIVE_HEARTBEAT_LOST, "no heartbeat from the drive", obs.t_ns)
        if health.encoder_heartbeat_lost:
            wd.latch(FaultReason.ENCODER_HEARTBEAT_LOST, "no heartbeat from the encoder", obs.t_ns)
        if health.bus_error is not None:
            wd.latch(FaultReason.BUS_ERROR, health.bus_error, obs.t_ns)
        trip = wd.check(
            obs.t_ns, health.fresh and obs.fresh, health.overrun, obs.q_rad, obs.theta_rad, speed
        )
        if trip is not None:
            lim = self.limiter.apply(0.0, immediate=True)
            return SafeCommand(0.0, 0.0, True, SafetyStatus(trip.reason, trip.detail, lim))
        lim = self.limiter.apply(cmd.torque_nm / self._kt)
        return SafeCommand(
            lim.permille, lim.permille * self._kt, False, SafetyStatus(None, "", lim)
        )
