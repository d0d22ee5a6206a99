"""Loop timing statistics: period error, compute time, missed deadlines, feedback latency."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


def percentile(values: list[float], p: float) -> float | None:
    """The p-th percentile (nearest rank) of ``values``; None when empty."""
    if not values:
        return None
    s = sorted(values)
    idx = min(len(s) - 1, max(0, round(p / 100.0 * len(s) + 0.5) - 1))
    return s[idx]


@dataclass
class TimingStats:
    """Per-cycle figures in µs, kept for the summary (a 60 s run is 60 000 floats each)."""

    tolerance_us: float = 1000.0  # a cycle whose work ends later than this past its deadline
    period_error_us: list[float] = field(default_factory=list)
    compute_us: list[float] = field(default_factory=list)
    feedback_latency_us: list[float] = field(default_factory=list)
    missed_deadlines: int = 0
    skipped_cycles: int = 0  # cycles skipped after a stall (no SYNC sent for them)
    late_us: list[float] = field(default_factory=list)  # work end − deadline (wake + SYNC→done)

    def add(
        self,
        period_error_us: float,
        compute_us: float,
        latency_us: float | None,
        missed: bool,
        late_us: float | None = None,
    ) -> None:
        self.period_error_us.append(period_error_us)
        if late_us is not None:
            self.late_us.append(late_us)
        self.compute_us.append(compute_us)
        if latency_us is not None:
            self.feedback_latency_us.append(latency_us)
        self.missed_deadlines += missed

    def summary(self) -> dict[str, Any]:
        def stats(v: list[float]) -> dict[str, float | None]:
            return {
                "p50": percentile(v, 50),
                "p99": percentile(v, 99),
                "max": max(v) if v else None,
            }

        return {
            "period_error_us": stats(self.period_error_us),
            "compute_us": stats(self.compute_us),
            "feedback_latency_us": stats(self.feedback_latency_us),
            "missed_deadlines": self.missed_deadlines,
            "skipped_cycles": self.skipped_cycles,
            "deadline_tolerance_us": self.tolerance_us,
        }
