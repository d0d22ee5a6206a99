"""Step-response and run metrics, computed online from one cycle at a time (bounded memory).

Used identically by ``sim``, ``run`` and ``report`` (fed from the log), so their JSON can be
compared key by key.
``METRIC_LABELS`` is the one table of how each figure is named and shown; every printer (the
CLI's tables, ``report --compare``, the demo report) reads it.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np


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


class _Node:
    """A split of ``PairwiseSum``'s tree: the right half's size, the left half's sum once done."""

    __slots__ = ("left", "right_size")

    def __init__(self, right_size: int) -> None:
        self.right_size = right_size
        self.left: float | None = None


class PairwiseSum:
    """numpy's pairwise summation (``np.add.reduce`` of a contiguous float64 array), online.

    numpy splits n values into halves (rounded down to a multiple of 8) down to blocks of at
    most 128, sums each block in 8 lanes plus a sequential tail, and adds the halves. The
    tree depends on n, so it is given up front (``planned``): when exactly ``planned``
    values are added, ``total()`` equals ``float(np.sum(values))`` bit for bit. Fewer values
    give the same tree cut short, more a chain of further ``planned``-sized trees: both
    deterministic functions of the values. Memory: O(log planned).
    """

    __slots__ = ("_completed", "_count", "_done", "_i", "_lanes", "_leaf", "_planned", "_stack",
                 "_tail")

    def __init__(self, planned: int) -> None:
        self._planned = max(1, planned)
        self._done = 0.0  # sum of the completed trees
        self._count = 0  # values in the current tree
        self._completed = 0  # trees of ``planned`` values done
        self._stack: list[_Node] = []  # the path from the root to the current block
        self._descend(self._planned)

    def _descend(self, size: int) -> None:
        while size > 128:
            half = size // 2
            half -= half % 8
            self._stack.append(_Node(size - half))
            size = half
        self._leaf, self._i = size, 0
        self._lanes = [0.0] * 8
        self._tail = 0.0

    def add(self, x: float) -> None:
        """Add one value."""
        i, leaf = self._i, self._leaf
        if leaf < 8:
            self._tail += x
        elif i < leaf - leaf % 8:
            if i < 8:
                self._lanes[i] = x
            else:
                self._lanes[i % 8] += x
        else:
            if i == leaf - leaf % 8:
                self._tail = self._lanes_sum()
            self._tail += x
        self._i = i + 1
        self._count += 1
        if self._i == leaf:
            self._up(self._leaf_value())

    def _lanes_sum(self) -> float:
        r = self._lanes
        return ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))

    def _leaf_value(self) -> float:
        """The current block's sum so far (a cut block: its lanes, then its tail)."""
        i, leaf = self._i, self._leaf
        if leaf < 8 or i > leaf - leaf % 8:
            return self._tail
        if i == leaf - leaf % 8:
            return self._lanes_sum()
        total = 0.0
        for x in self._lanes[: min(i, 8)]:
            total += x
        return total

    def _up(self, value: float) -> None:
        """A block is complete: fold it into the tree and start the next block."""
        while self._stack:
            top = self._stack[-1]
            if top.left is None:
                top.left = value
                self._descend(top.right_size)
                return
            value = top.left + value
            self._stack.pop()
        self._done = value if self._completed == 0 else self._done + value
        self._completed += 1
        self._count = 0
        self._descend(self._planned)

    def total(self) -> float:
        """The sum of every value added."""
        if self._count == 0:
            return self._done
        value = self._leaf_value()
        for node in reversed(self._stack):
            if node.left is not None:
                value = node.left + value
        return value if self._completed == 0 else self._done + value


def _step_fields_none() -> dict[str, float | None]:
    return {"overshoot_pct": None, "rise_time_s": None, "settling_time_s": None, "t50_s": None}


class StepMetrics:
    """Online ``step_metrics``: static error, RMS tracking error, overshoot, rise, t50 and
    settling, from one sample at a time, in bounded memory (the last ``window_s`` only).

    Definitions (y = (q − q_start)/span from the step on; times from ``spec.step_time_s``,
    the metrics' t = 0, a parameter): static error = mean(q − q_target) (tracking runs:
    q − q_d) over the samples with t ≥ t_last − ``window_s``; RMS = √mean((q − q_d)²) over
    all; overshoot = max(0, max y − 1); t10/t50/t90 = the first sample with y ≥ level, rise
    = t90 − t10; settling = the first sample after the last one outside |y − 1| ≤ 2 % (None:
    the last is outside; 0: none ever was). Each equals the whole-run array computation bit
    for bit (``tests/test_metrics_online.py`` keeps it as the reference). ``planned`` is the
    number of samples the run plans (the RMS sum's tree, ``PairwiseSum``).
    """

    def __init__(self, spec: StepSpec, planned: int, *, window_s: float = 0.2) -> None:
        self.spec = spec
        self.window_s = window_s
        self._window: deque[tuple[float, float]] = deque()  # (t, static error sample), rad
        self._sq = PairwiseSum(planned)
        self.count = 0
        span = spec.target_rad - spec.start_rad
        self._step = spec.is_step and span != 0.0
        self._span = span
        self._after = 0  # samples at or after the step
        self._y_max = -math.inf
        self._cross: dict[float, float | None] = {0.1: None, 0.5: None, 0.9: None}
        self._outside_last = False  # the latest sample is outside the 2 % band
        self._ever_outside = False
        self._settled_at: float | None = None  # time of the first sample after the last outside

    def add(self, t_s: float, q_rad: float, q_d_rad: float) -> None:
        """One sample: time (s since the run's start), position and reference, rad."""
        spec = self.spec
        self.count += 1
        e = q_rad - q_d_rad
        self._sq.add(e * e)
        self._window.append((t_s, q_rad - spec.target_rad if spec.is_step else e))
        edge = t_s - self.window_s + 1e-12
        while self._window[0][0] < edge:
            self._window.popleft()
        if self._step and t_s >= spec.step_time_s:
            self._step_sample(t_s - spec.step_time_s, (q_rad - spec.start_rad) / self._span)

    def _step_sample(self, t: float, y: float) -> None:
        self._after += 1
        self._y_max = max(self._y_max, y)
        for level, at in self._cross.items():
            if at is None and y >= level:
                self._cross[level] = t
        if abs(y - 1.0) > 0.02:
            self._outside_last = self._ever_outside = True
        elif self._outside_last:
            self._outside_last = False
            self._settled_at = t

    def result(self) -> dict[str, float | None]:
        """The figures so far (degrees, %, s); None where undefined."""
        out: dict[str, float | None] = {}
        window = np.array([e for _t, e in self._window], dtype=float)
        out["static_error_deg"] = math.degrees(float(np.mean(window))) if window.size \
            else math.nan
        out["rms_tracking_error_deg"] = math.degrees(
            math.sqrt(self._sq.total() / self.count)) if self.count else math.nan
        if not self._step:
            out.update(_step_fields_none())
            return out
        out["overshoot_pct"] = max(0.0, self._y_max - 1.0) * 100.0 if self._after else None
        t10, t50, t90 = self._cross[0.1], self._cross[0.5], self._cross[0.9]
        out["rise_time_s"] = None if t10 is None or t90 is None else t90 - t10
        out["t50_s"] = t50
        if not self._ever_outside:
            out["settling_time_s"] = 0.0
        elif self._outside_last:
            out["settling_time_s"] = None  # never settled
        else:
            out["settling_time_s"] = self._settled_at
        return out


class RunMetrics:
    """Online ``run_metrics``: the step figures plus peaks, the cycle count and the faults.

    The figures of ``sea-hil sim --json`` (and the shared part of ``run``/``report``), from
    one cycle at a time; memory is bounded by the static-error window.
    """

    def __init__(self, spec: StepSpec, planned: int, current_limit_permille: float) -> None:
        self.step = StepMetrics(spec, planned)
        self.current_limit_permille = current_limit_permille
        self.peak_current = 0.0
        self.peak_speed = 0.0
        self.peak_contact: float | None = None
        self.faults: list[dict[str, Any]] = []  # the latched fault (at most one)

    def add(self, t_s: float, q_rad: float, q_d_rad: float, dq_rad_s: float,
            current_cmd_permille: float) -> None:  # fmt: skip
        """One cycle's figures (s, rad, rad, rad/s, ‰)."""
        self.step.add(t_s, q_rad, q_d_rad)
        self.peak_current = max(self.peak_current, abs(current_cmd_permille))
        self.peak_speed = max(self.peak_speed, abs(dq_rad_s))

    def contact(self, torque_nm: float) -> None:
        """The true contact torque of one cycle (sim only), N·m."""
        self.peak_contact = max(self.peak_contact or 0.0, abs(torque_nm))

    def fault(self, fault: dict[str, Any]) -> None:
        """A latched fault (only the first is kept)."""
        if not self.faults:
            self.faults.append(fault)

    def result(self) -> dict[str, Any]:
        """The metrics, keys in the order of ``sim --json``."""
        m: dict[str, Any] = dict(self.step.result())
        m["peak_current_permille"] = self.peak_current
        m["current_limit_permille"] = self.current_limit_permille
        m["peak_link_speed_dps"] = math.degrees(self.peak_speed)
        m["peak_contact_torque_nm"] = self.peak_contact
        m["cycles"] = self.step.count
        m["faults"] = list(self.faults)
        return m
