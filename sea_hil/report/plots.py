"""Figures of logged runs (matplotlib, Agg canvas: headless, no pyplot state).

``plot_runs``: one run, or several on the same axes: link position q and reference q_d,
motor position θ, motor current against its limit, the adaptive estimates σ̂1 and σ̂22,
spring torque, and a histogram of the loop timing.
``plot_demo``: the demo's comparison, the step response and current of every controller at
each load.

matplotlib is optional (the extra ``sea-hil[plots]``): without it ``have_matplotlib()`` is
False and every plot raises ``UsageError(PLOTS_MISSING)``, a one-line message (CLI exit 2).

Raises ``UsageError`` when the PNG cannot be written.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sea_hil.errors import UsageError
from sea_hil.report.log import RunLog


def _matplotlib() -> tuple[Any, Any] | None:
    """(Figure, FigureCanvasAgg), imported on first use (not at CLI start-up: ~0.5 s), or None
    without the optional extra sea-hil[plots] (asked again each time: not cached)."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        return None
    return Figure, FigureCanvasAgg


def have_matplotlib() -> bool:
    """True when plots can be drawn (matplotlib is installed)."""
    return _matplotlib() is not None


PLOTS_MISSING = "plots need matplotlib: pip install 'sea-hil[plots]'"

COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")
DEG = 180.0 / math.pi


def _figure(width: float, height: float) -> Any:
    mpl = _matplotlib()
    if mpl is None:
        raise UsageError(PLOTS_MISSING)
    figure, canvas = mpl
    fig = figure(figsize=(width, height), dpi=110, layout="constrained")
    canvas(fig)
    return fig


def _save(fig: Any, out: Path) -> Path:
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, format="png")
    except OSError as exc:
        raise UsageError(f"{out}: cannot write the plot: {exc.strerror or exc}") from None
    return out


def _t(log: RunLog) -> list[float]:
    return [t * 1e-9 for t in log.t_ns()]


def _deg(values: Sequence[float]) -> list[float]:
    return [v * DEG for v in values]


def _finite(values: Sequence[float]) -> bool:
    return any(math.isfinite(v) for v in values)


def plot_runs(logs: Sequence[RunLog], out: Path, labels: Sequence[str] | None = None) -> Path:
    """The standard figure of one run (or of several, overlaid) → ``out`` (PNG)."""
    labels = list(labels) if labels is not None else [log.label for log in logs]
    fig = _figure(13.0, 11.0)
    axes = fig.subplots(3, 2)
    ax_q, ax_th = axes[0]
    ax_i, ax_s = axes[1]
    ax_f, ax_h = axes[2]
    several = len(logs) > 1
    no_sigma, no_timing = [], []
    for n, (log, label) in enumerate(zip(logs, labels, strict=True)):
        c = COLORS[n % len(COLORS)]
        t = _t(log)
        ax_q.plot(t, _deg(log.column("q_rad")), color=c, lw=1.4, label=f"{label}: q")
        ax_q.plot(t, _deg(log.column("q_d_rad")), color=c if several else "black", lw=0.9,
                  ls="--", label=f"{label}: q_d")
        ax_th.plot(t, _deg(log.column("theta_rad")), color=c, lw=1.2, label=f"{label}: θ")
        ax_i.plot(t, log.column("current_meas_permille"), color=c if several else "tab:gray",
                  lw=0.7, alpha=0.5, label=f"{label}: measured")
        ax_i.plot(t, log.column("current_cmd_permille"), color=c, lw=1.2,
                  label=f"{label}: commanded")
        limit = log.column("current_limit_permille")
        ax_i.plot(t, limit, color=c if several else "tab:red", lw=0.9, ls=":",
                  label=f"{label}: ± limit")
        ax_i.plot(t, [-v for v in limit], color=c if several else "tab:red", lw=0.9, ls=":")
        sigma1 = log.column("sigma1")
        sigma22 = [math.nan if s.get("sigma2") is None or s["sigma2"][1] is None
                   else float(s["sigma2"][1]) for s in log.states]
        if _finite(sigma1) or _finite(sigma22):  # σ̂1 chatters with the encoder quantisation
            ax_s.plot(t, sigma1, color=c, lw=0.6, alpha=0.45, label=f"{label}: σ̂1")
            ax_s.plot(t, sigma22, color=c if several else "tab:red", lw=1.6,
                      label=f"{label}: σ̂22")
        else:
            no_sigma.append(label)
        ax_f.plot(t, log.column("spring_torque_nm"), color=c, lw=1.2, label=label)
        timing = [log.timing.get(int(s["t_ns"])) for s in log.states]
        rows = [r for r in timing if r is not None]
        if rows:
            err = [float(r["period_error_us"]) for r in rows if r["period_error_us"] is not None]
            comp = [float(r["compute_us"]) for r in rows if r["compute_us"] is not None]
            ax_h.hist(comp, bins=60, histtype="step", color=c, lw=1.3,
                      label=f"{label}: compute ({log.mode})")
            if any(e != 0.0 for e in err):
                ax_h.hist(err, bins=60, histtype="step", color=c, lw=1.0, ls="--",
                          label=f"{label}: period error")
        else:
            no_timing.append(label)
    ax_q.set(title="Link position", ylabel="q, q_d (°)")
    ax_th.set(title="Motor position (link side)", ylabel="θ (°)")
    ax_i.set(title="Motor current against its limit", ylabel="current (‰ of rated)")
    ax_s.set(title="Adaptive estimates", ylabel="σ̂1, σ̂22 (rad/s²)")
    ax_f.set(title="Spring torque K_f·(θ − q)", ylabel="τ_s (N·m)")
    ax_h.set(title="Loop timing", xlabel="µs", ylabel="cycles")
    for ax in (ax_q, ax_th, ax_i, ax_s, ax_f):
        ax.set_xlabel("t (s)")
    if no_sigma:
        alone = len(no_sigma) == len(logs)  # else a corner note, clear of the other runs' data
        ax_s.text(0.5 if alone else 0.02, 0.5 if alone else 0.03,
                  "no σ̂ in: " + ", ".join(no_sigma) + " (RRC has no adaptive law)",
                  ha="center" if alone else "left", va="center" if alone else "bottom",
                  transform=ax_s.transAxes, color="gray", fontsize=9 if alone else 7)
    if no_timing:
        ax_h.text(0.5, 0.5, "no /sea/timing in: " + ", ".join(no_timing) + "\n(sim log)",
                  ha="center", va="center", transform=ax_h.transAxes, color="gray")
    elif logs:
        ax_h.set_yscale("log")
    for ax in (ax_q, ax_th, ax_i, ax_s, ax_f, ax_h):
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
    title = " vs ".join(labels) if several else f"{labels[0]}, {logs[0].mode}"
    notes = [f"{lb}: truncated log (recovered)" for lb, lg in zip(labels, logs, strict=True)
             if lg.recovery is not None]
    fig.suptitle(title + ("  —  " + "; ".join(notes) if notes else ""), fontsize=12)
    return _save(fig, out)


def plot_demo(logs: Sequence[RunLog], out: Path) -> Path:
    """The demo's comparison: per load, q of every controller (top) and its current (bottom)."""
    loads = sorted({log.cfg.plant.load_kg for log in logs})
    kinds = list(dict.fromkeys(log.cfg.controller.kind for log in logs))
    fig = _figure(4.6 * max(1, len(loads)), 7.5)
    axes = fig.subplots(2, max(1, len(loads)), squeeze=False)
    for j, load in enumerate(loads):
        ax_q, ax_i = axes[0][j], axes[1][j]
        ref_drawn = False
        for log in logs:
            if log.cfg.plant.load_kg != load:
                continue
            c = COLORS[kinds.index(log.cfg.controller.kind) % len(COLORS)]
            t = _t(log)
            if not ref_drawn:
                ax_q.plot(t, _deg(log.column("q_d_rad")), color="black", lw=0.8, ls="--",
                          label="q_d")
                ref_drawn = True
            ax_q.plot(t, _deg(log.column("q_rad")), color=c, lw=1.3,
                      label=log.cfg.controller.kind)
            ax_i.plot(t, log.column("current_cmd_permille"), color=c, lw=1.1,
                      label=log.cfg.controller.kind)
        ax_q.set(title=f"load {load:g} kg (nominal 1.5 kg)", xlabel="t (s)", ylabel="q (°)")
        ax_i.set(title=f"motor current, load {load:g} kg", xlabel="t (s)",
                 ylabel="commanded current (‰)")
        for ax in (ax_q, ax_i):
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8, loc="best")
    fig.suptitle("RRC vs L1-RRC over the CAN stack (virtual bus, lockstep)", fontsize=12)
    return _save(fig, out)
