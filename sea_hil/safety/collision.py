"""Collision detection and reaction on the link side (stdlib only).

Why: with integral action (C(0) = 1) the L1 loop reads a wall's push as a disturbance to
cancel and pushes ever harder; against a stiff wall it goes unstable (ARCHITECTURE.md,
"Walls"). Clamping its reference is not enough: each bounce against the wall feeds σ̂ and
winds the adaptive law up again. So on contact the adaptive law is switched off for the rest of the
run and RRC (no integral action; static stiffness K_f/5 against a wall) drives the motor towards a
reference clamped at the contact; the current is bounded.

Detector: τ̂, the external link-side torque, in the sense of the paper's τ_dis
(J_a·q̈ + G = K_f(θ − q) − τ_dis; τ̂ > 0 resists motion towards +q):

- L1-RRC: from the adaptive law's own link-acceleration disturbance σ̂22 (rad/s²), which
  holds every link torque the nominal model does not explain: τ̂ = −J_a·σ̂22 − G_nom(q)
  (the nominal gravity is in σ̂22 unless the controller compensates it), low-passed.
- RRC (no σ̂): a momentum residual (De Luca), r = K_o·(p − ∫(K_f(θ − q) − G_nom(q) + r)dt),
  p = J_a·q̇, which is τ_dis through K_o/(s + K_o); τ̂ = −r.

Both read S·(1 − 1/ρ) in free motion when the true load is ρ times the nominal one (gravity
and inertia scale together), S = K_f(θ − q) − G_nom(q) being the nominal net link torque. So
the band of τ̂ explained by a load in [ρ_min, ρ_max] is widened by that term, and a contact
is τ̂ more than ``threshold_nm`` outside the band for ``confirm_cycles`` samples in a row
(a one- or two-sample glitch, e.g. a late sample, is not a contact). A static push on a
wall has S = τ̂ and is detected at threshold/(1 − (1 − 1/ρ_max)) (22.5 N·m with the
defaults); an impact, with S still small, at about the threshold.

Reaction ``comply`` (default): the reference is clamped, one-sided, at the contact point and
moved away from it at ``retreat_speed`` (at most ``max_retreat``) while τ̂ stays more than
``release_nm`` outside the band; the current limit drops to ``contact_current_permille``.
After ``release_time_s`` without contact the clamp follows the requested reference again at
``approach_speed`` (a wall still there is touched gently and the cycle repeats); the monitor
is free once the clamp has caught up. Reaction ``stop``: the guard latches a COLLISION fault.

Invariant: whatever the inputs (NaN, ±inf), the reference returned is the requested one or
a finite clamp; a non-finite sample changes nothing.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass


class ContactState(enum.Enum):
    FREE = "free"  # no contact; the reference passes unchanged
    CONTACT = "contact"  # in contact: reference clamped and backing off, current bounded
    RECOVER = "recover"  # contact over: the clamp creeps back to the requested reference


class Detector(enum.Enum):
    SIGMA = "σ̂22"  # the L1 adaptive law's link-acceleration disturbance
    RESIDUAL = "momentum residual"


@dataclass(frozen=True)
class CollisionParams:
    """Detector and reaction settings (SI units; current in ‰)."""

    period_s: float
    motor_inertia_kg_m2: float  # J_m
    link_inertia_kg_m2: float  # nominal J_a
    spring_nm_per_rad: float  # K_f
    gravity_torque_nm: float  # nominal G0
    sigma_includes_gravity: bool  # σ̂22 carries the whole nominal gravity (L1-RRC without GC)
    compliant_override: bool = True  # after a contact RRC replaces the controller (L1-RRC)
    enabled: bool = True
    stop: bool = False  # reaction: latch a fault instead of complying
    detector: Detector = Detector.SIGMA  # build: σ̂22 for L1-RRC, the residual for RRC
    threshold_nm: float = 15.0
    confirm_cycles: int = 3  # the excess must last this many samples (a glitch does not)
    release_nm: float = 5.0
    min_load_ratio: float = 0.5  # ρ_min: free motion with this load is never a contact
    max_load_ratio: float = 1.5  # ρ_max
    filter_rad_s: float = 200.0  # low-pass of −J_a·σ̂22
    residual_gain_rad_s: float = 100.0  # K_o
    contact_current_permille: float = 300.0
    retreat_speed_rad_s: float = math.radians(20.0)
    max_retreat_rad: float = math.radians(15.0)
    release_time_s: float = 1.0
    approach_speed_rad_s: float = math.radians(10.0)


@dataclass(frozen=True, slots=True)
class CollisionStatus:
    """The monitor's view after one cycle."""

    state: ContactState
    torque_nm: float  # τ̂, the external link-side torque estimate (NaN: disabled)
    excess_nm: float  # how far τ̂ lies outside the band a load mismatch explains (≥ 0)
    detector: Detector
    q_d_requested_rad: float  # the reference before the reaction
    contacts: int  # contacts detected so far in the run
    compliant: bool  # RRC drives the motor (since the first contact)
    event: str | None  # a transition this cycle, in words (for the event log)

    @property
    def in_contact(self) -> bool:
        return self.state is ContactState.CONTACT


def _finite(x: float) -> bool:
    return math.isfinite(x)


class CollisionMonitor:
    """Per cycle: ``reference`` before the controller, ``update`` after it."""

    def __init__(self, params: CollisionParams) -> None:
        p = params
        self.p = p
        bandwidth = p.filter_rad_s if p.detector is Detector.SIGMA else p.residual_gain_rad_s
        self._a = math.exp(-p.filter_rad_s * p.period_s)  # σ̂ low-pass
        self._a_s = math.exp(-bandwidth * p.period_s)  # S low-pass, matched to τ̂'s lag
        self._lo = 1.0 - 1.0 / p.min_load_ratio  # ≤ 0
        self._hi = 1.0 - 1.0 / p.max_load_ratio  # ≥ 0
        self._retreat = p.retreat_speed_rad_s * p.period_s  # rad per cycle
        self._approach = p.approach_speed_rad_s * p.period_s
        self._release_cycles = max(1, round(p.release_time_s / p.period_s))
        # RRC (eq. 2) on the nominal plant: the compliant mode
        self._Kp = p.spring_nm_per_rad / p.link_inertia_kg_m2
        self._Kr = 4.0 / p.link_inertia_kg_m2
        self._Kv = 4.0 * math.sqrt(self._Kp)
        self.reset()

    def reset(self) -> None:
        self.state = ContactState.FREE
        self.contacts = 0
        self.compliant = False  # latched at the first contact (L1-RRC): RRC drives the motor
        self._tau = 0.0  # filtered σ̂ torque, or the residual
        self._s = 0.0  # filtered nominal net link torque S
        self._integral = 0.0
        self._p0: float | None = None
        self._q_eff: float | None = None  # the clamp (CONTACT) / the creeping reference
        self._q_contact = 0.0
        self._dir = 0.0  # +1: the contact resists motion towards +q
        self._calm = 0
        self._over = 0  # samples in a row with |excess| > threshold
        self._q_d_raw = 0.0
        self._q_d_out = 0.0

    # --- before the controller ------------------------------------------------------------
    def reference(self, q_d_rad: float) -> float:
        """The reference the controller gets this cycle (the requested one when free)."""
        self._q_d_raw = q_d_rad
        q_eff = self._q_eff
        out = q_d_rad
        if (
            self.state is not ContactState.FREE
            and q_eff is not None
            and (q_d_rad - q_eff) * self._dir > 0.0  # False for a NaN request
        ):
            out = q_eff  # the request points into the contact: hold at the clamp
        self._q_d_out = out
        return out

    # --- after the controller -------------------------------------------------------------
    def update(
        self,
        q_rad: float,
        theta_rad: float,
        dq_rad_s: float,
        sigma22: float,
        fresh: bool,
    ) -> CollisionStatus:
        """Detect, and advance the reaction, from this cycle's measurements and σ̂22."""
        p = self.p
        if not p.enabled:
            return CollisionStatus(
                self.state, math.nan, 0.0, p.detector, self._q_d_raw, 0, False, None
            )
        valid = fresh and _finite(q_rad) and _finite(theta_rad) and _finite(dq_rad_s)
        event: str | None = None
        excess = 0.0
        if valid:
            s_raw = p.spring_nm_per_rad * (theta_rad - q_rad) - p.gravity_torque_nm * math.sin(
                q_rad
            )
            if p.detector is Detector.SIGMA:
                raw = -p.link_inertia_kg_m2 * sigma22
                if p.sigma_includes_gravity:
                    raw -= p.gravity_torque_nm * math.sin(q_rad)
                if _finite(raw):
                    self._tau = self._a * self._tau + (1.0 - self._a) * raw
            else:
                self._residual(q_rad, dq_rad_s, s_raw)
            if _finite(s_raw):
                self._s = self._a_s * self._s + (1.0 - self._a_s) * s_raw
            excess = self._excess(self._tau)
            event = self._advance(q_rad, self._tau, excess)
        return CollisionStatus(
            self.state,
            self._tau,
            abs(excess),
            p.detector,
            self._q_d_raw,
            self.contacts,
            self.compliant,
            event,
        )

    def _residual(self, q: float, dq: float, s_raw: float) -> None:
        p = self.p
        mom = p.link_inertia_kg_m2 * dq
        if self._p0 is None:
            self._p0 = mom
        integral = self._integral + (s_raw - self._tau) * p.period_s  # r = −τ̂
        r_new = p.residual_gain_rad_s * (mom - self._p0 - integral)
        if _finite(r_new) and _finite(integral):
            self._integral = integral
            self._tau = -r_new

    def _excess(self, tau: float) -> float:
        """Signed amount by which τ̂ leaves the band a load mismatch explains (0 inside)."""
        a, b = self._s * self._lo, self._s * self._hi
        lo, hi = min(a, b), max(a, b)
        if tau > hi:
            return tau - hi
        if tau < lo:
            return tau - lo
        return 0.0

    def _advance(self, q: float, tau: float, excess: float) -> str | None:
        p = self.p
        self._over = self._over + 1 if abs(excess) > p.threshold_nm else 0
        if self.state is not ContactState.CONTACT and self._over >= p.confirm_cycles:
            return self._contact(q, tau)
        if self.state is ContactState.CONTACT:
            assert self._q_eff is not None
            if excess * self._dir > p.release_nm:
                if (self._q_contact - self._q_eff) * self._dir < p.max_retreat_rad:
                    self._q_eff -= self._dir * self._retreat
                self._calm = 0
            else:
                self._calm += 1
                if self._calm >= self._release_cycles:
                    self.state = ContactState.RECOVER
                    return (
                        f"collision over ({p.release_time_s:g} s without contact): "
                        f"approaching the reference at "
                        f"{math.degrees(p.approach_speed_rad_s):g}°/s"
                    )
            return None
        if self.state is ContactState.RECOVER:
            assert self._q_eff is not None
            gap = self._q_d_raw - self._q_eff
            if not _finite(gap):
                return None
            if gap * self._dir <= 0.0 or abs(gap) <= self._approach:
                self.state = ContactState.FREE
                self._q_eff = None
                return "collision reaction over: following the reference"
            self._q_eff += self._approach if gap > 0.0 else -self._approach
        return None

    def _contact(self, q: float, tau: float) -> str:
        p = self.p
        self.contacts += 1
        self._dir = 1.0 if tau > 0.0 else -1.0
        self._q_eff = self._q_contact = q
        self._calm = 0
        self.state = ContactState.CONTACT
        what = (
            f"collision at q = {math.degrees(q):.1f}°: link torque {tau:+.1f} N·m "
            f"({p.detector.value})"
        )
        if p.stop:
            return what
        mode = ""
        if p.compliant_override and not self.compliant:
            self.compliant = True
            mode = "; adaptive law off for the rest of the run (RRC drives the motor)"
        return (
            f"{what}; holding, backing off at {math.degrees(p.retreat_speed_rad_s):g}°/s, "
            f"current ≤ {p.contact_current_permille:g} ‰{mode}"
        )

    # --- the compliant mode ---------------------------------------------------------------
    def compliant_torque_nm(
        self, q_rad: float, theta_rad: float, dtheta_rad_s: float, dob_torque_nm: float
    ) -> float:
        """The compliant mode's motor torque: RRC (eq. 2) towards this cycle's reference.

        u = K_p(θ_d − θ) − K_v·θ̇ + K_r(G − K_f(θ − q)), θ_d = q_d + G/K_f, τ = J_m·u + τ̂_DOb,
        on the controller's own speed estimate and disturbance observer (which sees the
        torque actually sent). Non-finite inputs give a non-finite torque, which the current
        limiter turns into zero.
        """
        p = self.p
        grav = p.gravity_torque_nm * math.sin(q_rad)
        theta_d = self._q_d_out + grav / p.spring_nm_per_rad
        u = (
            self._Kp * (theta_d - theta_rad)
            - self._Kv * dtheta_rad_s
            + self._Kr * (grav - p.spring_nm_per_rad * (theta_rad - q_rad))
        )
        return p.motor_inertia_kg_m2 * u + dob_torque_nm

    @property
    def current_cap_permille(self) -> float | None:
        """The current limit the reaction imposes this cycle (None: no extra limit)."""
        if self.p.enabled and not self.p.stop and self.state is ContactState.CONTACT:
            return self.p.contact_current_permille
        return None
