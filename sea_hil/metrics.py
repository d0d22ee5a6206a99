"""Step-response and run metrics, computed from logged signals alone (pure numpy).

Used identically by ``sim``, ``run`` and ``report``, so their JSON can be compared key by key.
``METRIC_LABELS`` is the one table of how each figure is named and shown; every printer (the
CLI's tables, ``report --compare``, the demo report) reads it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MetricLabel:
    """How one figure of a run summary is shown."""

    label: str  # full name, e.g. "settling time 2 %"
    unit: str  # "" for a count
    digits: int  # decimals in a run's table and in a comparison of two runs
    heading: str = ""  # name in a report column (default: label)
    short: str = ""  # name in a 12-character terminal column (default: heading)

    @property
    def column(self) -> str:
        """The report column's name."""
        return self.heading or self.label

    @property
    def abbrev(self) -> str:
        """The terminal column's name."""
        return self.short or self.column


#: Every figure of a run summary by its key (a dotted path into nested dicts), in the order
#: of a run's metrics table.
METRIC_LABELS: dict[str, MetricLabel] = {
    "static_error_deg": MetricLabel("static error", "°", 4, short="static err"),
    "overshoot_pct": MetricLabel("overshoot", "%", 3),
    "rise_time_s": MetricLabel("rise time 10–90 %", "s", 3),
    "settling_time_s": MetricLabel("settling time 2 %", "s", 3, heading="settling 2 %",
                                   short="settle"),
    "t50_s": MetricLabel("t50", "s", 3),
    "peak_current_permille": MetricLabel("peak current", "‰", 0, short="peak I"),
    "current_limit_permille": MetricLabel("current limit", "‰", 0),
    "peak_link_speed_dps": MetricLabel("peak link speed", "°/s", 1, heading="peak q̇"),
    "peak_contact_torque_nm": MetricLabel("peak contact torque", "N·m", 2),
    "rms_tracking_error_deg": MetricLabel("RMS tracking error", "°", 3),
    "cycles": MetricLabel("cycles", "", 0),
    "timing.period_error_us.p50": MetricLabel("period error p50", "µs", 1),
    "timing.period_error_us.p99": MetricLabel("period error p99", "µs", 1),
    "timing.period_error_us.max": MetricLabel("period error max", "µs", 1),
    "timing.compute_us.p50": MetricLabel("compute p50", "µs", 1),
    "timing.compute_us.p99": MetricLabel("compute p99", "µs", 1),
    "timing.feedback_latency_us.p99": MetricLabel("feedback latency p99", "µs", 1),
    "timing.missed_deadlines": MetricLabel("missed deadlines", "", 0),
}


def fmt_value(value: Any, digits: int = 3) -> str:
    """A figure as text: ``digits`` decimals for a float, "—" for None."""
    if value is None:
        return "—"
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        return f"{value:.{digits}f}"
    return str(value)


@dataclass(frozen=True)
class StepSpec:
    start_rad: float
    target_rad: float
    step_time_s: float = 0.0
    is_step: bool = True  # False for sine/file references: only tracking metrics


def _first_crossing(t: Array, y: Array, level: float) -> float | None:
    idx = np.flatnonzero(y >= level)
    return float(t[idx[0]]) if idx.size else None


def step_metrics(
    t_s: Array,
    q_rad: Array,
    q_d_rad: Array,
    spec: StepSpec,
    *,
    window_s: float = 0.2,
) -> dict[str, float | None]:
    """Static error, overshoot, rise, settling and 50 % times of a step (degrees, %, s).

    Times are measured from the step. ``static_error_deg`` is mean(q − q_target) over the
    last ``window_s``; rise time is 10→90 %; settling is the 2 % band, for good.
    """
    out: dict[str, float | None] = {}
    last = t_s >= t_s[-1] - window_s + 1e-12
    if spec.is_step:
        out["static_error_deg"] = math.degrees(float(np.mean(q_rad[last] - spec.target_rad)))
    else:
        out["static_error_deg"] = math.degrees(float(np.mean(q_rad[last] - q_d_rad[last])))
    out["rms_tracking_error_deg"] = math.degrees(float(np.sqrt(np.mean((q_rad - q_d_rad) ** 2))))
    span = spec.target_rad - spec.start_rad
    if not spec.is_step or span == 0.0:
        out.update(overshoot_pct=None, rise_time_s=None, settling_time_s=None, t50_s=None)
        return out
    after = t_s >= spec.step_time_s
    t = t_s[after] - spec.step_time_s
    y = (q_rad[after] - spec.start_rad) / span  # normalised: 0 → 1
    out["overshoot_pct"] = max(0.0, float(np.max(y)) - 1.0) * 100.0 if y.size else None
    t10, t50, t90 = (_first_crossing(t, y, lv) for lv in (0.1, 0.5, 0.9))
    out["rise_time_s"] = None if t10 is None or t90 is None else t90 - t10
    out["t50_s"] = t50
    outside = np.flatnonzero(np.abs(y - 1.0) > 0.02)
    if outside.size == 0:
        out["settling_time_s"] = 0.0
    elif outside[-1] == y.size - 1:
        out["settling_time_s"] = None  # never settled
    else:
        out["settling_time_s"] = float(t[outside[-1] + 1])
    return out


def peak_abs(values: Sequence[float] | Array) -> float:
    arr = np.asarray(values, dtype=float)
    return float(np.max(np.abs(arr))) if arr.size else 0.0


def run_metrics(
    t_s: Array,
    q_rad: Array,
    q_d_rad: Array,
    dq_rad_s: Array,
    current_cmd_permille: Array,
    current_limit_permille: float,
    spec: StepSpec,
    faults: list[dict[str, Any]],
    contact_torque_nm: Array | None = None,
) -> dict[str, Any]:
    """The metrics of ``sea-hil sim --json`` (and the shared part of ``run``/``report``)."""
    m: dict[str, Any] = dict(step_metrics(t_s, q_rad, q_d_rad, spec))
    m["peak_current_permille"] = peak_abs(current_cmd_permille)
    m["current_limit_permille"] = current_limit_permille
    m["peak_link_speed_dps"] = math.degrees(peak_abs(dq_rad_s))
    m["peak_contact_torque_nm"] = None if contact_torque_nm is None else peak_abs(contact_torque_nm)
    m["cycles"] = int(t_s.size)
    m["faults"] = faults
    return m
