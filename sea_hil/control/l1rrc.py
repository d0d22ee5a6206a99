"""L1-adaptive resonance-ratio control (eq. 7–17), with optional gravity compensation.

Per sample k (T_s = the control period):

1. x̃_k = x̂_k − x_k; d̂_k = M·x̃_k (eq. 14), held over [kT_s, (k+1)T_s);
   σ̂1 = d̂[3], σ̂2 = d̂[0:3].
2. u2_k = −C(s)·(σ̂1 + H_m⁻¹H_um·σ̂2 − K_g·q_d) (eq. 15), one 4-state filter discretised
   exactly (ZOH); it is strictly proper, so u2_k depends on inputs up to k−1.
3. u_k = −K·x_k + u2_k (+ u_g); the base class adds the DOb and scales by J_m.
4. State predictor (eq. 13), exact for held inputs:
   x̂_{k+1} = e^{A_m T_s}·x̂_k + Φ·(B_m·(u2_k + u_g) + d̂_k + d_g).

Gravity compensation (``gravity_compensation=True``, the paper's improved variant): the
nominal gravity G(q) is fed forward as in RRC, u_g = (K_p/K_f + K_r)·G(q) = 5G(q)/J_a, and
enters the predictor as a known link-side acceleration d_g = [0, −G(q)/J_a, 0, 0], so the
adaptation only has to learn what differs from the nominal load.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sea_hil.control import design
from sea_hil.control.base import Controller, NominalPlant, Timing
from sea_hil.errors import ConfigError
from sea_hil.signals import Estimates, Observation


@dataclass(frozen=True)
class L1Params:
    """Tuning of the adaptive law."""

    filter_T_s: float = 0.01  # T of D(s) = 1/(s(Ts+1)³), s
    adaptive_gain: float = 10.0  # K_a, 1/s; C(s)'s mean delay is 1/K_a
    gravity_compensation: bool = False


class L1RrcController(Controller):
    """L1-RRC: RRC state feedback plus a piecewise-constant adaptive law."""

    def __init__(self, plant: NominalPlant, timing: Timing, params: L1Params) -> None:
        super().__init__(plant, timing)
        if not design.lowpass_is_stable(params.filter_T_s, params.adaptive_gain):
            raise ConfigError(
                f"C(s) is unstable: K_a = {params.adaptive_gain} must be below "
                f"8/(9T) = {8 / (9 * params.filter_T_s):.4g} for T = {params.filter_T_s} s"
            )
        self.params = params
        self.name = "l1rrc-gc" if params.gravity_compensation else "l1rrc"
        J_a, K_f, T_s = plant.link_inertia_kg_m2, plant.spring_nm_per_rad, timing.period_s
        self.gains = design.RrcGains.from_plant(J_a, K_f)
        A_m, B_m, B_um = design.closed_loop(J_a, K_f)
        self._K = design.state_feedback(self.gains, K_f)[0]
        self.K_g = design.reference_gain(A_m, B_m)
        self._M = design.adaptation_matrix(A_m, T_s)
        self._Ad, self._Phi = design.zoh(A_m, np.eye(4), T_s)
        A_c, B_c, C_c = design.adaptive_filter(
            A_m, B_m, B_um, params.filter_T_s, params.adaptive_gain
        )
        self._Az, self._Bz = design.zoh(A_c, B_c, T_s)
        self._Cz = C_c[0]
        gc = params.gravity_compensation
        self._gc_gain = (self.gains.K_p / K_f + self.gains.K_r) if gc else 0.0
        self._inv_J_a = 1.0 / J_a
        self._x_hat = np.zeros(4)
        self._z = np.zeros(4)
        self._started = False
        self._sigma = np.zeros(4)

    def _reset_law(self) -> None:
        self._x_hat = np.zeros(4)
        self._z = np.zeros(4)
        self._sigma = np.zeros(4)
        self._started = False

    def _acceleration(
        self, obs: Observation, dq: float, dtheta: float
    ) -> tuple[float, float, float]:
        x = np.array([obs.q_rad, dq, obs.theta_rad, dtheta])
        if not self._started:
            self._x_hat = x.copy()
            self._started = True
        d = self._M @ (self._x_hat - x)
        self._sigma = d
        u2 = -float(self._Cz @ self._z)
        r = np.array([d[3] - self.K_g * obs.q_d_rad, d[0], d[1], d[2]])
        self._z = self._Az @ self._z + self._Bz @ r
        u1 = -float(self._K @ x)
        forcing = d.copy()
        u_g = 0.0
        if self._gc_gain:
            grav = self.plant.gravity_nm(obs.q_rad)
            u_g = self._gc_gain * grav
            forcing[1] -= grav * self._inv_J_a
        forcing[3] += u2 + u_g
        self._x_hat_k = self._x_hat
        self._x_hat = self._Ad @ self._x_hat + self._Phi @ forcing
        return u1 + u2 + u_g, u1, u2 + u_g

    def _estimates(
        self, dq: float, dtheta: float, tau_dob: float, u1: float, u2: float
    ) -> Estimates:
        d, xh = self._sigma, self._x_hat_k
        return Estimates(
            dq,
            dtheta,
            tau_dob,
            float(d[3]),
            (float(d[0]), float(d[1]), float(d[2])),
            (float(xh[0]), float(xh[1]), float(xh[2]), float(xh[3])),
            u1,
            u2,
        )
