"""Float → fixed-width integer conversions for PDO fields (nearest integer; NaN → 0)."""

from __future__ import annotations

import math

I16_MIN, I16_MAX = -(1 << 15), (1 << 15) - 1
I32_MIN, I32_MAX = -(1 << 31), (1 << 31) - 1


def saturate(value: float, low: int, high: int) -> int:
    """Nearest integer to ``value`` clamped to ``[low, high]``; NaN gives 0, ±inf a bound."""
    if math.isnan(value):
        return 0
    if value >= high:
        return high
    if value <= low:
        return low
    return round(value)


def saturate_i16(value: float) -> int:
    """``value`` as INTEGER16, saturating."""
    return saturate(value, I16_MIN, I16_MAX)


def saturate_i32(value: float) -> int:
    """``value`` as INTEGER32, saturating."""
    return saturate(value, I32_MIN, I32_MAX)


def wrap_i32(value: float) -> int:
    """``value`` as INTEGER32 wrapping modulo 2**32 (position counters); NaN/inf give 0."""
    if not math.isfinite(value):
        return 0
    return (round(value) - I32_MIN) % (1 << 32) + I32_MIN
