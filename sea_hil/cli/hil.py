"""``sea-hil run`` (the controller on a bus) and ``sea-hil emulate`` (the plant emulator)."""

from __future__ import annotations

import argparse
import sys
from contextlib import ExitStack
from typing import Any

from sea_hil.cli.common import (
    EXIT_OK,
    add_bus_arg,
    add_config_arg,
    add_controller_args,
    add_faults_arg,
    add_json_arg,
    add_out_arg,
    add_plant_args,
    bus_spec,
    check_faults,
    log_path,
    resolve_config,
    run_exit_status,
    with_bus,
    with_exit,
)
from sea_hil.cli.exits import EXIT_EPILOG
from sea_hil.cli.output import fmt_us, metrics_table, to_json
from sea_hil.runtime.bus import open_bus
from sea_hil.runtime.clock import clocks_for, try_realtime
from sea_hil.runtime.controller import RunOptions
from sea_hil.runtime.emulator import EmulatorNode
from sea_hil.runtime.inject.device_filter import device_injector
from sea_hil.runtime.session import (
    controller_node,
    open_recorder,
    record_outcome,
    run_summary,
    status_printer,
    stop_on_signals,
)
from sea_hil.trajectory import with_trajectory


def add_parsers(sub: Any) -> None:
    """Add ``emulate`` and ``run`` to the ``sea-hil`` subcommands."""
    ep = sub.add_parser("emulate", help="play the SEA's drive and encoder (plant emulator)",
                        description="The plant emulator: a CiA 402 drive (node 1) and a CiA 406 "
                        "link encoder (node 2) driven by the SEA model. Runs until Ctrl-C or "
                        "SIGTERM.")
    add_config_arg(ep)
    add_bus_arg(ep)
    add_plant_args(ep)
    add_faults_arg(ep, "plant and emulated devices")
    ep.add_argument("--lockstep", action="store_true",
                    help="advance the plant exactly one period per SYNC (deterministic); "
                    "default: integrate up to wall-clock time")
    ep.add_argument("--no-rt", action="store_true",
                    help="do not ask for SCHED_FIFO and CPU pinning in real-time mode")
    ep.set_defaults(func=cmd_emulate)

    rp = sub.add_parser("run", help="the controller: bring up the drive, run, bring it down",
                        description="Configure the drive and encoder over SDO, start them, enable "
                        "the drive with zero torque, run the controller at 1 kHz, and bring the "
                        "drive down safely at the end, on Ctrl-C and on SIGTERM.",
                        epilog=EXIT_EPILOG)
    add_config_arg(rp)
    add_bus_arg(rp)
    add_controller_args(rp)
    add_faults_arg(rp, "host side: enobufs, rxerror")
    rp.add_argument("--trajectory", metavar="SPEC",
                    help="step:DEG, ramp[:DEG[:DPS]], sine[:AMPL_DEG[:HZ]] or a CSV file "
                    "(t_s,q_d_deg); default: the scenario's step")
    rp.add_argument("--lockstep", action="store_true",
                    help="wait for each cycle's feedback instead of the clock (deterministic; "
                    "needs `sea-hil emulate --lockstep`)")
    rp.add_argument("--no-rt", action="store_true",
                    help="do not ask for SCHED_FIFO and CPU pinning in real-time mode")
    add_json_arg(rp, "print the metrics, timing and bus figures as one JSON object (in "
                 "lockstep only figures of the cycle data, so two runs print identical JSON; "
                 "wall-clock timing is in the MCAP log)")
    add_out_arg(rp, default_on=True)
    rp.set_defaults(func=cmd_run)


def cmd_emulate(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)
    check_faults(cfg, "emulate")
    spec = bus_spec(args, cfg)
    bus = open_bus(spec)  # closed in the finally below, on every path
    stop: list[str] = []
    try:
        injector = device_injector(cfg)
        emu = EmulatorNode(cfg, bus, lockstep=args.lockstep, device_filter=injector)
        emu.boot()
        mode = "lockstep" if args.lockstep else "real time"
        if not args.lockstep and not args.no_rt:
            rt = try_realtime(priority=40, cpu=0)  # the controller pins itself to the last CPU
            mode += f", {rt.scheduler}, {rt.affinity}"
        print(f"sea-hil emulate: drive node {cfg.can.drive_node}, encoder node "
              f"{cfg.can.encoder_node} on {spec} ({mode}); Ctrl-C to stop", file=sys.stderr)
        with stop_on_signals(stop.append):
            emu.serve(lambda: bool(stop))
    finally:
        bus.shutdown()
    print(f"sea-hil emulate: stopped ({stop[0] if stop else 'done'}), {emu.stats.syncs} SYNCs, "
          f"{emu.plant.steps} plant periods", file=sys.stderr)
    if injector is not None:
        injected = ", ".join(f"{k} {v}" for k, v in vars(injector.stats).items() if v)
        print(f"sea-hil emulate: faults injected: {injected or 'none yet'}", file=sys.stderr)
    return EXIT_OK


def cmd_run(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)
    check_faults(cfg, "run")
    if args.trajectory:
        cfg = with_trajectory(cfg, args.trajectory)
    spec = bus_spec(args, cfg)
    cfg = with_bus(cfg, spec)
    path = log_path(args, "run")
    with ExitStack() as cleanup:  # on every path: close the log, then the bus
        bus = open_bus(spec)
        cleanup.callback(bus.shutdown)
        sink = open_recorder(path, cfg, sys.argv, spec, args.config or ())  # --out exists: exit 2
        cleanup.callback(sink.close)
        clocks = clocks_for(round(cfg.controller.period_s * 1e9), lockstep=args.lockstep)
        node = controller_node(cfg, bus, clocks, RunOptions(
            recorder=sink if path else None,
            realtime_scheduling=not args.no_rt,
            status_line=None if args.json else status_printer(),
        ))
        with stop_on_signals(node.request_stop):
            res = node.execute()  # brings the drive down on every path (its finally)
        record_outcome(sink, res)
    if not args.json and sys.stderr.isatty():
        print(file=sys.stderr)
    m = run_summary(res)
    if path is not None:
        m["log"] = str(path)
    status = run_exit_status(args, m, sink, path)
    if args.json:
        print(to_json(with_exit(m, status)))
    else:
        print(f"run: {cfg.controller.kind} on {spec}, {m['mode']}, {m['cycles']} cycles, "
              f"exit: {m['exit']}")
        print(metrics_table(m))
        if "timing" in m:
            t = m["timing"]
            print(f"  period error p50/p99/max {fmt_us(t['period_error_us'])} µs, "
                  f"missed deadlines {t['missed_deadlines']}, "
                  f"{t.get('scheduler', 'normal scheduling (--no-rt)')}")
        if path is not None:
            print(f"  log: {path}")
    return status.code
