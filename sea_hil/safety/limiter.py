"""Current limiter: clamp, slew-rate limit and an i²t thermal model that derates.

All currents in ‰ of the drive's rated current. Invariant: the output is finite and
|output| ≤ the active limit, whatever the input (NaN and ±inf give zero).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class LimitedCurrent:
    permille: float  # the current to command, ‰
    limit_permille: float  # the limit in force this cycle (derated or not), ‰
    rated_limit_permille: float  # the configured limit before any derating, ‰
    clamped: bool  # the request exceeded the limit
    slew_limited: bool  # the slew-rate limit acted
    derated: bool  # the i²t budget is spent; the limit is the derated one
    thermal_permille: float  # RMS current over the thermal time constant, ‰
    invalid_input: bool  # the request was NaN or infinite


class CurrentLimiter:
    """One call per control period.

    i²t model: h tracks the mean of i² with the winding's time constant τ,
    dh/dt = (i² − h)/τ. While √h exceeds the continuous rating the limit drops to the derated
    value; it returns once √h is back below 90 % of the continuous rating (hysteresis).
    """

    def __init__(
        self,
        limit_permille: float,
        slew_permille_per_s: float,
        period_s: float,
        continuous_permille: float,
        time_constant_s: float,
        derated_permille: float,
    ) -> None:
        self.limit_permille = limit_permille
        self._slew = slew_permille_per_s
        self._tau = time_constant_s
        self._max_step = slew_permille_per_s * period_s
        self._a = math.exp(-period_s / time_constant_s)
        self._cont2 = continuous_permille**2
        self._derated_limit = min(derated_permille, limit_permille)
        self._h = 0.0
        self._out = 0.0
        self._derated = False

    def reset(self) -> None:
        self._h = 0.0
        self._out = 0.0
        self._derated = False

    def apply(
        self,
        request_permille: float,
        immediate: bool = False,
        cap_permille: float | None = None,
        dt_s: float | None = None,
    ) -> LimitedCurrent:
        """Limit one request; the i²t state integrates the current actually commanded.

        ``dt_s``: the time since the previous call when it is not the period (s): the slew
        step and the i²t decay (exact, e^{−dt/τ}) then use it.
        ``immediate`` skips the slew limit (used to cut the current to zero on a fault).
        ``cap_permille`` lowers the limit for this cycle (the collision reaction); the cut
        to it is immediate, like a fault's.
        """
        invalid = not math.isfinite(request_permille)
        req = 0.0 if invalid else request_permille
        if self._derated and self._h < 0.81 * self._cont2:
            self._derated = False
        elif not self._derated and self._h > self._cont2:
            self._derated = True
        limit = self._derated_limit if self._derated else self.limit_permille
        if cap_permille is not None:
            limit = min(limit, max(0.0, cap_permille) if math.isfinite(cap_permille) else 0.0)
        clamped = abs(req) > limit
        target = max(-limit, min(limit, req))
        step = self._max_step if dt_s is None else self._slew * dt_s
        lo, hi = self._out - step, self._out + step
        slewed = not immediate and (target < lo or target > hi)
        out = target if immediate else max(lo, min(hi, target))
        out = max(-limit, min(limit, out))
        self._out = out
        a = self._a if dt_s is None else math.exp(-dt_s / self._tau)
        self._h = a * self._h + (1.0 - a) * out * out
        return LimitedCurrent(
            out,
            limit,
            self.limit_permille,
            clamped,
            slewed,
            self._derated,
            math.sqrt(self._h),
            invalid,
        )
