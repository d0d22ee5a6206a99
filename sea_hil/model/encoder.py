"""Encoder quantisation: what an absolute encoder of a given resolution reports."""

from __future__ import annotations

import math

TWO_PI = 2.0 * math.pi


def to_increments(angle_rad: float, increments_per_rev: int) -> int:
    """Position in increments (nearest count), as a CiA 402/406 device reports it.

    The arithmetic is the emulated devices' own (θ·(N/2π), then nearest integer), so ``sim``
    and a CAN run see bit-identical positions.
    """
    return round(angle_rad * (increments_per_rev / TWO_PI))


def to_rad(increments: int, increments_per_rev: int) -> float:
    """Angle in rad of a position in increments."""
    return increments * (TWO_PI / increments_per_rev)


def quantise(angle_rad: float, increments_per_rev: int) -> float:
    """The angle as seen through an encoder of this resolution."""
    return to_rad(to_increments(angle_rad, increments_per_rev), increments_per_rev)
