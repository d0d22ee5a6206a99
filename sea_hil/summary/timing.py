"""Loop timing statistics: period error, compute time, missed deadlines, feedback latency.

Percentiles come from a fixed-resolution histogram (``Quantiles``), so a run keeps bounded
memory however long it lasts; ``run --json`` and ``report`` (fed from ``/sea/timing``) use the
same estimator on the same values and agree exactly. Resolution: 0.1 µs for |x| ≤ 1000 µs,
0.1 % of the value above; the maximum is exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

LINEAR_US = 1000.0  # |x| up to this: bins of RESOLUTION_US
RESOLUTION_US = 0.1
RELATIVE = 1e-3  # above LINEAR_US: bins 0.1 % wide
_LINEAR_BINS = round(LINEAR_US / RESOLUTION_US)
_LOG_STEP = math.log1p(RELATIVE)


def _bin(x: float) -> int:
    a = abs(x)
    if a <= LINEAR_US:
        return round(x / RESOLUTION_US)
    k = _LINEAR_BINS + 1 + math.floor(math.log(a / LINEAR_US) / _LOG_STEP)
    return k if x > 0 else -k


def _value(k: int) -> float:
    """A bin's representative value, µs (the centre of its range)."""
    a = abs(k)
    if a <= _LINEAR_BINS:
        return k * RESOLUTION_US
    v = LINEAR_US * math.exp((a - _LINEAR_BINS - 0.5) * _LOG_STEP)
    return v if k > 0 else -v


def percentile(values: list[float], p: float) -> float | None:
    """The exact p-th percentile (nearest rank) of a list (benchmarks); None when empty."""
    if not values:
        return None
    s = sorted(values)
    return s[min(len(s) - 1, max(0, round(p / 100.0 * len(s) + 0.5) - 1))]


class Quantiles:
    """Nearest-rank percentiles of a stream of µs values, in bounded memory (a histogram).

    ``percentile(p)`` is the representative value of the bin holding the nearest-rank
    sample, clamped to [min, max]: within the resolution above of the exact percentile
    (exact for the smallest and the largest sample).
    """

    __slots__ = ("_bins", "count", "max", "min")

    def __init__(self) -> None:
        self._bins: dict[int, int] = {}
        self.count = 0
        self.max: float | None = None
        self.min: float | None = None

    def add(self, x: float) -> None:
        if math.isnan(x):
            return
        k = _bin(x) if math.isfinite(x) else (2**62 if x > 0 else -(2**62))
        self._bins[k] = self._bins.get(k, 0) + 1
        self.count += 1
        self.max = x if self.max is None else max(self.max, x)
        self.min = x if self.min is None else min(self.min, x)

    def percentile(self, p: float) -> float | None:
        """The p-th percentile (nearest rank); None when empty."""
        if not self.count or self.min is None or self.max is None:
            return None
        rank = min(self.count - 1, max(0, round(p / 100.0 * self.count + 0.5) - 1))
        if rank == self.count - 1:
            return self.max  # the largest sample: exact
        if rank == 0:
            return self.min
        seen = 0
        for k in sorted(self._bins):
            seen += self._bins[k]
            if seen > rank:
                if abs(k) == 2**62:
                    return self.max if k > 0 else self.min
                return min(self.max, max(self.min, _value(k)))
        return self.max

    def summary(self) -> dict[str, float | None]:
        return {"p50": self.percentile(50), "p99": self.percentile(99), "max": self.max}


@dataclass
class TimingStats:
    """Per-cycle figures in µs, as histograms (bounded memory), and the counts."""

    tolerance_us: float = 1000.0  # a cycle whose work ends later than this past its deadline
    period_error_us: Quantiles = field(default_factory=Quantiles)
    compute_us: Quantiles = field(default_factory=Quantiles)
    feedback_latency_us: Quantiles = field(default_factory=Quantiles)
    missed_deadlines: int = 0
    skipped_cycles: int = 0  # cycles skipped after a stall (no SYNC sent for them)
    late_us: Quantiles = field(default_factory=Quantiles)  # work end − deadline

    def add(
        self,
        period_error_us: float,
        compute_us: float,
        latency_us: float | None,
        missed: bool,
        late_us: float | None = None,
    ) -> None:
        self.period_error_us.add(period_error_us)
        if late_us is not None:
            self.late_us.add(late_us)
        self.compute_us.add(compute_us)
        if latency_us is not None:
            self.feedback_latency_us.add(latency_us)
        self.missed_deadlines += missed

    def summary(self) -> dict[str, Any]:
        return {
            "period_error_us": self.period_error_us.summary(),
            "compute_us": self.compute_us.summary(),
            "feedback_latency_us": self.feedback_latency_us.summary(),
            "missed_deadlines": self.missed_deadlines,
            "skipped_cycles": self.skipped_cycles,
            "deadline_tolerance_us": self.tolerance_us,
        }
