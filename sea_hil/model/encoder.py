"""Encoder quantisation: what an absolute encoder of a given resolution reports.

The arithmetic is the drivers' own :class:`~drivers.scale.PositionScale` (the emulated devices
encode and the hosts decode with it), so ``sim`` and a CAN run see bit-identical positions.
"""

from __future__ import annotations

from functools import cache

from drivers.scale import PositionScale


@cache
def scale(increments_per_rev: int) -> PositionScale:
    """The position scale of ``increments_per_rev`` (one per resolution)."""
    return PositionScale(increments_per_rev)


def to_increments(angle_rad: float, increments_per_rev: int) -> int:
    """Position in increments (nearest count), as a CiA 402/406 device reports it."""
    return scale(increments_per_rev).to_increments(angle_rad)


def to_rad(increments: int, increments_per_rev: int) -> float:
    """Angle in rad of a position in increments."""
    return scale(increments_per_rev).to_rad(increments)


def quantise(angle_rad: float, increments_per_rev: int) -> float:
    """The angle as seen through an encoder of this resolution."""
    return scale(increments_per_rev).quantise(angle_rad)
