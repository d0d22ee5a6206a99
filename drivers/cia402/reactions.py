"""Stop reactions of the emulated drive: option codes 0x605A–0x605E as torque ramps.

CiA 402 option codes name a deceleration (slow-down ramp, quick-stop ramp, current limit,
voltage limit). A torque drive has no velocity ramp: both ramps are the torque ramp, here
the torque slope 0x6087 (‰ of rated torque per second) stepped once per SYNC by the
communication cycle period 0x1006 (1 ms when 0x1006 is 0), or on the drive's clock when the
SYNCs stop (:data:`SYNC_LOST_CYCLES`); a stop "at the current or voltage limit" and "disable
drive function" (0) remove the torque at once.
"""

from __future__ import annotations

from dataclasses import dataclass

from drivers.cia402.objects import Obj
from drivers.cia402.state_machine import DriveState

DEFAULT_CYCLE_US = 1000  # ramp step when 0x1006 is 0 (not set by the master)
#: Without a SYNC for this many cycle periods (a lost master) the ramp runs on the drive's
#: own clock, one step per elapsed period, so a drive whose controller died still stops.
SYNC_LOST_CYCLES = 10

#: Option codes that ramp the torque down, per option object (the others: torque off at once).
RAMPING_OPTIONS: dict[int, frozenset[int]] = {
    Obj.QUICK_STOP_OPTION: frozenset({1, 2, 5, 6}),
    Obj.SHUTDOWN_OPTION: frozenset({1}),
    Obj.DISABLE_OPERATION_OPTION: frozenset({1}),
    Obj.HALT_OPTION: frozenset({1, 2}),
    Obj.FAULT_REACTION_OPTION: frozenset({1, 2}),
}


def ramps(option_object: int, option: int) -> bool:
    """True if ``option`` of ``option_object`` (0x605A..0x605E) ramps the torque down."""
    return option in RAMPING_OPTIONS[option_object]


def cycle_ns(cycle_us: int) -> int:
    """The ramp's step period, ns: 0x1006 (µs), 1 ms when it is 0."""
    return (cycle_us or DEFAULT_CYCLE_US) * 1000


def ramp_step_permille(slope_permille_s: int, cycle_us: int) -> float:
    """Torque removed per SYNC, ‰: slope (‰/s) × cycle period (µs, default 1 ms when 0)."""
    return slope_permille_s * cycle_ns(cycle_us) * 1e-9


@dataclass(slots=True)
class TorqueRamp:
    """A torque ramp to zero in progress; ``end_state`` is entered when it gets there."""

    torque_permille: float  # applied now, ‰ (signed)
    step_permille: float  # removed per SYNC, ‰ (> 0)
    end_state: DriveState | None  # None: stay in the present state (quick stop 5..8, halt)
    stepped_ns: int = 0  # device time of the last step

    def step(self) -> bool:
        """One SYNC: the torque goes toward zero by one step; True once it is zero."""
        magnitude = max(0.0, abs(self.torque_permille) - self.step_permille)
        self.torque_permille = magnitude if self.torque_permille > 0 else -magnitude
        if magnitude == 0.0:
            self.torque_permille = 0.0
        return magnitude == 0.0
