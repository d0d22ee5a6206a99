"""Controller design: the paper's gains and matrices, computed once at start-up.

Pure math, no I/O. Every function returns plain numpy arrays or floats.

State vector x = [q, q̇, θ, θ̇] (rad, rad/s): link position, link speed, motor position and
motor speed (motor angle referred to the link side, no gear). The control input u is a motor
acceleration (rad/s²); the drive torque is τ_m = J_m·u + τ̂_DOb (N·m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class RrcGains:
    """Resonance-ratio control gains of eq. (2): K_p = K_f/J_a, K_r = 4/J_a, K_v = 4ω."""

    omega_rad_s: float  # ω = √(K_f/J_a), the quadruple closed-loop pole, rad/s
    K_p: float  # 1/s²
    K_r: float  # 1/(kg·m²)
    K_v: float  # 1/s

    @classmethod
    def from_plant(cls, link_inertia_kg_m2: float, spring_nm_per_rad: float) -> RrcGains:
        """Gains that place all four closed-loop poles at −ω (the paper's choice)."""
        omega = math.sqrt(spring_nm_per_rad / link_inertia_kg_m2)
        return cls(
            omega_rad_s=omega,
            K_p=spring_nm_per_rad / link_inertia_kg_m2,
            K_r=4.0 / link_inertia_kg_m2,
            K_v=4.0 * omega,
        )


def open_loop_matrices(link_inertia_kg_m2: float, spring_nm_per_rad: float) -> tuple[Array, Array]:
    """A and B_m of the DOb-compensated SEA (motor side is a double integrator of u)."""
    w2 = spring_nm_per_rad / link_inertia_kg_m2
    A = np.array(
        [[0.0, 1.0, 0.0, 0.0], [-w2, 0.0, w2, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]]
    )
    B_m = np.array([[0.0], [0.0], [0.0], [1.0]])
    return A, B_m


def state_feedback(gains: RrcGains, spring_nm_per_rad: float) -> Array:
    """K of eq. (9): u1 = −K·x reproduces RRC without its gravity terms."""
    krkf = gains.K_r * spring_nm_per_rad
    return np.array([[-krkf, 0.0, gains.K_p + krkf, gains.K_v]])


def closed_loop(link_inertia_kg_m2: float, spring_nm_per_rad: float) -> tuple[Array, Array, Array]:
    """A_m = A − B_m·K (eq. 10), B_m, and B_um (the three unmatched channels)."""
    A, B_m = open_loop_matrices(link_inertia_kg_m2, spring_nm_per_rad)
    gains = RrcGains.from_plant(link_inertia_kg_m2, spring_nm_per_rad)
    A_m = A - B_m @ state_feedback(gains, spring_nm_per_rad)
    B_um = np.vstack([np.eye(3), np.zeros((1, 3))])
    return A_m, B_m, B_um


OUTPUT = np.array([[1.0, 0.0, 0.0, 0.0]])  # c: the link position q is the controlled output


def reference_gain(A_m: Array, B_m: Array) -> float:
    """K_g = −(c·A_m⁻¹·B_m)⁻¹: makes the nominal DC gain from q_d to q equal to one."""
    return float(-1.0 / (OUTPUT @ np.linalg.solve(A_m, B_m))[0, 0])


def zoh(A: Array, B: Array, period_s: float) -> tuple[Array, Array]:
    """Exact zero-order-hold discretisation: (e^{AT}, ∫₀ᵀ e^{Aτ}dτ·B)."""
    n, m = A.shape[0], B.shape[1]
    block = np.zeros((n + m, n + m))
    block[:n, :n] = A
    block[:n, n:] = B
    e = scipy.linalg.expm(block * period_s)
    return e[:n, :n].copy(), e[:n, n:].copy()


def zoh_series(A: Array, B: Array, period_s: float, order: int = 10) -> tuple[Array, Array]:
    """``zoh`` by a Taylor series with scaling and squaring, in plain numpy: tens of µs
    instead of scipy's ms, for discretising in a control loop. The block is scaled to a norm
    ≤ 0.5 before the series (truncation ≤ 0.5^11/11! ≈ 10⁻¹⁰ relative), then squared back."""
    n, m = A.shape[0], B.shape[1]
    block = np.zeros((n + m, n + m))
    block[:n, :n] = A * period_s
    block[:n, n:] = B * period_s
    norm = float(np.abs(block).sum(axis=1).max())
    s = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    x = block / (2**s)
    e = np.eye(n + m)
    term = np.eye(n + m)
    for j in range(1, order + 1):
        term = term @ x / j
        e = e + term
    for _ in range(s):
        e = e @ e
    return e[:n, :n].copy(), e[:n, n:].copy()


def adaptation_matrix(A_m: Array, period_s: float) -> Array:
    """M with d̂ = M·x̃ (eq. 14): d̂ = −Φ(T_s)⁻¹·e^{A_m T_s}·x̃, Φ = A_m⁻¹(e^{A_m T_s} − I).

    d̂ is the disturbance in state coordinates; since [B_m B_um] is a permutation,
    σ̂1 = d̂[3] and σ̂2 = d̂[0:3].
    """
    n = A_m.shape[0]
    e = scipy.linalg.expm(A_m * period_s)
    phi = np.linalg.solve(A_m, e - np.eye(n))
    return np.asarray(-np.linalg.solve(phi, e), dtype=np.float64)


def lowpass_denominator(filter_T_s: float, adaptive_gain: float) -> Array:
    """Denominator of C(s) = K_a/(s(Ts+1)³ + K_a), highest power first."""
    T = filter_T_s
    return np.array([T**3, 3 * T**2, 3 * T, 1.0, adaptive_gain])


def adaptive_gain_bound(filter_T_s: float) -> float:
    """The stability rule of C(s): K_a < 8/(9T), 1/s (Routh–Hurwitz on s(Ts+1)³ + K_a)."""
    return 8.0 / (9.0 * filter_T_s)


def lowpass_is_stable(filter_T_s: float, adaptive_gain: float) -> bool:
    """C(s) is stable iff 0 < K_a < :func:`adaptive_gain_bound` (T)."""
    return 0.0 < adaptive_gain < adaptive_gain_bound(filter_T_s)


def transfer_numerator(A: Array, b: Array, c: Array) -> Array:
    """Numerator of c(sI − A)⁻¹b over det(sI − A), highest power first (length n+1).

    Uses det(sI − A + b·c) = det(sI − A)·(1 + c(sI − A)⁻¹b), so the numerator is
    poly(A − b·c) − poly(A); numpy only (scipy.signal costs most of a second to import).
    """
    return np.asarray(np.poly(A - b @ c) - np.poly(A), dtype=np.float64)


def unmatched_numerators(A_m: Array, B_m: Array, B_um: Array) -> Array:
    """Rows N_j(s)/N_m of H_m⁻¹(s)·H_um(s) as polynomials (4 coefficients, s³ first).

    H_m and every H_um,j share the denominator det(sI − A_m), so H_m⁻¹H_um,j = N_j/N_m; N_m is
    a constant (ω²) for this plant, which makes C·H_m⁻¹·H_um proper although H_m⁻¹ is not.
    """
    num_m = transfer_numerator(A_m, B_m, OUTPUT)
    tiny = 1e-9 * float(np.max(np.abs(num_m)))
    if np.any(np.abs(num_m[:-1]) > tiny):
        raise ValueError("H_m has zeros; C·H_m⁻¹·H_um would need a different realisation")
    rows = [transfer_numerator(A_m, B_um[:, [j]], OUTPUT)[-4:] / num_m[-1]
            for j in range(B_um.shape[1])]
    return np.array(rows)


def adaptive_filter(
    A_m: Array, B_m: Array, B_um: Array, filter_T_s: float, adaptive_gain: float
) -> tuple[Array, Array, Array]:
    """Continuous (A_c, B_c, C_c) of the u2 path of eq. (15), one 4-state realisation.

    Inputs r = [σ̂1 − K_g·q_d, σ̂21, σ̂22, σ̂23]; output y with u2 = −y:
    y = C(s)·r₀ + Σ_j C(s)·N_j(s)/N_m·r_j. All five transfer functions share the denominator
    of C(s) and have numerators of degree ≤ 3, so one observable-canonical form realises them
    all (equivalent to a four-state chain for C(s) with the derivatives read off its states).
    """
    den = lowpass_denominator(filter_T_s, adaptive_gain)
    a = den[1:] / den[0]  # monic: s⁴ + a3 s³ + a2 s² + a1 s + a0
    numerators = [np.array([0.0, 0.0, 0.0, adaptive_gain])]
    for row in unmatched_numerators(A_m, B_m, B_um):
        numerators.append(np.polymul(row, [adaptive_gain])[-4:])
    A_c = np.zeros((4, 4))
    A_c[:, 0] = -a
    A_c[:3, 1:] = np.eye(3)
    B_c = np.column_stack([num / den[0] for num in numerators])
    C_c = np.array([[1.0, 0.0, 0.0, 0.0]])
    return A_c, B_c, C_c
