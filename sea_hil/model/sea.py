"""The SEA plant: Spong's two-mass model (eq. 1) with gravity, friction, a wall and a current loop.

    J_a·q̈ = K_f(θ − q) − G(q) − τ_wall(q, q̇) − τ_ext
    J_m·θ̈ = K_t·i − f_m·θ̇ − τ_c·tanh(θ̇/ε) − K_f(θ − q)
    di/dt  = ω_c·(i_cmd − i)

Load model (a choice, see DESIGN.md): gravity G(q) = G0·(m/m0)·sin q with q measured from
hanging down, and the link inertia J_a scales the same way, J_a = J_a0·(m/m0); with Table 1 the
alternative J_a = J0 + m·l² would need a negative J0. The wall is one-sided at q0: it pushes back
with K_e·(q − q0) + D_e·q̇ (never pulling) while q > q0 when approached from below, and the
mirror image when the link starts above q0. Currents are in ‰ of rated, K_t in N·m/‰.

Integration: classic RK4 with ``substeps`` per control period (≥ 10 kHz by default); the
current command is held over the period (zero-order hold).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SeaParams:
    """Physical parameters of the true plant (SI; current in ‰)."""

    motor_inertia_kg_m2: float = 0.294
    nominal_link_inertia_kg_m2: float = 0.345
    spring_nm_per_rad: float = 125.478
    nominal_gravity_torque_nm: float = 8.856  # G0 at q = 90° with the nominal load
    nominal_load_kg: float = 1.5
    load_kg: float = 1.5
    torque_constant_nm_per_permille: float = 0.094
    viscous_friction_nm_s_per_rad: float = 4.082
    coulomb_friction_nm: float = 0.0
    coulomb_smoothing_rad_s: float = 0.01  # ε of tanh(θ̇/ε)
    current_loop_bandwidth_rad_s: float = 6000.0
    wall_position_rad: float | None = None
    wall_stiffness_nm_per_rad: float = 0.0
    wall_damping_nm_s_per_rad: float = 0.0

    @property
    def load_ratio(self) -> float:
        return self.load_kg / self.nominal_load_kg

    @property
    def link_inertia_kg_m2(self) -> float:
        return self.nominal_link_inertia_kg_m2 * self.load_ratio

    @property
    def gravity_torque_nm(self) -> float:
        return self.nominal_gravity_torque_nm * self.load_ratio


@dataclass(frozen=True, slots=True)
class SeaState:
    """Plant state: q, q̇ (link), θ, θ̇ (motor, link-referred), i (‰)."""

    q_rad: float = 0.0
    dq_rad_s: float = 0.0
    theta_rad: float = 0.0
    dtheta_rad_s: float = 0.0
    current_permille: float = 0.0


class SeaModel:
    """Integrates the plant one control period at a time."""

    def __init__(self, params: SeaParams, period_s: float, substeps: int = 10) -> None:
        if substeps < 1:
            raise ValueError("substeps must be ≥ 1")
        self.params = params
        self.period_s = period_s
        self.substeps = substeps
        self._h = period_s / substeps
        p = params
        self._inv_Ja = 1.0 / p.link_inertia_kg_m2
        self._inv_Jm = 1.0 / p.motor_inertia_kg_m2
        self._Kf = p.spring_nm_per_rad
        self._G = p.gravity_torque_nm
        self._Kt = p.torque_constant_nm_per_permille
        self._fm = p.viscous_friction_nm_s_per_rad
        self._tc = p.coulomb_friction_nm
        self._eps = p.coulomb_smoothing_rad_s
        self._wc = p.current_loop_bandwidth_rad_s
        self._q0 = p.wall_position_rad
        self._Ke = p.wall_stiffness_nm_per_rad
        self._De = p.wall_damping_nm_s_per_rad
        self._wall_side = 1.0
        self.external_torque_nm = 0.0  # extra link-side torque τ_ext, set by scenarios
        self.state = SeaState()

    def reset(self, state: SeaState) -> None:
        """Start from ``state``; a wall is approached from the side the link starts on."""
        self.state = state
        if self._q0 is not None:
            self._wall_side = 1.0 if state.q_rad <= self._q0 else -1.0

    def contact_torque_nm(self, q: float, dq: float) -> float:
        """Torque the wall exerts against the link's motion into it (≥ 0, N·m)."""
        if self._q0 is None:
            return 0.0
        pen = (q - self._q0) * self._wall_side
        if pen <= 0.0:
            return 0.0
        return max(0.0, self._Ke * pen + self._De * dq * self._wall_side)

    def _deriv(
        self, q: float, dq: float, th: float, dth: float, i: float, i_cmd: float
    ) -> tuple[float, float, float, float, float]:
        spring = self._Kf * (th - q)
        link = spring - self._G * math.sin(q) - self.external_torque_nm
        if self._q0 is not None:
            link -= self._wall_side * self.contact_torque_nm(q, dq)
        motor = self._Kt * i - self._fm * dth - spring
        if self._tc:
            motor -= self._tc * math.tanh(dth / self._eps)
        return dq, link * self._inv_Ja, dth, motor * self._inv_Jm, self._wc * (i_cmd - i)

    def step(self, current_cmd_permille: float, duration_s: float | None = None) -> SeaState:
        """Advance one control period (or ``duration_s``) with the current command held.

        A duration other than the period is split into RK4 steps no longer than the
        period's substep (used by the real-time emulator to integrate up to wall-clock time).
        """
        s = self.state
        q, dq, th, dth, i = s.q_rad, s.dq_rad_s, s.theta_rad, s.dtheta_rad_s, s.current_permille
        if duration_s is None:
            h, n = self._h, self.substeps
        else:
            if duration_s <= 0.0:
                return s
            n = max(1, math.ceil(duration_s / self._h - 1e-9))
            h = duration_s / n
        f = self._deriv
        u = current_cmd_permille
        for _ in range(n):
            k1 = f(q, dq, th, dth, i, u)
            k2 = f(
                q + 0.5 * h * k1[0],
                dq + 0.5 * h * k1[1],
                th + 0.5 * h * k1[2],
                dth + 0.5 * h * k1[3],
                i + 0.5 * h * k1[4],
                u,
            )
            k3 = f(
                q + 0.5 * h * k2[0],
                dq + 0.5 * h * k2[1],
                th + 0.5 * h * k2[2],
                dth + 0.5 * h * k2[3],
                i + 0.5 * h * k2[4],
                u,
            )
            k4 = f(q + h * k3[0], dq + h * k3[1], th + h * k3[2], dth + h * k3[3], i + h * k3[4], u)
            c = h / 6.0
            q += c * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            dq += c * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            th += c * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
            dth += c * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3])
            i += c * (k1[4] + 2 * k2[4] + 2 * k3[4] + k4[4])
        self.state = SeaState(q, dq, th, dth, i)
        return self.state

    def spring_torque_nm(self) -> float:
        """K_f·(θ − q) of the current state, N·m."""
        return self._Kf * (self.state.theta_rad - self.state.q_rad)

    def static_state(self, q_rad: float) -> SeaState:
        """Equilibrium at link position q with the motor holding the true gravity."""
        defl = self._G * math.sin(q_rad) / self._Kf
        spring = self._Kf * defl
        return SeaState(q_rad, 0.0, q_rad + defl, 0.0, spring / self._Kt)
