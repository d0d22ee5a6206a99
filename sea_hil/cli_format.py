"""Text output for the CLI: tables of metrics (printing happens in cli.py)."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

LABELS = {
    "static_error_deg": ("static error", "°", 4),
    "overshoot_pct": ("overshoot", "%", 3),
    "rise_time_s": ("rise time 10–90 %", "s", 3),
    "settling_time_s": ("settling time 2 %", "s", 3),
    "t50_s": ("t50", "s", 3),
    "peak_current_permille": ("peak current", "‰", 0),
    "current_limit_permille": ("current limit", "‰", 0),
    "peak_link_speed_dps": ("peak link speed", "°/s", 1),
    "peak_contact_torque_nm": ("peak contact torque", "N·m", 2),
    "rms_tracking_error_deg": ("RMS tracking error", "°", 3),
    "cycles": ("cycles", "", 0),
}


def fmt(value: Any, digits: int = 3) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        return f"{value:.{digits}f}"
    return str(value)


def metrics_table(m: dict[str, Any]) -> str:
    """Two-column table of one run's metrics, faults last."""
    lines = []
    for key, (label, unit, digits) in LABELS.items():
        if key in m:
            lines.append(f"  {label:<22} {fmt(m[key], digits):>12} {unit}")
    for key, value in m.items():
        if key not in LABELS and key != "faults" and not isinstance(value, (dict, list)):
            lines.append(f"  {key:<22} {fmt(value):>12}")
    faults = m.get("faults") or []
    if faults:
        for f in faults:
            lines.append(f"  FAULT {f['reason']} at {f['t_s']:.3f} s: {f['detail']}")
    else:
        lines.append(f"  {'faults':<22} {'none':>12}")
    return "\n".join(lines)


COMPARE_COLUMNS = (
    ("static_error_deg", "static err °", 3),
    ("overshoot_pct", "overshoot %", 2),
    ("t50_s", "t50 s", 3),
    ("settling_time_s", "settle s", 3),
    ("peak_current_permille", "peak I ‰", 0),
    ("peak_link_speed_dps", "peak q̇ °/s", 0),
)


def compare_table(rows: Sequence[dict[str, Any]]) -> str:
    """One line per (controller, load) run: the paper's comparison."""
    cols = " ".join(f"{h:>12}" for _, h, _ in COMPARE_COLUMNS)
    head = f"{'controller':<10} {'load kg':>7} {cols}"
    lines = [head, "-" * len(head)]
    for r in rows:
        m = r["metrics"]
        cells = " ".join(f"{fmt(m.get(k), d):>12}" for k, _, d in COMPARE_COLUMNS)
        fault = "  FAULT " + m["faults"][0]["reason"] if m.get("faults") else ""
        lines.append(f"{r['controller']:<10} {r['load_kg']:>7.2f} {cells}{fault}")
    return "\n".join(lines)


def to_json(obj: Any) -> str:
    """JSON with non-finite floats as null (JSON has no NaN)."""
    return json.dumps(_finite(obj), indent=2, sort_keys=False)


def _finite(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj
