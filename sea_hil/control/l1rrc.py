"""L1-adaptive resonance-ratio control (eq. 7–17), with optional gravity compensation.

Per sample k (T_s = the control period):

1. x̃_k = x̂_k − x_k; d̂_k = M·x̃_k (eq. 14), held over [kT_s, (k+1)T_s);
   σ̂1 = d̂[3], σ̂2 = d̂[0:3].
2. u2_k = −C(s)·(σ̂1 + H_m⁻¹H_um·σ̂2 − K_g·q_d) (eq. 15), one 4-state filter discretised
   exactly (ZOH); it is strictly proper, so u2_k depends on inputs up to k−1.
3. u_k = −K·x_k + u2_k (+ u_g); the base class adds the DOb and scales by J_m.
4. State predictor (eq. 13), exact for held inputs:
   x̂_{k+1} = e^{A_m T_s}·x̂_k + Φ·(B_m·(u2_k + u_g) + d̂_k + d_g).

Steps 1–4 are linear in (x̃_k, x̂_k, z_k, x_k, q_d, G(q)), so they are folded at start-up into
one matrix (``sample_map``): the per-sample path is one 14 × 18 mat-vec.

An interval other than T_s (jittered or stalled samples: ``Controller.step``'s ``dt_s``) is
known only at the next sample; that step first redoes the previous one's propagation rows
(z_{k+1}, x̂_{k+1}: the filter's and the predictor's ZOH maps) for the interval that really
passed, from the stored input vector, then runs as usual. Within ±``LINEAR_SPAN`` of T_s the
rows are second order in δ = dt − T_s, R + δ·R' + ½δ²·R'' at T_s (precomputed and stacked:
one 24 × 18 mat-vec, no matrix exponential in the loop); ``linear_error`` measures what that
neglects against the exact map: ≤ 2.4·10⁻⁴ of the largest entry at δ = ±0.25·T_s, 1·10⁻⁵ at
±0.1·T_s (this plant, Table 1). Beyond (a stall) the map is exact for dt rounded to 1 µs
(``design.zoh_series``: ~0.1 ms, no scipy in the loop), cached (at most ``MAP_CACHE``). The
adaptation gain M stays the one of T_s (the interval d̂_k is held for is not known at k): x̃
then decays by (dt − T_s)/T_s less or more in one step, a first-order error that the next
sample corrects.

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
from sea_hil.control.design import Array
from sea_hil.control.rrc import rrc_acceleration
from sea_hil.errors import ConfigError
from sea_hil.signals import Estimates, Observation

# rows of the sample map W: d̂, u1, y, z_{k+1}, x̂_{k+1}; columns: x̃, x̂, z, x, q_d, G(q)
_D, _U1, _Y, _ZN, _XN = slice(0, 4), 4, 5, slice(6, 10), slice(10, 14)
_XT, _XH, _Z, _X, _QD, _G = slice(0, 4), slice(4, 8), slice(8, 12), slice(12, 16), 16, 17
_PROPAGATE = slice(6, 14)  # the rows of z_{k+1} and x̂_{k+1}
MAP_CACHE = 512  # exact propagation maps kept for intervals beyond LINEAR_SPAN (1 µs apart)
LINEAR_SPAN = 0.25  # |dt − T_s| ≤ 0.25·T_s: second-order rows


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
            bound = design.adaptive_gain_bound(params.filter_T_s)
            raise ConfigError(
                f"C(s) is unstable: K_a = {params.adaptive_gain} must be below "
                f"8/(9T) = {bound:.4g} for T = {params.filter_T_s} s"
            )
        self.params = params
        self.name = "l1rrc-gc" if params.gravity_compensation else "l1rrc"
        J_a, K_f, T_s = plant.link_inertia_kg_m2, plant.spring_nm_per_rad, timing.period_s
        self.gains = design.RrcGains.from_plant(J_a, K_f)
        A_m, B_m, B_um = design.closed_loop(J_a, K_f)
        self.K_g = design.reference_gain(A_m, B_m)
        A_c, B_c, C_c = design.adaptive_filter(
            A_m, B_m, B_um, params.filter_T_s, params.adaptive_gain
        )
        gc = params.gravity_compensation
        self._gc_gain = (self.gains.K_p / K_f + self.gains.K_r) if gc else 0.0
        # known gravity input of the predictor, per N·m of G(q): −G/J_a on q̈, u_g on θ̈
        gravity_input = np.array([0.0, -1.0 / J_a, 0.0, self._gc_gain]) if gc else np.zeros(4)
        predictor = design.zoh(A_m, np.eye(4), T_s)
        self._phi = predictor[1]  # Φ of the predictor (for ``_equilibrium``)
        K, M = design.state_feedback(self.gains, K_f), design.adaptation_matrix(A_m, T_s)

        def map_for(dt_s: float) -> Array:  # in the loop: numpy's series, not scipy's expm
            return sample_map(K, self.K_g, M, design.zoh_series(A_m, np.eye(4), dt_s),
                              design.zoh_series(A_c, B_c, dt_s), C_c, gravity_input)  # fmt: skip

        self._map_for = map_for
        self._W = sample_map(K, self.K_g, M, predictor, design.zoh(A_c, B_c, T_s), C_c,
                             gravity_input)  # fmt: skip
        self._propagation: dict[int, Array] = {}  # dt in µs → rows _PROPAGATE of W(dt)
        h = 1e-2 * T_s
        r0, rp, rm = self._W[_PROPAGATE], map_for(T_s + h)[_PROPAGATE], map_for(T_s - h)[_PROPAGATE]
        # R, R', R''/2 stacked: one 24 × 18 mat-vec gives all three terms
        self._taylor = np.vstack([r0, (rp - rm) / (2 * h), (rp - 2 * r0 + rm) / (2 * h * h)])
        self._span_s = LINEAR_SPAN * T_s
        self._v_prev: Array | None = None  # the previous step's input vector
        self._x_hat: tuple[float, ...] = (0.0,) * 4
        self._z: tuple[float, ...] = (0.0,) * 4
        self._started = False
        self._sigma: tuple[float, ...] = (0.0,) * 4
        self._x_hat_k: tuple[float, ...] = (0.0,) * 4

    def _reset_law(self, at: tuple[float, float] | None) -> None:
        self._v_prev = None
        self._x_hat = (0.0,) * 4
        self._z = (0.0,) * 4
        self._sigma = (0.0,) * 4
        self._started = False
        if at is not None:
            self._x_hat, self._z, self._sigma = self._equilibrium(*at)
            self._started = True

    def _frozen_acceleration(
        self, obs: Observation, dq: float, dtheta: float
    ) -> tuple[float, float, float]:
        """Frozen: RRC (eq. 2) with the nominal gravity; x̂, z, d̂ are not advanced."""
        u = rrc_acceleration(self.gains, self.plant, obs, dtheta)
        return u, u, 0.0

    def _resume_law(self, obs: Observation) -> None:
        """Resume from the adaptive state's equilibrium at the measured (q, θ): u2 starts at
        the value that holds the link there, so the command does not jump and nothing the
        law would have integrated while frozen is carried over (nor the pre-freeze input
        vector: this sample's interval is not re-propagated)."""
        self._v_prev = None
        self._x_hat, self._z, self._sigma = self._equilibrium(obs.q_rad, obs.theta_rad)
        self._started = True

    def _equilibrium(
        self, q: float, theta: float
    ) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """(x̂, z, d̂) at rest at x = (q, 0, θ, 0) with q_d = q held and a zero command u (the
        DOb holds the spring torque), so the adaptive part starts at its holding value
        instead of learning the load again.

        With x held, x̂_{k+1} = A_d·x + Φ(g·G − e₃·y) depends on y alone, and any constant y
        is a fixed point of the adaptive loop (d̂ absorbs it); u = 0 fixes y = u1 + u_g.
        """
        W = self._W
        x = np.array([q, 0.0, theta, 0.0])
        grav = self.plant.gravity_nm(q) if self._gc_gain else 0.0
        y = float(W[_U1, _X] @ x) + self._gc_gain * grav
        phi_e3 = self._phi[:, 3]
        x_hat = W[_XN, _XH] @ x + W[_XN, _G] * grav - phi_e3 * y
        x_err = x_hat - x
        sigma = W[_D, _XT] @ x_err
        z = np.linalg.solve(np.eye(4) - W[_ZN, _Z], W[_ZN, _XT] @ x_err + W[_ZN, _QD] * q)
        return tuple(x_hat.tolist()), tuple(z.tolist()), tuple(sigma.tolist())

    def _acceleration(
        self, obs: Observation, dq: float, dtheta: float
    ) -> tuple[float, float, float]:
        x = (obs.q_rad, dq, obs.theta_rad, dtheta)
        if not self._started:
            self._x_hat = x
            self._started = True
        elif self.step_dt_s is not None and self._v_prev is not None:
            self._repropagate(self.step_dt_s, self._v_prev)
        x_hat = self._x_hat
        error = (x_hat[0] - x[0], x_hat[1] - x[1], x_hat[2] - x[2], x_hat[3] - x[3])
        grav = self.plant.gravity_nm(obs.q_rad) if self._gc_gain else 0.0
        v = np.array((*error, *x_hat, *self._z, *x, obs.q_d_rad, grav))
        self._v_prev = v
        out = (self._W @ v).tolist()
        self._sigma = tuple(out[0:4])
        u1, u2 = out[4], -out[5]
        self._z = tuple(out[6:10])
        self._x_hat_k, self._x_hat = x_hat, tuple(out[10:14])
        u_g = self._gc_gain * grav
        return u1 + u2 + u_g, u1, u2 + u_g

    def linear_error(self, delta_s: float) -> float:
        """Largest relative error of the second-order rows against the exact map at
        dt = T_s + ``delta_s`` (max-norm of the row difference over the rows' norm)."""
        exact = self._map_for(self.timing.period_s + delta_s)[_PROPAGATE]
        t = self._taylor
        approx = t[0:8] + delta_s * (t[8:16] + delta_s * t[16:24])
        return float(np.abs(exact - approx).max() / np.abs(exact).max())

    def _repropagate(self, dt_s: float, v_prev: Array) -> None:
        """z and x̂ of this sample, propagated from the previous one over ``dt_s`` (s)."""
        delta = dt_s - self.timing.period_s
        if abs(delta) <= self._span_s:
            t = self._taylor @ v_prev
            out = (t[0:8] + delta * (t[8:16] + delta * t[16:24])).tolist()
            self._z, self._x_hat = tuple(out[0:4]), tuple(out[4:8])
            return
        key = max(1, round(dt_s * 1e6))
        rows = self._propagation.get(key)
        if rows is None:
            if len(self._propagation) >= MAP_CACHE:
                self._propagation.clear()
            rows = self._propagation[key] = self._map_for(key * 1e-6)[_PROPAGATE]
        out = (rows @ v_prev).tolist()
        self._z, self._x_hat = tuple(out[0:4]), tuple(out[4:8])

    def _estimates(
        self, dq: float, dtheta: float, tau_dob: float, u1: float, u2: float
    ) -> Estimates:
        d, xh = self._sigma, self._x_hat_k
        return Estimates(dq, dtheta, tau_dob, d[3], (d[0], d[1], d[2]),
                         (xh[0], xh[1], xh[2], xh[3]), u1, u2)  # fmt: skip


def sample_map(
    K: Array,
    K_g: float,
    M: Array,
    predictor: tuple[Array, Array],
    filter_: tuple[Array, Array],
    C_z: Array,
    gravity_input: Array,
) -> Array:
    """Steps 1–4 of one sample as a single matrix W (14 × 18), built once.

    ``W @ [x̃_k, x̂_k, z_k, x_k, q_d, G(q)]`` gives ``[d̂_k, u1_k, y_k, z_{k+1}, x̂_{k+1}]``
    with u2_k = −y_k (before gravity compensation) and
        d̂_k     = M·x̃_k
        u1_k    = −K·x_k
        y_k     = C_z·z_k
        z_{k+1} = A_z·z_k + B_z·(P·d̂_k − e₀·K_g·q_d),  r = P·d̂ = [d̂3, d̂0, d̂1, d̂2]
        x̂_{k+1} = A_d·x̂_k + Φ·(d̂_k − e₃·y_k + g·G(q))
    where g = [0, −1/J_a, 0, K_gc] is the known gravity input (zero without gravity
    compensation). One small mat-vec per sample instead of six.
    """
    A_d, Phi = predictor
    A_z, B_z = filter_
    P = np.zeros((4, 4))  # r = P·d̂ = [d̂3, d̂0, d̂1, d̂2]
    P[0, 3] = P[1, 0] = P[2, 1] = P[3, 2] = 1.0
    W = np.zeros((14, 18))
    W[_D, _XT] = M
    W[_U1, _X] = -K[0]
    W[_Y, _Z] = C_z[0]
    W[_ZN, _XT] = B_z @ P @ M
    W[_ZN, _Z] = A_z
    W[_ZN, _QD] = -K_g * B_z[:, 0]
    W[_XN, _XT] = Phi @ M
    W[_XN, _XH] = A_d
    W[_XN, _Z] = -np.outer(Phi[:, 3], C_z[0])
    W[_XN, _G] = Phi @ gravity_input
    return W
