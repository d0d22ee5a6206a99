"""The post-run report: the run's summary recomputed from its log, timing, faults, comparison.

``report_of(log)`` gives the JSON of ``sea-hil report --json``: exactly the dict the run
printed with ``--json`` (``run_summary_of`` on the logged figures, plus ``log``), with
``notes`` added only when the log needed working around (truncated, records dropped). For a
``sim`` log it is what ``sim --json`` printed.
``compare(a, b)`` puts two runs side by side (the CLI formats both as text).
"""

from __future__ import annotations

import math
from typing import Any

from sea_hil.metrics import METRIC_LABELS
from sea_hil.report.log import RunLog
from sea_hil.summary.run import run_summary_of


def report_of(log: RunLog) -> dict[str, Any]:
    """``sea-hil report --json``: the run's own ``--json`` dict, from the log alone."""
    m = run_summary_of(log.cfg, log.metrics(), log.outcome_or_inferred(), log.timing_stats(),
                       log.events_json())
    if log.mode != "sim":  # as `run --json` (with a log) does; `sim --json` has no "log"
        m["log"] = str(log.path)
    if log.outcome is None and "bus" in m:  # counted live, written at the end: not in this log
        m["bus"].update({k: None for k in m["bus"] if k not in ("cyclic_bus_load_pct", "bitrate")})
    if log.notes:
        m["notes"] = list(log.notes)
    return m


def log_timing(log: RunLog) -> dict[str, Any] | None:
    """The loop timing in the log, in every mode (the summary has it in real time only)."""
    stats = log.timing_stats()
    return None if stats is None else stats.summary()


# ------------------------------------------------------------------ comparison

#: The figures of a comparison, in order (labels in ``METRIC_LABELS``).
COMPARE_KEYS = (
    "static_error_deg", "rms_tracking_error_deg", "overshoot_pct", "rise_time_s", "t50_s",
    "settling_time_s", "peak_current_permille", "current_limit_permille", "peak_link_speed_dps",
    "peak_contact_torque_nm", "cycles", "timing.period_error_us.p50",
    "timing.period_error_us.p99", "timing.period_error_us.max", "timing.compute_us.p50",
    "timing.compute_us.p99", "timing.feedback_latency_us.p99", "timing.missed_deadlines",
)


def _get(d: dict[str, Any], path: tuple[str, ...]) -> Any:
    value: Any = d
    for key in path:
        if not isinstance(value, dict) or key not in value:
            return None
        value = value[key]
    return value


def _fault(m: dict[str, Any]) -> str:
    faults = m.get("faults") or []
    return "none" if not faults else f"{faults[0]['reason']} at {faults[0]['t_s']:.3f} s"


def _with_timing(log: RunLog, m: dict[str, Any]) -> dict[str, Any]:
    """The summary with the log's timing, for the comparison (lockstep logs too)."""
    if "timing" in m:
        return m
    timing = log_timing(log)
    return m if timing is None else {**m, "timing": timing}


def compare(a: RunLog, b: RunLog) -> dict[str, Any]:
    """Two runs side by side: both reports, and one row per figure with B − A."""
    ra, rb = report_of(a), report_of(b)
    ta, tb = _with_timing(a, ra), _with_timing(b, rb)
    rows: list[dict[str, Any]] = [
        {"metric": "controller", "a": a.cfg.controller.kind, "b": b.cfg.controller.kind},
        {"metric": "load_kg", "a": a.cfg.plant.load_kg, "b": b.cfg.plant.load_kg},
        {"metric": "mode", "a": a.mode, "b": b.mode},
        {"metric": "exit", "a": ra.get("exit"), "b": rb.get("exit")},
    ]
    for key in COMPARE_KEYS:
        path, lab = tuple(key.split(".")), METRIC_LABELS[key]
        va, vb = _get(ta, path), _get(tb, path)
        if va is None and vb is None:
            continue
        diff = vb - va if _is_num(va) and _is_num(vb) else None
        rows.append({"metric": key, "label": lab.label, "unit": lab.unit,
                     "a": va, "b": vb, "difference": diff})
    rows.append({"metric": "faults", "a": _fault(ra), "b": _fault(rb)})
    return {"a": ra, "b": rb, "table": rows}


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
