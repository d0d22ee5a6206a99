"""Plain values passed between the stages of one cycle.

SYNC k ─► Observation ─► Controller.step ─► TorqueRequest ─► safety ─► SafeCommand ─► drive.
All values are SI (rad, rad/s, N·m, s) except currents, which are in ‰ of the drive's rated
current, as on the CAN side.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Observation:
    """What the controller sees at the sample instant of cycle k."""

    t_ns: int  # sample time, ns since the start of the run
    q_rad: float  # link position, from the link encoder
    theta_rad: float  # motor position referred to the link side, from the drive
    q_d_rad: float  # link position reference at this sample
    current_permille: float = 0.0  # measured motor current, ‰ of rated
    last_torque_nm: float = 0.0  # torque sent in the previous cycle, after safety limits
    fresh: bool = True  # False when no new feedback arrived for this cycle


@dataclass(frozen=True, slots=True)
class TorqueRequest:
    """The controller's wish for the motor, before safety limits."""

    torque_nm: float  # motor torque τ_m, N·m


@dataclass(frozen=True, slots=True)
class Estimates:
    """Internal signals of a controller, for logging (NaN where a controller has none)."""

    dq_rad_s: float  # estimated link speed
    dtheta_rad_s: float  # estimated motor speed
    dob_torque_nm: float  # disturbance-observer output τ̂_DOb
    sigma1: float  # σ̂1, matched disturbance estimate, rad/s²
    sigma2: tuple[float, float, float]  # σ̂2 = (σ̂21, σ̂22, σ̂23)
    x_hat: tuple[float, float, float, float]  # state predictor x̂
    u1: float  # state-feedback part of u, rad/s²
    u2: float  # adaptive part of u, rad/s²
