"""One control cycle, the same offline (``sim``) and over CAN (``run``).

read (positions, current) ─► Observation ─► Controller.step ─► Guard.apply ─► CycleRecord.
No I/O here: the caller gets the sample and sends the SafeCommand.
"""

from __future__ import annotations

from dataclasses import dataclass

from sea_hil.control.base import Controller
from sea_hil.safety.guard import Guard, Health, SafeCommand
from sea_hil.signals import Estimates, Observation
from sea_hil.trajectory import Reference

HEALTHY = Health()


@dataclass(frozen=True, slots=True)
class CycleRecord:
    """Everything one cycle produced; what the recorder logs and the metrics read."""

    cycle: int
    t_ns: int  # sample time, ns since the start of the run
    q_rad: float  # measured link position
    theta_rad: float  # measured motor position
    q_d_rad: float  # reference
    current_meas_permille: float  # measured motor current
    torque_request_nm: float  # the controller's command before limits
    spring_torque_nm: float  # K_f·(θ − q) from the measured positions
    fresh: bool  # feedback for this cycle arrived
    estimates: Estimates
    safe: SafeCommand

    @property
    def current_cmd_permille(self) -> float:
        return self.safe.current_permille


class ControlCycle:
    """Controller plus guard plus reference, stepped once per sample."""

    def __init__(
        self,
        controller: Controller,
        guard: Guard,
        reference: Reference,
        period_ns: int,
        spring_nm_per_rad: float,
    ) -> None:
        self.controller = controller
        self.guard = guard
        self.reference = reference
        self.period_ns = period_ns
        self._kf = spring_nm_per_rad
        self._last_torque = 0.0
        self._held: tuple[float, float] = (0.0, 0.0)

    def reset(self) -> None:
        self.controller.reset()
        self.guard.reset()
        self._last_torque = 0.0

    def step(
        self,
        k: int,
        q_rad: float,
        theta_rad: float,
        current_permille: float,
        health: Health = HEALTHY,
    ) -> CycleRecord:
        """Cycle k at t = k·period; stale feedback (``health.fresh`` False) holds the last one."""
        t_ns = k * self.period_ns
        if health.fresh:
            self._held = (q_rad, theta_rad)
        else:
            q_rad, theta_rad = self._held
        q_d = self.reference(t_ns * 1e-9)
        obs = Observation(
            t_ns, q_rad, theta_rad, q_d, current_permille, self._last_torque, health.fresh
        )
        cmd = self.controller.step(obs)
        safe = self.guard.apply(cmd, obs, health)
        self._last_torque = safe.torque_nm
        return CycleRecord(
            k,
            t_ns,
            q_rad,
            theta_rad,
            q_d,
            current_permille,
            cmd.torque_nm,
            self._kf * (theta_rad - q_rad),
            health.fresh,
            self.controller.estimates(),
            safe,
        )
