"""Collision detection and reaction on the link side (stdlib only).

Why: with integral action (C(0) = 1) the L1 loop reads a wall's push as a disturbance to
cancel and pushes ever harder; against a stiff wall it goes unstable (ARCHITECTURE.md,
"Walls"). So on contact the controller is frozen (``Controller.freeze``: its adaptive state
kept, its non-adaptive RRC part drives the motor), the reference is clamped at the contact
and the current is bounded; once the contact is over the controller resumes
(``Controller.resume``) and the clamp creeps back to the requested reference.

Detector (one for every controller; it reads positions and the link speed only, so it
works while the controller is frozen). The link equation with the true load ρ·m0 and an
external torque τ_c (> 0 resists motion towards +q, like a wall above):

    Y = K_f(θ − q) = ρ·φ + τ_c,    φ = J_a·q̈ + G0·sin q   (nominal J_a, G0)

Both sides pass through the same low-pass K_o/(s + K_o); J_a·q̈ is taken from the momentum
(φ_f = K_o·J_a·(q̇ − q̇_f) + (G0 sin q)_f), so no acceleration is differentiated.

- Payload: ρ̂ by exponentially weighted least squares of Y_f on φ_f (time constant
  ``payload_time_constant_s``), with a prior ρ = 1 of weight ``prior_weight_nm2``:
  ρ̂ = (ΣφY + ε)/(Σφ² + ε), clamped to [ρ_min, ρ_max]; m̂ = ρ̂·m0 is logged. Its
  uncertainty is w = W0·ε/(Σφ² + ε), W0 = max(ρ_max − 1, 1 − ρ_min): for any true ρ in
  the range |ρ − ρ̂| ≤ w (exactly, without noise).
- Contact torque: τ̂ = Y_f − ρ̂·φ_f. A payload in the range leaves |τ̂| ≤ w·|φ_f| + noise;
  a contact is |τ̂| more than ``threshold_nm`` beyond w·|φ_f| for ``confirm_cycles``
  samples in a row. Learning stops while |τ̂| exceeds half that (a suspect sample is not
  learned from) and while the reaction runs.
- Rate test: ρ̂ moves with time constant τ_ρ, so a link torque that grows faster than
  threshold/τ_ρ is not absorbed as payload: it is a contact. A payload is constant and
  follows φ (sin q) as the link moves; a contact appears in a few ms at one position.
- Direction test: a contact opposes motion (the link moved into it while τ̂ rose); a link
  that yields to the new torque (moves along it by more than ``yield_rad`` since τ̂ left
  the band) took on a load, as when a weight is hung on it: the payload estimate forgets
  what it learnt and learns the new load (w back to W0, so the band covers it meanwhile).
  Not while recovering from a contact: what the link does then is the reaction's doing.

Reaction ``comply`` (default): the controller is frozen; the reference is clamped,
one-sided, at the contact point and moved away from it at ``retreat_speed`` (at most
``max_retreat``) while τ̂ stays more than ``release_nm`` outside the band; the current limit
drops to ``contact_current_permille``. After ``release_time_s`` without contact the
controller resumes and the clamp follows the requested reference again at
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
    PAYLOAD = "payload-aware residual"  # Y_f − ρ̂·φ_f


@dataclass(frozen=True)
class CollisionParams:
    """Detector and reaction settings (SI units; current in ‰)."""

    period_s: float
    link_inertia_kg_m2: float  # nominal J_a
    spring_nm_per_rad: float  # K_f
    gravity_torque_nm: float  # nominal G0
    nominal_load_kg: float = 1.5  # m0 (m̂ = ρ̂·m0)
    enabled: bool = True
    stop: bool = False  # reaction: latch a fault instead of complying
    threshold_nm: float = 6.0
    confirm_cycles: int = 3  # the excess must last this many samples (a glitch does not)
    release_nm: float = 3.0
    min_load_ratio: float = 0.2  # ρ_min
    max_load_ratio: float = 5.0  # ρ_max
    residual_gain_rad_s: float = 100.0  # K_o
    payload_time_constant_s: float = 2.0  # τ_ρ
    prior_weight_nm2: float = 1.0  # ε, (N·m)²
    # the link yielding this far (1 mrad, 83 link increments) to a new torque makes it a load:
    # a link pressed on a stiff wall moves back by ≤ 0.6 mrad, one whose load changes by
    # ≥ 1 kg sags ≥ 1.7 mrad before the change is confirmed
    yield_rad: float = 1e-3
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
    excess_nm: float  # how far |τ̂| lies beyond the band a payload explains (≥ 0)
    detector: Detector
    q_d_requested_rad: float  # the reference before the reaction
    contacts: int  # contacts detected so far in the run
    payload_kg: float  # m̂, the payload estimate (NaN: disabled)
    event: str | None  # a transition this cycle, in words (for the event log)

    @property
    def in_contact(self) -> bool:
        return self.state is ContactState.CONTACT


def _finite(x: float) -> bool:
    return math.isfinite(x)


class PayloadResidual:
    """ρ̂ and τ̂ from (q, θ, q̇), per sample; see the module docstring."""

    def __init__(self, p: CollisionParams) -> None:
        self.p = p
        self._w0 = max(p.max_load_ratio - 1.0, 1.0 - p.min_load_ratio)
        self.reset()

    def reset(self) -> None:
        self._started = False
        self._v = self._y = self._g = 0.0  # low-passed q̇, K_f(θ − q), G0 sin q
        self._n = self._d = 0.0  # Σφ_f·Y_f, Σφ_f² (weighted)
        self.ratio = 1.0  # ρ̂
        self.torque_nm = 0.0  # τ̂
        self.band_nm = 0.0  # w·|φ_f|

    def relearn(self) -> None:
        """Forget the payload learnt so far (a load change): ρ̂ from the prior again."""
        self._n = self._d = 0.0
        self.ratio = 1.0

    def update(self, q: float, theta: float, dq: float, dt_s: float, learn: bool) -> None:
        """Advance by ``dt_s`` (the actual sample interval, s)."""
        p = self.p
        y = p.spring_nm_per_rad * (theta - q)
        g = p.gravity_torque_nm * math.sin(q)
        if not self._started:
            self._v, self._y, self._g, self._started = dq, y, g, True
        a = math.exp(-p.residual_gain_rad_s * dt_s)
        self._v = a * self._v + (1.0 - a) * dq
        self._y = a * self._y + (1.0 - a) * y
        self._g = a * self._g + (1.0 - a) * g
        phi = p.residual_gain_rad_s * p.link_inertia_kg_m2 * (dq - self._v) + self._g
        eps = p.prior_weight_nm2
        tau = self._y - self.ratio * phi
        w = self._w0 * eps / (self._d + eps)
        self.band_nm = w * abs(phi)
        if learn and abs(tau) <= 0.5 * p.threshold_nm + self.band_nm:
            b = math.exp(-dt_s / p.payload_time_constant_s)
            self._n = b * self._n + (1.0 - b) * phi * self._y
            self._d = b * self._d + (1.0 - b) * phi * phi
            rho = (self._n + eps) / (self._d + eps)
            self.ratio = min(max(rho, p.min_load_ratio), p.max_load_ratio)
        self.torque_nm = self._y - self.ratio * phi


class CollisionMonitor:
    """Per cycle: ``reference`` before the controller, ``update`` after it."""

    def __init__(self, params: CollisionParams) -> None:
        p = params
        self.p = p
        self._est = PayloadResidual(p)
        self._retreat_rad_s = p.retreat_speed_rad_s
        self._approach_rad_s = p.approach_speed_rad_s
        self.reset()

    def reset(self) -> None:
        self.state = ContactState.FREE
        self.contacts = 0
        self._est.reset()
        self._q_eff: float | None = None  # the clamp (CONTACT) / the creeping reference
        self._q_contact = 0.0
        self._dir = 0.0  # +1: the contact resists motion towards +q
        self._calm_s = 0.0
        self._over = 0  # samples in a row with the excess above the threshold
        self._q_onset: float | None = None  # q when τ̂ last lay within half the threshold
        self.yield_rad = 0.0  # how far the link moved along τ̂ since then (< 0: into it)
        self._q_d_raw = 0.0

    @property
    def payload_kg(self) -> float:
        """m̂ = ρ̂·m0, kg."""
        return self._est.ratio * self.p.nominal_load_kg

    # --- before the controller ------------------------------------------------------------
    def reference(self, q_d_rad: float) -> float:
        """The reference the controller gets this cycle (the requested one when free)."""
        self._q_d_raw = q_d_rad
        q_eff = self._q_eff
        if (
            self.state is not ContactState.FREE
            and q_eff is not None
            and (q_d_rad - q_eff) * self._dir > 0.0  # False for a NaN request
        ):
            return q_eff  # the request points into the contact: hold at the clamp
        return q_d_rad

    # --- after the controller -------------------------------------------------------------
    def update(
        self,
        q_rad: float,
        theta_rad: float,
        dq_rad_s: float,
        fresh: bool,
        dt_s: float | None = None,
    ) -> CollisionStatus:
        """Detect, and advance the reaction, from this cycle's measurements.

        ``dt_s``: the time since the previous sample, s (None: the period).
        """
        p = self.p
        if not p.enabled:
            return CollisionStatus(
                self.state, math.nan, 0.0, Detector.PAYLOAD, self._q_d_raw, 0, math.nan, None
            )
        dt = p.period_s if dt_s is None or not dt_s > 0.0 else dt_s
        valid = fresh and _finite(q_rad) and _finite(theta_rad) and _finite(dq_rad_s)
        event: str | None = None
        excess = 0.0
        est = self._est
        if valid:
            est.update(q_rad, theta_rad, dq_rad_s, dt, self.state is ContactState.FREE)
            excess = max(0.0, abs(est.torque_nm) - est.band_nm)
            event = self._advance(q_rad, est.torque_nm, excess, dt)
        return CollisionStatus(
            self.state,
            est.torque_nm,
            excess,
            Detector.PAYLOAD,
            self._q_d_raw,
            self.contacts,
            self.payload_kg,
            event,
        )

    def _advance(self, q: float, tau: float, excess: float, dt: float) -> str | None:
        p = self.p
        self._over = self._over + 1 if excess > p.threshold_nm else 0
        if excess <= 0.5 * p.threshold_nm or self._q_onset is None:
            self._q_onset = q
        self.yield_rad = (self._q_onset - q) * math.copysign(1.0, tau)  # > 0: along τ̂
        if self.state is not ContactState.CONTACT and self._over >= p.confirm_cycles:
            if self.yield_rad > p.yield_rad and self.state is ContactState.FREE:
                return self._load_change(q, tau)  # (after a contact: always a contact)
            return self._contact(q, tau)
        if self.state is ContactState.CONTACT:
            assert self._q_eff is not None
            if excess > p.release_nm and tau * self._dir > 0.0:
                if (self._q_contact - self._q_eff) * self._dir < p.max_retreat_rad:
                    self._q_eff -= self._dir * self._retreat_rad_s * dt
                self._calm_s = 0.0
            else:
                self._calm_s += dt
                if self._calm_s >= p.release_time_s - 1e-9:
                    self.state = ContactState.RECOVER
                    return (
                        f"collision over ({p.release_time_s:g} s without contact): "
                        f"controller resumed, approaching the reference at "
                        f"{math.degrees(p.approach_speed_rad_s):g}°/s"
                    )
            return None
        if self.state is ContactState.RECOVER:
            assert self._q_eff is not None
            gap = self._q_d_raw - self._q_eff
            step = self._approach_rad_s * dt
            if not _finite(gap):
                return None
            if gap * self._dir <= 0.0 or abs(gap) <= step:
                self.state = ContactState.FREE
                self._q_eff = None
                return "collision reaction over: following the reference"
            self._q_eff += step if gap > 0.0 else -step
        return None

    def _load_change(self, q: float, tau: float) -> str:
        """The link yielded to the new torque: a load, not a contact; relearn it."""
        self._over = 0
        self._q_onset = q
        self._est.relearn()
        return (
            f"load change at q = {math.degrees(q):.1f}°: link torque {tau:+.1f} N·m, "
            f"the link yields to it: no contact; learning the payload again"
        )

    def _contact(self, q: float, tau: float) -> str:
        p = self.p
        self.contacts += 1
        self._dir = 1.0 if tau > 0.0 else -1.0
        self._q_eff = self._q_contact = q
        self._calm_s = 0.0
        self.state = ContactState.CONTACT
        what = (
            f"collision at q = {math.degrees(q):.1f}°: link torque {tau:+.1f} N·m "
            f"(payload estimate {self.payload_kg:.2f} kg)"
        )
        if p.stop:
            return what
        return (
            f"{what}; controller frozen, holding, backing off at "
            f"{math.degrees(p.retreat_speed_rad_s):g}°/s, "
            f"current ≤ {p.contact_current_permille:g} ‰"
        )

    @property
    def current_cap_permille(self) -> float | None:
        """The current limit the reaction imposes this cycle (None: no extra limit)."""
        if self.p.enabled and not self.p.stop and self.state is ContactState.CONTACT:
            return self.p.contact_current_permille
        return None

    @property
    def freeze(self) -> bool:
        """The controller must be frozen now (in contact, reaction ``comply``)."""
        return self.p.enabled and not self.p.stop and self.state is ContactState.CONTACT
