"""One control cycle, the same offline (``sim``) and over CAN (``run``).

read (positions, current) ─► Observation ─► Controller.step ─► Guard.apply ─► CycleRecord.
No I/O here: the caller gets the sample and sends the SafeCommand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from sea_hil.approach import FirstMotion, Phase
from sea_hil.control.base import Controller
from sea_hil.safety.guard import Guard, Health, SafeCommand
from sea_hil.safety.watchdog import TripReason
from sea_hil.signals import Estimates, Observation
from sea_hil.trajectory import Reference

HEALTHY = Health()
#: An interval within this of the period counts as the period (``dt_s`` None), ns. Real-time
#: intervals are never exactly T (every cycle would take the L1 law's second-order path, ~5 µs
#: slower); treating |dt − T| ≤ 1 µs as T neglects a relative error of |dt − T|/T ≤ 1·10⁻³ in
#: what integrates over a cycle: the L1 propagation rows move by 1.0·10⁻³ of their largest
#: entry at δ = ±1 µs (against 1.1·10⁻⁹ for the second-order rows, ``linear_error``), the
#: DOb pole, slew and i²t by δ/T; far below the encoder noise these laws already see.
NOMINAL_INTERVAL_TOLERANCE_NS = 1_000
TRIP_PREFIX = "safety fault: "


def trip_text(reason: TripReason, detail: str) -> str:
    """The one wording of a trip, in every log (events, ``fault_reason``, the run's events):
    ``safety fault: <reason>: <detail>``, e.g. ``safety fault: drive fault: OVER_CURRENT``."""
    return f"{TRIP_PREFIX}{reason.value}: {detail}"


def parse_trip(text: str) -> tuple[TripReason, str] | None:
    """``trip_text`` read back (also the ``<name>: <detail>`` of older logs); None: not a trip."""
    if text.startswith(TRIP_PREFIX):
        value, _, detail = text[len(TRIP_PREFIX):].partition(": ")
        try:
            return TripReason(value), detail
        except ValueError:
            return None
    name, _, detail = text.partition(": ")
    try:
        return TripReason[name.upper()], detail
    except KeyError:
        return None


@dataclass(frozen=True, slots=True)
class CycleRecord:
    """Everything one cycle produced; what the recorder logs and the metrics read."""

    cycle: int
    t_ns: int  # sample time, ns since the start of the run
    q_rad: float  # measured link position
    theta_rad: float  # measured motor position
    q_d_rad: float  # reference
    current_meas_permille: float  # measured motor current
    torque_request_nm: float  # the controller's command before limits
    spring_torque_nm: float  # K_f·(θ − q) from the measured positions
    fresh: bool  # feedback for this cycle arrived
    estimates: Estimates
    safe: SafeCommand
    phase: str = Phase.SCENARIO.value  # hold, approach, settle (the first motion), scenario
    reference_clamped: bool = False  # q_d was beyond a soft limit and clamped to it

    # --- flat view: the fields of the recorder's /sea/state channel (STATE_FIELDS) ---------
    @property
    def t_s(self) -> float:
        return self.t_ns * 1e-9

    @property
    def current_cmd_permille(self) -> float:
        return self.safe.current_permille

    @property
    def torque_cmd_nm(self) -> float:
        return self.safe.torque_nm  # after the safety limits; the next cycle's last_torque_nm

    @property
    def current_limit_permille(self) -> float:
        return self.safe.status.limiter.limit_permille

    @property
    def dq_rad_s(self) -> float:
        return self.estimates.dq_rad_s

    @property
    def dtheta_rad_s(self) -> float:
        return self.estimates.dtheta_rad_s

    @property
    def sigma1(self) -> float:
        return self.estimates.sigma1

    @property
    def sigma2(self) -> tuple[float, float, float]:
        return self.estimates.sigma2

    @property
    def x_hat(self) -> tuple[float, float, float, float]:
        return self.estimates.x_hat

    @property
    def u1(self) -> float:
        return self.estimates.u1

    @property
    def u2(self) -> float:
        return self.estimates.u2

    @property
    def limiter_clamped(self) -> bool:
        return self.safe.status.limiter.clamped

    @property
    def limiter_slew_limited(self) -> bool:
        return self.safe.status.limiter.slew_limited

    @property
    def limiter_derate(self) -> float:
        lim = self.safe.status.limiter
        return lim.limit_permille / lim.rated_limit_permille

    @property
    def collision_state(self) -> str:
        """``free``, ``contact`` or ``recover`` (``off`` without a collision monitor)."""
        c = self.safe.status.collision
        return "off" if c is None else c.state.value

    @property
    def contact_torque_estimate_nm(self) -> float:
        """The collision monitor's external link torque estimate τ̂, N·m (NaN: none)."""
        c = self.safe.status.collision
        return math.nan if c is None else c.torque_nm

    @property
    def payload_kg_estimate(self) -> float:
        """The collision monitor's payload estimate m̂, kg (NaN: none)."""
        c = self.safe.status.collision
        return math.nan if c is None else c.payload_kg

    @property
    def safety_status(self) -> str:
        return "OK" if self.safe.status.ok else "FAULT"

    @property
    def fault_reason(self) -> str | None:
        st = self.safe.status
        return None if st.reason is None else trip_text(st.reason, st.detail)


class ControlCycle:
    """Controller plus guard plus reference, stepped once per sample.

    A run that does not start at the scenario's start first runs a ``FirstMotion``
    (``begin``): the reference is then the approach's, and the scenario's t = 0 is the first
    sample of its phase, where the controller's state is reset at the measured position.
    q_d is clamped to ``reference_limits_rad`` (the soft limits) in every phase.
    """

    def __init__(
        self,
        controller: Controller,
        guard: Guard,
        reference: Reference,
        period_ns: int,
        spring_nm_per_rad: float,
        reference_limits_rad: tuple[float, float] = (-math.inf, math.inf),
    ) -> None:
        self.controller = controller
        self.guard = guard
        self.reference = reference
        self.period_ns = period_ns
        self.reference_limits_rad = reference_limits_rad
        self._kf = spring_nm_per_rad
        self._last_torque = 0.0
        self._held: tuple[float, float] = (0.0, 0.0)
        self.phase = Phase.SCENARIO
        self.motion: FirstMotion | None = None
        self.scenario_t0_ns = 0  # sample time of the scenario's t = 0, ns since the run's start
        self._prev_t_ns: int | None = None  # the previous cycle's sample time

    def reset(self) -> None:
        self.controller.reset()
        self.guard.reset()
        self._last_torque = 0.0
        self._prev_t_ns = None
        self.phase, self.motion, self.scenario_t0_ns = Phase.SCENARIO, None, 0

    def begin(self, motion: FirstMotion, q_rad: float, theta_rad: float) -> None:
        """Run ``motion`` first, from the measured (q, θ) at enable (the run's t = 0): the
        controller starts there, holding the link."""
        self.motion, self.phase = motion, Phase.HOLD
        self.controller.reset(at=(q_rad, theta_rad))

    def _reference(self, t_ns: int, q_rad: float, theta_rad: float) -> float:
        """q_d of the sample at ``t_ns`` (before the soft limits); advances the phase."""
        motion = self.motion
        if motion is not None:
            phase = motion.phase(t_ns * 1e-9)
            if phase is not Phase.SCENARIO:
                self.phase = phase
                return motion.reference(t_ns * 1e-9)
            # the scenario as written, from a controller reset where the link now rests
            self.motion, self.phase, self.scenario_t0_ns = None, Phase.SCENARIO, t_ns
            self.controller.reset(at=(q_rad, theta_rad))
        return self.reference((t_ns - self.scenario_t0_ns) * 1e-9)

    def _interval_s(self, t_ns: int) -> float | None:
        """The time since the previous cycle's sample, s, for what integrates over a cycle
        (None: the period within ``NOMINAL_INTERVAL_TOLERANCE_NS``, or the first cycle; the
        laws then use their T_s)."""
        prev, self._prev_t_ns = self._prev_t_ns, t_ns
        if prev is None or abs(t_ns - prev - self.period_ns) <= NOMINAL_INTERVAL_TOLERANCE_NS:
            return None
        return max(t_ns - prev, 1) * 1e-9

    def _freeze_on_contact(self, safe: SafeCommand) -> None:
        """The collision reaction freezes the controller from the next sample on while in
        contact, and resumes it when the contact is over."""
        mon = self.guard.collision
        if mon is None or safe.status.collision is None:
            return
        if mon.freeze and not self.controller.frozen:
            self.controller.freeze()
        elif not mon.freeze and self.controller.frozen:
            self.controller.resume()

    def step(
        self,
        k: int,
        q_rad: float,
        theta_rad: float,
        current_permille: float,
        health: Health = HEALTHY,
        t_ns: int | None = None,
    ) -> CycleRecord:
        """Cycle k, sampled at ``t_ns`` (real time: the SYNC's time; None: exactly k·period).

        Stale feedback (``health.fresh`` False) holds the last sample.
        """
        if t_ns is None:
            t_ns = k * self.period_ns  # lockstep and sim: exact sample times
        dt_s = self._interval_s(t_ns)
        if health.fresh:
            self._held = (q_rad, theta_rad)
        else:
            q_rad, theta_rad = self._held
        wanted = self._reference(t_ns, q_rad, theta_rad)
        lo, hi = self.reference_limits_rad
        q_d = min(max(wanted, lo), hi)
        q_d = self.guard.reference(q_d)  # collision reaction: clamp
        obs = Observation(
            t_ns, q_rad, theta_rad, q_d, current_permille, self._last_torque, health.fresh
        )
        cmd = self.controller.step(obs, dt_s)
        estimates = self.controller.estimates()
        safe = self.guard.apply(cmd, obs, health, estimates, dt_s)
        self._last_torque = safe.torque_nm
        self._freeze_on_contact(safe)
        return CycleRecord(
            k,
            t_ns,
            q_rad,
            theta_rad,
            q_d,
            current_permille,
            cmd.torque_nm,
            self._kf * (theta_rad - q_rad),
            health.fresh,
            estimates,
            safe,
            self.phase.value,
            not lo <= wanted <= hi,
        )


def collision_events(records: list[CycleRecord]) -> list[dict[str, Any]]:
    """The collision monitor's transitions of a run (cycle, t_s, state, torque_nm, event)."""
    out: list[dict[str, Any]] = []
    for r in records:
        c = r.safe.status.collision
        if c is not None and c.event is not None:
            out.append({
                "cycle": r.cycle, "t_s": r.t_ns * 1e-9, "state": c.state.value,
                "torque_nm": c.torque_nm, "event": c.event,
            })
    return out
