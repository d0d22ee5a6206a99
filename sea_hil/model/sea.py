"""The SEA plant: Spong's two-mass model (eq. 1) with gravity, friction, a wall and a current loop.

    J_a·q̈ = K_f(θ − q) − G(q) − τ_wall(q, q̇) − τ_ext
    J_m·θ̈ = K_t·i − f_m·θ̇ − τ_c·tanh(θ̇/ε) − K_f(θ − q)
    di/dt  = ω_c·(i_cmd − i)

Load model (a choice, see ARCHITECTURE.md, "Load model"): gravity G(q) = G0·(m/m0)·sin q with
q measured from hanging down, and the link inertia J_a scales the same way,
J_a = J_a0·(m/m0); with Table 1 the alternative J_a = J0 + m·l² would need a negative J0. The wall
is one-sided at q0: it pushes back with K_e·(q − q0) + D_e·q̇ (never pulling) while q > q0 when
approached from below, and the mirror image when the link starts above q0. Currents are in ‰ of
rated, K_t in N·m/‰.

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
        self.wall_present = True  # False: the wall is away (``ScheduledSeaModel`` switches it)
        self.external_torque_nm = 0.0  # extra link-side torque τ_ext, set by scenarios
        self.state = SeaState()

    def reset(self, state: SeaState) -> None:
        """Start from ``state``; a wall is approached from the side the link starts on."""
        self.state = state
        if self._q0 is not None:
            self._wall_side = 1.0 if state.q_rad <= self._q0 else -1.0

    def contact_torque_nm(self, q: float, dq: float) -> float:
        """Torque the wall exerts against the link's motion into it (≥ 0, N·m)."""
        if self._q0 is None or not self.wall_present:
            return 0.0
        pen = (q - self._q0) * self._wall_side
        if pen <= 0.0:
            return 0.0
        return max(0.0, self._Ke * pen + self._De * dq * self._wall_side)

    def _wall_link_torque(self, q: float, dq: float) -> float:
        """τ_wall of the link equation, signed along +q (subtracted from the link torque, N·m)."""
        return self._wall_side * self.contact_torque_nm(q, dq)

    def _coulomb_torque(self, dth: float) -> float:
        """Smoothed Coulomb friction on the motor, τ_c·tanh(θ̇/ε) (N·m)."""
        return self._tc * math.tanh(dth / self._eps)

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
        # Classic RK4 with its four stages written out: the equations of motion of the module
        # docstring, once per stage (a derivative function called 4·n times per period costs
        # as much as the arithmetic). Wall and Coulomb terms only when the plant has them.
        Kf, G, ext, Kt, fm = self._Kf, self._G, self.external_torque_nm, self._Kt, self._fm
        inv_Ja, inv_Jm, wc = self._inv_Ja, self._inv_Jm, self._wc
        wall = self._wall_link_torque if self._q0 is not None and self.wall_present else None
        coulomb = self._coulomb_torque if self._tc else None
        sin = math.sin
        u = current_cmd_permille
        h2 = 0.5 * h
        for _ in range(n):
            # stage 1 at (q, dq, th, dth, i): accelerations a1 (link), b1 (motor), di/dt c1
            spring = Kf * (th - q)
            link = spring - G * sin(q) - ext
            motor = Kt * i - fm * dth - spring
            if wall is not None:
                link -= wall(q, dq)
            if coulomb is not None:
                motor -= coulomb(dth)
            a1, b1, c1 = link * inv_Ja, motor * inv_Jm, wc * (u - i)
            # stage 2 at the midpoint along stage 1
            q2 = q + h2 * dq
            dq2 = dq + h2 * a1
            th2 = th + h2 * dth
            dth2 = dth + h2 * b1
            i2 = i + h2 * c1
            spring = Kf * (th2 - q2)
            link = spring - G * sin(q2) - ext
            motor = Kt * i2 - fm * dth2 - spring
            if wall is not None:
                link -= wall(q2, dq2)
            if coulomb is not None:
                motor -= coulomb(dth2)
            a2, b2, c2 = link * inv_Ja, motor * inv_Jm, wc * (u - i2)
            # stage 3 at the midpoint along stage 2
            q3 = q + h2 * dq2
            dq3 = dq + h2 * a2
            th3 = th + h2 * dth2
            dth3 = dth + h2 * b2
            i3 = i + h2 * c2
            spring = Kf * (th3 - q3)
            link = spring - G * sin(q3) - ext
            motor = Kt * i3 - fm * dth3 - spring
            if wall is not None:
                link -= wall(q3, dq3)
            if coulomb is not None:
                motor -= coulomb(dth3)
            a3, b3, c3 = link * inv_Ja, motor * inv_Jm, wc * (u - i3)
            # stage 4 at the end along stage 3
            q4 = q + h * dq3
            dq4 = dq + h * a3
            th4 = th + h * dth3
            dth4 = dth + h * b3
            i4 = i + h * c3
            spring = Kf * (th4 - q4)
            link = spring - G * sin(q4) - ext
            motor = Kt * i4 - fm * dth4 - spring
            if wall is not None:
                link -= wall(q4, dq4)
            if coulomb is not None:
                motor -= coulomb(dth4)
            a4, b4, c4 = link * inv_Ja, motor * inv_Jm, wc * (u - i4)
            c = h / 6.0
            q += c * (dq + 2 * dq2 + 2 * dq3 + dq4)
            dq += c * (a1 + 2 * a2 + 2 * a3 + a4)
            th += c * (dth + 2 * dth2 + 2 * dth3 + dth4)
            dth += c * (b1 + 2 * b2 + 2 * b3 + b4)
            i += c * (c1 + 2 * c2 + 2 * c3 + c4)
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
