"""``sea-hil sim`` (offline, ``--compare``) and ``sea-hil demo`` (the comparison over CAN)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from sea_hil.cli.common import (
    EXIT_FAULT,
    EXIT_OK,
    add_config_arg,
    add_controller_args,
    add_faults_arg,
    add_json_arg,
    add_out_arg,
    add_plant_args,
    check_faults,
    log_path,
    report_dropped,
    resolve_config,
)
from sea_hil.cli.output import compare_table, metrics_table, to_json
from sea_hil.compare import any_fault, compare_can, compare_sim
from sea_hil.record.events import EventKind
from sea_hil.report.demo import write_demo_report
from sea_hil.report.plots import PLOTS_MISSING, have_matplotlib
from sea_hil.runtime.controller import RunResult
from sea_hil.runtime.session import open_recorder, run_sim, sim_summary


def add_sim_parser(sub: Any) -> None:
    """Add ``sim`` to the ``sea-hil`` subcommands."""
    sp = sub.add_parser("sim", help="closed loop offline (controller + model, no CAN)",
                        description="Simulate the controller against the SEA model, no CAN. "
                        "Deterministic: the same inputs give the same output, bit for bit.")
    add_config_arg(sp)
    add_controller_args(sp)
    add_plant_args(sp)
    add_faults_arg(sp, "plant side only: wall, load")
    sp.add_argument("--compare", action="store_true",
                    help="RRC against L1-RRC (and L1-RRC-GC) at 0.75, 1.5 and 2.25 kg")
    add_json_arg(sp, "print one JSON object (a list with --compare)")
    add_out_arg(sp, default_on=False)
    sp.set_defaults(func=cmd_sim)


def add_demo_parser(sub: Any) -> None:
    """Add ``demo`` to the ``sea-hil`` subcommands."""
    dp = sub.add_parser("demo", help="the paper's comparison over the CAN stack, in one process",
                        description="RRC against L1-RRC (and L1-RRC-GC) at 0.75, 1.5 and 2.25 kg, "
                        "each run over the full CAN stack (controller, CiA 402 drive and CiA 406 "
                        "encoder emulated on a virtual bus, lockstep). Needs no privileges.")
    add_config_arg(dp)
    add_json_arg(dp, "print the rows as JSON")
    add_out_arg(dp, default_on=True)
    dp.set_defaults(func=cmd_demo)


def cmd_sim(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)
    check_faults(cfg, "sim")
    if args.compare:
        rows = compare_sim(cfg)
        print(to_json(rows) if args.json else compare_table(rows))
        return EXIT_FAULT if any_fault(rows) else EXIT_OK
    path = log_path(args, "sim")
    if path is not None:
        sink = open_recorder(path, cfg, sys.argv, None, args.config or (), block=True)
        try:
            result, log = run_sim(cfg, sink)
        finally:
            sink.close()
        report_dropped(sink, path)
    else:
        result, log = run_sim(cfg)
    m = sim_summary(result, log)
    if args.json:
        print(to_json(m))
    else:
        print(f"sim: {cfg.controller.kind}, load {cfg.plant.load_kg:g} kg, "
              f"{cfg.scenario.trajectory} to {cfg.scenario.target_deg:g}°, "
              f"{cfg.scenario.duration_s:g} s")
        print(metrics_table(m))
        for e in log.events:
            if e.kind is EventKind.COLLISION:
                print(f"  {e.t_ns * 1e-9:.3f} s: {e.text}")
    return EXIT_FAULT if m["faults"] else EXIT_OK


def _demo_progress(kind: str, load: float, res: RunResult) -> None:
    print(f"  {kind:<9} {load:4.2f} kg: {res.exit_reason}, {res.cycles} cycles "
          f"over CAN (virtual bus, lockstep)", file=sys.stderr)


def cmd_demo(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)
    base = log_path(args, "demo")
    rows = compare_can(cfg, base, sys.argv, args.config or (),
                       None if args.json else _demo_progress)
    logs = [Path(r["log"]) for r in rows if r["log"] is not None]
    if args.json:
        print(to_json(rows))
    else:
        print("demo: the paper's comparison over the CAN stack (CiA 402 drive + CiA 406 encoder "
              "emulated, virtual bus, lockstep)")
        print(compare_table(rows))
        if logs:
            print(f"logs: {logs[0].parent}/ ({len(logs)} files)")
    if base is not None and logs:
        # ``<base>-report.md`` (a table) and ``<base>-report.png``, computed from the logs
        paths = write_demo_report(logs, base)
        print(f"report: {', '.join(str(p) for p in paths)}", file=sys.stderr)
        if not have_matplotlib():  # the demo still completes, with its table and report
            print(f"sea-hil: no figure: {PLOTS_MISSING}", file=sys.stderr)
    return EXIT_FAULT if any_fault(rows) else EXIT_OK
