"""Text and JSON output of the CLI: tables of metrics (labels from ``METRIC_LABELS``)."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

from sea_hil.metrics import METRIC_LABELS, fmt_value

#: (key, decimals) of the columns of the terminal comparison (``sim --compare``, ``demo``).
COMPARE_COLUMNS = (
    ("static_error_deg", 3),
    ("overshoot_pct", 2),
    ("t50_s", 3),
    ("settling_time_s", 3),
    ("peak_current_permille", 0),
    ("peak_link_speed_dps", 0),
)


def metrics_table(m: dict[str, Any]) -> str:
    """Two-column table of one run's metrics, faults last."""
    lines = []
    for key, lab in METRIC_LABELS.items():
        if key in m:
            lines.append(f"  {lab.label:<22} {fmt_value(m[key], lab.digits):>12} {lab.unit}")
    for key, value in m.items():
        if key not in METRIC_LABELS and key != "faults" and not isinstance(value, (dict, list)):
            lines.append(f"  {key:<22} {fmt_value(value):>12}")
    faults = m.get("faults") or []
    if faults:
        for f in faults:
            lines.append(f"  FAULT {f['reason']} at {f['t_s']:.3f} s: {f['detail']}")
    else:
        lines.append(f"  {'faults':<22} {'none':>12}")
    return "\n".join(lines)


def compare_table(rows: Sequence[dict[str, Any]]) -> str:
    """One line per (controller, load) run: the paper's comparison."""
    heads = (f"{METRIC_LABELS[k].abbrev} {METRIC_LABELS[k].unit}" for k, _ in COMPARE_COLUMNS)
    head = f"{'controller':<10} {'load kg':>7} " + " ".join(f"{h:>12}" for h in heads)
    lines = [head, "-" * len(head)]
    for r in rows:
        m = r["metrics"]
        cells = " ".join(f"{fmt_value(m.get(k), d):>12}" for k, d in COMPARE_COLUMNS)
        fault = "  FAULT " + m["faults"][0]["reason"] if m.get("faults") else ""
        lines.append(f"{r['controller']:<10} {r['load_kg']:>7.2f} {cells}{fault}")
    return "\n".join(lines)


def fmt_us(s: dict[str, Any]) -> str:
    """p50/p99/max of a timing figure in whole µs ("—" where unknown)."""
    return "/".join("—" if s[k] is None else f"{s[k]:.0f}" for k in ("p50", "p99", "max"))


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
