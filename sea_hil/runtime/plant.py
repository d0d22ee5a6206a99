"""The SEA model behind the emulated drive and encoder (their DrivePlant and EncoderPlant).

The emulated SEA has a holding brake: the plant is frozen (at rest, holding its own gravity)
while the drive is not powering the motor (``EmulatedDrive.powering``: OPERATION ENABLED,
QUICK STOP ACTIVE or a stop ramp), and integrates one control period per step otherwise. The
first SYNC at which the drive is enabled is the plant's t = 0, so a CAN run and ``sim`` start
from the same state.
"""

from __future__ import annotations

from collections.abc import Callable

from sea_hil.model.sea import SeaModel, SeaState
from sea_hil.sampling import SampleSchedule, SyncTimes

MAX_GAP_S = 2.0  # real time: never integrate more than this in one call (after a long stall)


class EmulatedSea:
    """Adapter from the drivers' plant protocols to :class:`SeaModel`."""

    def __init__(
        self, model: SeaModel, schedule: Callable[[], SampleSchedule] | None = None
    ) -> None:
        self.model = model
        # lockstep with timing faults: a SYNC's step is the interval to the schedule's next
        self._schedule = schedule
        self._syncs: SyncTimes | None = None
        self._last_sync_ns = 0
        self.period_ns = round(model.period_s * 1e9)
        self.t_ns = 0  # plant time since its t = 0 (real time)
        self.initial: SeaState = model.state
        self.command_permille = 0.0  # what the drive asks of the current loop
        self.steps = 0  # control periods integrated
        self.external_torque_nm = 0.0

    # --- DrivePlant --------------------------------------------------------------------------
    def motor_position_rad(self) -> float:
        return self.model.state.theta_rad

    def motor_velocity_rad_s(self) -> float:
        return self.model.state.dtheta_rad_s

    def current_permille(self) -> float:
        return self.model.state.current_permille

    def set_target_torque_permille(self, permille: float) -> None:
        self.command_permille = permille

    # --- EncoderPlant ------------------------------------------------------------------------
    def link_position_rad(self) -> float:
        return self.model.state.q_rad

    def link_velocity_rad_s(self) -> float:
        return self.model.state.dq_rad_s

    # --- time --------------------------------------------------------------------------------
    def advance(self, periods: int = 1) -> None:
        """Integrate ``periods`` control periods (SYNCs) with the command held; with a
        sample schedule, each up to the next SYNC's sample time."""
        self.model.external_torque_nm = self.external_torque_nm
        schedule = self._schedule
        if schedule is None:
            for _ in range(periods):
                self.model.step(self.command_permille)
            self.steps += periods
            self.t_ns = self.steps * self.period_ns
            return
        if self.steps == 0 or self._syncs is None:  # the plant's t = 0: the schedule's start
            self._syncs = schedule().sync_times()
            self._last_sync_ns = self._syncs.next_ns()
        for _ in range(periods):
            t = self._syncs.next_ns()
            gap = t - self._last_sync_ns
            self.model.step(self.command_permille, None if gap == self.period_ns else gap * 1e-9)
            self._last_sync_ns = t
        self.steps += periods
        self.t_ns = self._last_sync_ns

    def advance_to(self, t_ns: int) -> None:
        """Integrate up to ``t_ns`` after the plant's t = 0 (real time; fractional periods)."""
        self.model.external_torque_nm = self.external_torque_nm
        gap_s = (t_ns - self.t_ns) * 1e-9
        if gap_s > 0:
            self.model.step(self.command_permille, min(gap_s, MAX_GAP_S))
            self.t_ns = t_ns
            self.steps = t_ns // self.period_ns

    def hold(self, unpowered: bool = True) -> None:
        """Brake engaged: the link stays where it is, at rest; no current once unpowered."""
        s = self.model.state
        i = 0.0 if unpowered else s.current_permille
        self.model.state = SeaState(s.q_rad, 0.0, s.theta_rad, 0.0, i)

    def contact_torque_nm(self) -> float:
        s = self.model.state
        return self.model.contact_torque_nm(s.q_rad, s.dq_rad_s)
