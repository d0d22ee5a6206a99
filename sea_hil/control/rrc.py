"""Resonance-ratio control with gravity compensation (eq. 2); the DOb is in the base class."""

from __future__ import annotations

from sea_hil.control.base import Controller, NominalPlant, Timing
from sea_hil.control.design import RrcGains
from sea_hil.signals import Observation


def rrc_acceleration(
    gains: RrcGains, plant: NominalPlant, obs: Observation, dtheta: float
) -> float:
    """u = K_p(θ_d − θ) − K_v·θ̇ + K_r(G − K_f(θ − q)), θ_d = q_d + G/K_f (rad/s²)."""
    k_f = plant.spring_nm_per_rad
    grav = plant.gravity_nm(obs.q_rad)
    theta_d = obs.q_d_rad + grav / k_f
    return (
        gains.K_p * (theta_d - obs.theta_rad)
        - gains.K_v * dtheta
        + gains.K_r * (grav - k_f * (obs.theta_rad - obs.q_rad))
    )


class RrcController(Controller):
    """u = K_p(θ_d − θ) − K_v·θ̇ + K_r(G − K_f(θ − q)), θ_d = q_d + G/K_f.

    With a perfect DOb and nominal gravity the closed loop is q = ω⁴/(s+ω)⁴·q_d. A gravity
    mismatch leaves the static error 5·(G_nominal − G_true)/K_f.
    """

    name = "rrc"

    def __init__(self, plant: NominalPlant, timing: Timing) -> None:
        super().__init__(plant, timing)
        self.gains = RrcGains.from_plant(plant.link_inertia_kg_m2, plant.spring_nm_per_rad)

    def _reset_law(self, at: tuple[float, float] | None) -> None:
        pass  # memoryless: at rest at (q, θ) with q_d = q its command is already the holding one

    def _acceleration(
        self, obs: Observation, dq: float, dtheta: float
    ) -> tuple[float, float, float]:
        u = rrc_acceleration(self.gains, self.plant, obs, dtheta)
        return u, u, 0.0
