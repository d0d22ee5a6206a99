"""The one controller interface and what every SEA controller shares.

``Controller.step`` is the public method; each law fills the narrow hook ``_acceleration``,
which turns the estimated state into a motor acceleration u (rad/s²). The base class turns
u into torque through the disturbance observer: τ_m = J_m·u + τ̂_DOb.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import deque
from dataclasses import dataclass, field

from sea_hil.control.estimators import (
    DisturbanceObserver,
    EstimatorSpec,
    SpeedEstimator,
    make_estimator,
)
from sea_hil.signals import Estimates, Observation, TorqueRequest

NAN = math.nan


@dataclass(frozen=True)
class NominalPlant:
    """The plant the controller is designed for (paper Table 1, nominal load)."""

    motor_inertia_kg_m2: float  # J_m
    link_inertia_kg_m2: float  # J_a with the nominal load
    spring_nm_per_rad: float  # K_f
    gravity_torque_nm: float  # G0: gravity torque at q = 90° with the nominal load

    def gravity_nm(self, q_rad: float) -> float:
        """Nominal gravity G(q) = G0·sin q, q measured from hanging down (N·m)."""
        return self.gravity_torque_nm * math.sin(q_rad)


@dataclass(frozen=True)
class Timing:
    """Sampling of the controller and the delay of the drive path."""

    period_s: float = 0.001  # T_s, s
    dob_bandwidth_rad_s: float = 500.0  # g_ob
    estimator: EstimatorSpec = field(default_factory=EstimatorSpec)  # speeds (estimators.py)
    actuation_delay_cycles: int = 1  # a command computed at k acts over [k+1, k+2)


class Controller(ABC):
    """A discrete-time SEA position controller running at ``timing.period_s``."""

    name = "controller"

    def __init__(self, plant: NominalPlant, timing: Timing) -> None:
        self.plant = plant
        self.timing = timing
        self.speeds: SpeedEstimator = make_estimator(
            timing.estimator,
            timing.period_s,
            plant.motor_inertia_kg_m2,
            plant.link_inertia_kg_m2,
            plant.spring_nm_per_rad,
            plant.gravity_torque_nm,
        )
        self._dob = DisturbanceObserver(
            plant.motor_inertia_kg_m2, timing.dob_bandwidth_rad_s, timing.period_s
        )
        self._period_ns = round(timing.period_s * 1e9)
        self._prev_t_ns: int | None = None
        self.step_dt_s: float | None = None  # this step's interval (``step``), for the laws
        self._torque_history: deque[float] = deque(
            [0.0] * timing.actuation_delay_cycles, maxlen=timing.actuation_delay_cycles or None
        )
        self._last = Estimates(0.0, 0.0, 0.0, NAN, (NAN, NAN, NAN), (NAN, NAN, NAN, NAN), 0.0, 0.0)
        self.frozen = False  # ``freeze``: the non-adaptive part drives, the law's state kept
        self._resume_pending = False

    def reset(self, at: tuple[float, float] | None = None) -> None:
        """Forget all history, as at power-up (``at`` None).

        ``at`` = the measured (q, θ), rad, of a link at rest: start there, holding it with
        the reference q_d = q: speeds zero, the DOb at the spring torque K_f·(θ − q) (what
        holds the motor at rest; also taken as the torque that acted until now, which a brake
        or the last commands supplied), the law's own state at its equilibrium.
        """
        self.speeds.reset(at)
        spring_nm = 0.0 if at is None else self.plant.spring_nm_per_rad * (at[1] - at[0])
        self._dob.reset(spring_nm)
        self._prev_t_ns = None
        n = self.timing.actuation_delay_cycles
        self._torque_history = deque([spring_nm] * n, maxlen=n or None)
        self._reset_law(at)
        self.frozen = self._resume_pending = False

    def freeze(self) -> None:
        """Hold the law's own (adaptive) state; until ``resume`` the non-adaptive part
        (``_frozen_acceleration``) drives the motor. The speed estimates and DOb run on."""
        self.frozen, self._resume_pending = True, False

    def resume(self) -> None:
        """Back to the full law at the next sample, re-initialised there (no jump, no windup)."""
        if self.frozen:
            self.frozen, self._resume_pending = False, True

    def step(self, obs: Observation, dt_s: float | None = None) -> TorqueRequest:
        """One control period: observation at sample k → motor torque command (N·m).

        ``dt_s``: the time since the previous step when it is not the period (jittered or
        stalled samples, s; ``ControlCycle`` computes it once per cycle); None: T_s. The
        speed estimator integrates over the time since the last fresh sample (``obs.t_ns``).
        """
        self.step_dt_s = dt_s
        # The speed sample covers [k−1, k]; the torque that acted then was sent
        # actuation_delay_cycles before the last one.
        if self._torque_history.maxlen:
            acted = self._torque_history[0]
            self._torque_history.append(obs.last_torque_nm)
        else:
            acted = obs.last_torque_nm
        if obs.fresh or self._prev_t_ns is None:
            dt_s = None
            if self._prev_t_ns is not None and obs.t_ns - self._prev_t_ns != self._period_ns:
                dt_s = max(obs.t_ns - self._prev_t_ns, 1) * 1e-9  # a late or early sample
            self._prev_t_ns = obs.t_ns
            dq, dtheta = self.speeds.update(obs.q_rad, obs.theta_rad, acted, dt_s)
        else:  # no new sample: keep the speed estimates, and the time of the last sample
            dq, dtheta = self._last.dq_rad_s, self._last.dtheta_rad_s
        tau_dob = self._dob.update(acted, dtheta, dt_s)
        if self._resume_pending:
            self._resume_pending = False
            self._resume_law(obs)
        if self.frozen:
            u, u1, u2 = self._frozen_acceleration(obs, dq, dtheta)
        else:
            u, u1, u2 = self._acceleration(obs, dq, dtheta)
        self._last = self._estimates(dq, dtheta, tau_dob, u1, u2)
        return TorqueRequest(self.plant.motor_inertia_kg_m2 * u + tau_dob)

    def estimates(self) -> Estimates:
        """Internal signals after the last ``step``, for logging."""
        return self._last

    @abstractmethod
    def _acceleration(
        self, obs: Observation, dq: float, dtheta: float
    ) -> tuple[float, float, float]:
        """Motor acceleration (u, u1, u2) in rad/s² for this sample."""

    def _frozen_acceleration(
        self, obs: Observation, dq: float, dtheta: float
    ) -> tuple[float, float, float]:
        """The non-adaptive part while frozen (a memoryless law: the law itself)."""
        return self._acceleration(obs, dq, dtheta)

    def _resume_law(self, obs: Observation) -> None:  # noqa: B027 (optional hook)
        """Re-initialise the law's own state on resuming (a memoryless law: nothing)."""

    @abstractmethod
    def _reset_law(self, at: tuple[float, float] | None) -> None:
        """Reset the law's own state: cold, or at rest at ``at`` = (q, θ) holding q_d = q."""

    def _estimates(
        self, dq: float, dtheta: float, tau_dob: float, u1: float, u2: float
    ) -> Estimates:
        return Estimates(dq, dtheta, tau_dob, NAN, (NAN, NAN, NAN), (NAN, NAN, NAN, NAN), u1, u2)
