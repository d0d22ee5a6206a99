"""``sea-hil report`` and ``sea-hil replay``: reviewing a run from its MCAP log alone.

Registered on the main parser by ``add_parsers(sub)``. Exit codes as ``sea-hil``:
0 ok, 1 replay found a mismatch, 2 bad usage, missing/unreadable file or a log without the
needed metadata.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from sea_hil.cli.common import EXIT_OK
from sea_hil.cli.output import metrics_table, to_json
from sea_hil.metrics import METRIC_LABELS, fmt_value
from sea_hil.report.log import RunLog, load_run
from sea_hil.report.plots import plot_runs
from sea_hil.report.replay import parse_overrides, replay
from sea_hil.report.report import compare, log_timing, report_of

EXIT_MISMATCH = 1

REPORT_HELP = """\
Recompute a run's figures from its MCAP log alone (the configuration comes from the log's
sea_hil.config record): the metrics of `sim`/`run --json` (static error, overshoot, rise,
settling, peak current and speed), faults, and the loop timing from /sea/timing (period
error, compute time, feedback latency, missed deadlines). For a lockstep run `report --json`
prints exactly the dict the run printed with `--json` but the command's own exit_code and
exit_causes; its wall-clock timing is shown in the text report only. A truncated log (a
killed run) is read up to its last complete chunk and the report says so."""

REPLAY_HELP = """\
Rebuild the controller and the safety guard from the log's configuration and step them, as a
run does, through the logged observations cycle by cycle (q, θ, measured current, sample
time, freshness; the previous cycle's torque as sent), and check that every value equals the
logged one bit for bit: the reference q_d (rebuilt from the scenario), the torque request
before limits, the current and torque sent, the safety status. Exit 0 with the count when
all match; exit 1 with the first mismatch (cycle, field, logged, replayed, difference). With
--set the configuration is changed first, which shows where and by how much a different
tuning would have commanded differently on the same data."""


def add_parsers(sub: Any) -> None:
    """Add ``report`` and ``replay`` to the ``sea-hil`` subcommands."""
    rp = sub.add_parser("report", help="metrics, timing and faults of a run, from its MCAP log",
                        description=REPORT_HELP,
                        formatter_class=argparse.RawDescriptionHelpFormatter,
                        epilog="Exit codes: 0 ok, 2 missing/unreadable file or not a sea-hil "
                        "run log.")
    rp.add_argument("log", metavar="FILE.mcap", help="a log written by run, demo or sim --out")
    rp.add_argument("--compare", metavar="OTHER.mcap",
                    help="a second log: both runs side by side (B − A), and on the same axes "
                    "with --plot")
    rp.add_argument("--json", action="store_true",
                    help="print one JSON object ({a, b, table} with --compare)")
    rp.add_argument("--plot", metavar="OUT.png",
                    help="write a figure: q and q_d, θ, current against its limit, σ̂1 and σ̂22, "
                    "spring torque, timing histogram")
    rp.set_defaults(func=cmd_report)

    pp = sub.add_parser("replay", help="re-run the controller on a log's observations, "
                        "check every command bit for bit", description=REPLAY_HELP,
                        formatter_class=argparse.RawDescriptionHelpFormatter,
                        epilog="Exit codes: 0 every command matches, 1 a mismatch, 2 missing/"
                        "unreadable file, a log without the needed metadata, or a bad --set.")
    pp.add_argument("log", metavar="FILE.mcap", help="a log written by run, demo or sim --out")
    pp.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="overrides",
                    help="change one configuration value before replaying (dotted key as in "
                    "the YAML, value read as YAML), e.g. --set controller.l1.adaptive_gain=12; "
                    "repeatable")
    pp.add_argument("--json", action="store_true", help="print the result as one JSON object")
    pp.set_defaults(func=cmd_replay)


# ----------------------------------------------------------------- report


def cmd_report(args: argparse.Namespace) -> int:
    log = load_run(args.log)
    other = None if args.compare is None else load_run(args.compare)
    if other is None:
        m = report_of(log)
        print(to_json(m) if args.json else report_text(log, m))
    else:
        c = compare(log, other)
        print(to_json(c) if args.json else compare_text(log, other, c))
    if args.plot:
        logs = [log] if other is None else [log, other]
        labels = None if other is None else [f"A {log.label}", f"B {other.label}"]
        out = plot_runs(logs, Path(args.plot), labels)
        if not args.json:
            print(f"  plot: {out}")
    return EXIT_OK


def _stats(s: dict[str, Any]) -> str:
    return "/".join(fmt_value(s[k], 1) for k in ("p50", "p99", "max"))


def _timing_lines(t: dict[str, Any], lockstep: bool) -> list[str]:
    head = "timing" + (" (wall clock of the lockstep loop; not in --json)" if lockstep else "")
    lines = [
        f"  {head}",
        f"    period error p50/p99/max      {_stats(t['period_error_us'])} µs",
        f"    compute p50/p99/max           {_stats(t['compute_us'])} µs",
        f"    feedback latency p50/p99/max  {_stats(t['feedback_latency_us'])} µs",
        f"    missed deadlines              {t['missed_deadlines']} "
        f"(tolerance {t['deadline_tolerance_us']:g} µs)",
    ]
    if "scheduler" in t:
        lines.append(f"    scheduling                    {t['scheduler']}, "
                     f"{t.get('affinity', '?')}")
    return lines


def report_text(log: RunLog, m: dict[str, Any]) -> str:
    """The report of one run (a ``RunLog`` and its ``report_of``) for the terminal."""
    cfg, sc, out, info = log.cfg, log.cfg.scenario, log.outcome, log.run_info
    lines = [f"report: {log.path}"]
    lines += [f"  note: {n}" for n in log.notes]
    lines.append(f"  {cfg.controller.kind}, load {cfg.plant.load_kg:g} kg, {sc.trajectory} to "
                 f"{sc.target_deg:g}°, {sc.duration_s:g} s, {log.mode}, exit: "
                 f"{m.get('exit', 'completed' if not m['faults'] else 'fault')}")
    if info:
        lines.append(f"  sea-hil {info.get('package_version', '?')} "
                     f"(commit {info.get('git_commit', '?')}), bus "
                     f"{info.get('bus_interface', '?')}:{info.get('bus_channel', '?')}, "
                     f"config {log.config_source}")
    lines.append(metrics_table({k: v for k, v in m.items() if k not in ("log", "notes")}))
    timing = m.get("timing") or log_timing(log)
    if timing is not None:
        lines += _timing_lines(timing, "timing" not in m)
    bus = m.get("bus")
    if bus is not None:
        send = bus["send_errors"] if out is not None else "unknown"
        extra = ""
        if out is not None:
            extra = f", frames tx/rx {out.frames_tx}/{out.frames_rx}"
        if "bus_load_pct" in bus:
            extra += f", measured load {bus['bus_load_pct']:.1f} %"
        lines.append(f"  bus: cyclic load {bus['cyclic_bus_load_pct']:.1f} %, send errors "
                     f"{send}{extra}")
    events = [e for e in log.events if e.level >= 3]  # warnings and errors
    if events:
        lines.append("  events:")
        lines += [f"    {e.t_ns * 1e-9:8.3f} s  {e.text}" for e in events]
    return "\n".join(lines)


def compare_text(a: RunLog, b: RunLog, c: dict[str, Any]) -> str:
    """Two runs side by side (``compare``'s table)."""
    lines = [f"A: {a.path}", f"B: {b.path}"]
    lines += [f"  note (A): {n}" for n in a.notes] + [f"  note (B): {n}" for n in b.notes]
    head = f"  {'':<28} {'A':>14} {'B':>14} {'B − A':>14}"
    lines += [head, "  " + "-" * (len(head) - 2)]
    for row in c["table"]:
        label = row.get("label", row["metric"])
        name = f"{label} ({row['unit']})" if row.get("unit") else label
        if row["metric"] == "faults":
            lines.append(f"  {name:<28} A: {row['a']}; B: {row['b']}")
            continue
        lab = METRIC_LABELS.get(row["metric"])
        d = 3 if lab is None else lab.digits
        diff = fmt_value(row["difference"], d) if "difference" in row else ""
        va, vb = fmt_value(row["a"], d), fmt_value(row["b"], d)
        lines.append(f"  {name:<28} {va:>14} {vb:>14} {diff:>14}")
    return "\n".join(lines)


# ----------------------------------------------------------------- replay


def cmd_replay(args: argparse.Namespace) -> int:
    log = load_run(args.log)
    overrides = parse_overrides(args.overrides, log.cfg)
    res = replay(log, overrides)
    if args.json:
        print(to_json(res.to_json()))
        return EXIT_OK if res.ok else EXIT_MISMATCH
    what = f"{log.cfg.controller.kind} ({log.mode}) from {log.path}"
    if overrides:
        what += " with " + ", ".join(f"{k}={v!r}" for k, v in overrides.items())
    for n in log.notes + res.notes:
        print(f"replay: note: {n}")
    m = res.first_mismatch
    if m is None:
        print(f"replay: {res.cycles} cycles of {what}: every command matches bit for bit "
              f"(reference, torque request, current and torque sent, safety status)")
        return EXIT_OK
    diff = "" if m.difference is None else f", difference {m.difference:+.6g}"
    logged = m.logged if not isinstance(m.logged, float) else repr(m.logged)
    replayed = m.replayed if not isinstance(m.replayed, float) else repr(m.replayed)
    print(f"replay: {what}: MISMATCH at cycle {m.cycle} (t = {m.t_s:.3f} s): {m.field} "
          f"logged {logged}, replayed {replayed}{diff}")
    print(f"replay: {res.mismatched_cycles} of {res.cycles} cycles differ "
          f"({res.matched} match)")
    return EXIT_MISMATCH
