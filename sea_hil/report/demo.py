"""The demo's report, written next to its logs: a Markdown table and one comparison figure.

Computed from the logs alone (``load_run``), like ``sea-hil report``. For the logs
``<base>-<controller>-<load>kg.mcap`` it writes ``<base>-report.md`` and ``<base>-report.png``.

Raises ``UsageError``/``ConfigError`` as ``load_run`` does, ``UsageError`` when a file cannot
be written.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sea_hil.errors import UsageError
from sea_hil.metrics import METRIC_LABELS, fmt_value
from sea_hil.report.log import RunLog, load_run
from sea_hil.report.plots import have_matplotlib, plot_demo
from sea_hil.report.report import report_of

#: (key, decimals) of the table's columns; headings from ``METRIC_LABELS``.
COLUMNS = (
    ("static_error_deg", 4),
    ("overshoot_pct", 2),
    ("t50_s", 3),
    ("settling_time_s", 3),
    ("peak_current_permille", 0),
    ("peak_link_speed_dps", 0),
)


def _heading(key: str) -> str:
    lab = METRIC_LABELS[key]
    return f"{lab.column} ({lab.unit})"


def markdown(logs: Sequence[RunLog], rows: Sequence[dict[str, Any]], figure: str | None) -> str:
    """The report text: one table row per (controller, load), the figure (if any), the logs."""
    first = logs[0].cfg.scenario
    lines = [
        "# sea-hil demo: RRC vs L1-RRC over the CAN stack",
        "",
        f"Controller, CiA 402 drive and CiA 406 encoder emulated on a virtual bus, lockstep; "
        f"{first.trajectory} to {first.target_deg:g}° over {first.duration_s:g} s. The "
        f"controllers assume the nominal load of {logs[0].cfg.plant.nominal_load_kg:g} kg. "
        "Figures computed from the logs (`sea-hil report`).",
        "",
        "| controller | load (kg) | " + " | ".join(_heading(k) for k, _ in COLUMNS) + " | exit |",
        "|---|---:|" + "---:|" * len(COLUMNS) + "---|",
    ]
    for log, m in zip(logs, rows, strict=True):
        cells = " | ".join(fmt_value(m.get(k), d) for k, d in COLUMNS)
        faults = m.get("faults") or []
        exit_ = m.get("exit", "?") + (f" ({faults[0]['reason']})" if faults else "")
        lines.append(f"| {log.cfg.controller.kind} | {log.cfg.plant.load_kg:g} | {cells} | "
                     f"{exit_} |")
    if figure is not None:
        lines += ["", f"![RRC vs L1-RRC at each load]({figure})"]
    lines += ["", "Logs:", ""]
    lines += [f"- `{log.path.name}`" for log in logs]
    notes = [f"- `{log.path.name}`: {n}" for log in logs for n in log.notes]
    if notes:
        lines += ["", "Notes:", "", *notes]
    return "\n".join(lines) + "\n"


def write_demo_report(logs: Sequence[Path], base: Path) -> list[Path]:
    """Write ``<base>-report.md`` and ``<base>-report.png`` (the figure only with matplotlib,
    see ``plots.have_matplotlib()``); returns the paths written."""
    runs = [load_run(p) for p in logs]
    rows = [report_of(r) for r in runs]
    md_path = base.with_name(f"{base.stem}-report.md")
    png_path = base.with_name(f"{base.stem}-report.png")
    figures = [plot_demo(runs, png_path)] if have_matplotlib() else []
    try:
        md_path.write_text(markdown(runs, rows, figures[0].name if figures else None),
                           encoding="utf-8")
    except OSError as exc:
        raise UsageError(f"{md_path}: cannot write the report: {exc.strerror or exc}") from None
    return [md_path, *figures]
