"""The guard: collision reaction, watchdog, current limiter, applied to every cycle.

reference q_d ─► collision reaction (clamp at a contact) ─► the controller gets it;
TorqueRequest (N·m) ─► collision monitor (payload-aware residual; ``stop`` latches a fault)
─► watchdog (latched fault → zero current, quick stop) ─► N·m → ‰ through K_t
─► current limiter (lowered while in contact) ─► SafeCommand.
"""

from __future__ import annotations

from dataclasses import dataclass

from sea_hil.safety.collision import CollisionMonitor, CollisionStatus
from sea_hil.safety.limiter import CurrentLimiter, LimitedCurrent
from sea_hil.safety.watchdog import Trip, TripReason, Watchdog
from sea_hil.signals import Estimates, Observation, TorqueRequest


@dataclass(frozen=True, slots=True)
class Health:
    """What the runtime knows about the devices and the loop in this cycle."""

    fresh: bool = True  # new feedback arrived for this cycle
    overrun: bool = False  # the previous cycle missed its deadline
    drive_fault: str | None = None  # decoded EMCY / FAULT state of the drive
    drive_heartbeat_lost: bool = False
    encoder_heartbeat_lost: bool = False
    bus_error: str | None = None
    # False for a cycle the controller itself skipped after a stall of its own: no SYNC was
    # sent, so no sample was owed, and the devices are not stale for it.
    sample_owed: bool = True


@dataclass(frozen=True, slots=True)
class SafetyStatus:
    reason: TripReason | None  # None: healthy
    detail: str
    limiter: LimitedCurrent
    collision: CollisionStatus | None = None  # None: no collision monitor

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
        collision: CollisionMonitor | None = None,
    ) -> None:
        self.watchdog = watchdog
        self.limiter = limiter
        self.collision = collision
        self._kt = torque_constant_nm_per_permille
        self._inv_T = 1.0 / period_s
        self._period_ns = round(period_s * 1e9)
        self._prev_q: float | None = None
        self._prev_t_ns = 0

    def reset(self) -> None:
        self.watchdog.reset()
        self.limiter.reset()
        if self.collision is not None:
            self.collision.reset()
        self._prev_q = None

    def reference(self, q_d_rad: float) -> float:
        """The reference the controller gets this cycle (the collision reaction may clamp it)."""
        return q_d_rad if self.collision is None else self.collision.reference(q_d_rad)

    @property
    def trip(self) -> Trip | None:
        return self.watchdog.trip

    def apply(
        self,
        cmd: TorqueRequest,
        obs: Observation,
        health: Health,
        estimates: Estimates | None = None,
        dt_s: float | None = None,
    ) -> SafeCommand:
        """Limit ``cmd`` for this cycle; never raises, whatever the inputs.

        ``dt_s``: the time since the previous cycle when it is not the period (s, from
        ``ControlCycle``); the current limiter's slew and i²t integrate over it.
        ``estimates``: the controller's, after this cycle's step (the collision monitor reads
        the link speed from them); None skips collision monitoring this cycle. The caller
        freezes the controller while ``collision.freeze`` holds (``ControlCycle``).
        """
        speed = 0.0
        # the interval since the previous fresh sample (None: the period), for the collision
        # monitor, which integrates over fresh samples only (``dt_s`` is the cycle's)
        sample_dt_s: float | None = None
        if self._prev_q is not None and obs.fresh:
            dt_ns = obs.t_ns - self._prev_t_ns
            if dt_ns != self._period_ns:
                sample_dt_s = max(dt_ns, 1) * 1e-9
            if dt_ns == self._period_ns:
                speed = (obs.q_rad - self._prev_q) * self._inv_T
            else:  # real time: a late sample (a stall) is not a speed spike
                speed = (obs.q_rad - self._prev_q) / (max(dt_ns, 1) * 1e-9)
        if obs.fresh:
            self._prev_q = obs.q_rad
            self._prev_t_ns = obs.t_ns
        wd = self.watchdog
        if health.drive_fault is not None:
            wd.latch(TripReason.DRIVE_FAULT, health.drive_fault, obs.t_ns)
        if health.drive_heartbeat_lost:
            wd.latch(TripReason.DRIVE_HEARTBEAT_LOST, "no heartbeat from the drive", obs.t_ns)
        if health.encoder_heartbeat_lost:
            wd.latch(TripReason.ENCODER_HEARTBEAT_LOST, "no heartbeat from the encoder", obs.t_ns)
        if health.bus_error is not None:
            wd.latch(TripReason.BUS_ERROR, health.bus_error, obs.t_ns)
        fresh = health.fresh and obs.fresh
        coll: CollisionStatus | None = None
        cap: float | None = None
        mon = self.collision
        if mon is not None and estimates is not None and wd.trip is None:
            coll = mon.update(obs.q_rad, obs.theta_rad, estimates.dq_rad_s, fresh, sample_dt_s)
            if coll.in_contact and coll.event is not None and mon.p.stop:
                wd.latch(TripReason.COLLISION, coll.event, obs.t_ns)
            cap = mon.current_cap_permille
        request_nm = cmd.torque_nm
        trip = wd.check(
            obs.t_ns,
            fresh,
            health.overrun,
            obs.q_rad,
            obs.theta_rad,
            speed,
            owed=health.sample_owed,
        )
        if trip is not None:
            lim = self.limiter.apply(0.0, immediate=True, dt_s=dt_s)
            return SafeCommand(0.0, 0.0, True, SafetyStatus(trip.reason, trip.detail, lim, coll))
        lim = self.limiter.apply(request_nm / self._kt, cap_permille=cap, dt_s=dt_s)
        return SafeCommand(
            lim.permille, lim.permille * self._kt, False, SafetyStatus(None, "", lim, coll)
        )
