"""Position scale of an encoder: increments ↔ radians, written once for every side.

The hosts decode positions and velocities with it, the emulated devices encode with it and the
simulator quantises with it, so ``sim`` and a lockstep CAN run see bit-identical positions:
θ·(N/2π) then the nearest integer on the device, increments·(2π/N) on the host. Imports only
the standard library (no python-can), so the simulation model may use it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True, slots=True)
class PositionScale:
    """``increments_per_rev`` increments per revolution (CiA 402 0x608F, CiA 406 0x6001)."""

    increments_per_rev: int
    inc_per_rad: float = field(init=False, repr=False)  # N / 2π
    rad_per_inc: float = field(init=False, repr=False)  # 2π / N

    def __post_init__(self) -> None:
        if self.increments_per_rev <= 0:
            raise ValueError("increments_per_rev must be positive")
        object.__setattr__(self, "inc_per_rad", self.increments_per_rev / TWO_PI)
        object.__setattr__(self, "rad_per_inc", TWO_PI / self.increments_per_rev)

    def counts(self, rad: float) -> float:
        """An angle (rad) or speed (rad/s) in increments (/s), not yet rounded or saturated."""
        return rad * self.inc_per_rad

    def to_increments(self, angle_rad: float) -> int:
        """Position in increments (nearest count), as a device reports it (no 32-bit wrap)."""
        return round(self.counts(angle_rad))

    def to_rad(self, increments: int) -> float:
        """Increments (/s) as rad (rad/s)."""
        return increments * self.rad_per_inc

    def quantise(self, angle_rad: float) -> float:
        """The angle as seen through an encoder of this resolution, rad."""
        return self.to_rad(self.to_increments(angle_rad))
