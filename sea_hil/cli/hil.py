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
from sea_hil.cli.help import config_default, run_defaults_text
from sea_hil.cli.output import fmt_us, metrics_table, to_json
from sea_hil.cli.plan import (
    check_confirmed,
    confirm,
    dry_run_report,
    dry_run_text,
    no_terminal_message,
)
from sea_hil.config import Config
from sea_hil.errors import UsageError
from sea_hil.record import metadata as md
from sea_hil.runtime.bus import BusSpec, open_bus
from sea_hil.runtime.clock import clocks_for, try_realtime
from sea_hil.runtime.controller import RunOptions
from sea_hil.runtime.dry_run import dry_run, run_plan, survey
from sea_hil.runtime.emulator import PlantEmulator
from sea_hil.runtime.hardware import BusKind, bus_kind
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
    ep.add_argument("--allow-hardware", action="store_true",
                    help="answer as the drive and encoder on a hardware interface too (anything "
                    "but virtual, udp_multicast and SocketCAN vcan links); without it emulate "
                    "refuses one, so it never answers for real devices on a bench bus")
    ep.set_defaults(func=cmd_emulate)

    rp = sub.add_parser("run", help="the controller: bring up the drive, run, bring it down",
                        description="Configure the drive and encoder over SDO, start them, enable "
                        "the drive with zero torque, run the controller at 1 kHz, and bring the "
                        "drive down safely at the end, on Ctrl-C and on SIGTERM. On a hardware "
                        "interface it first shows its plan and asks (see --yes, --dry-run). "
                        + run_defaults_text(),
                        epilog=EXIT_EPILOG)
    add_config_arg(rp)
    add_bus_arg(rp)
    add_controller_args(rp)
    add_faults_arg(rp, "host side: enobufs, rxerror")
    rp.add_argument("--trajectory", metavar="SPEC",
                    help="step:DEG, ramp[:DEG[:DPS]], sine[:AMPL_DEG[:HZ]] or a CSV file "
                    "(t_s,q_d_deg), absolute link angles; default: the scenario's "
                    f"({config_default('scenario.trajectory')} from "
                    f"{config_default('scenario.start_deg')} to "
                    f"{config_default('scenario.target_deg')})")
    rp.add_argument("--lockstep", action="store_true",
                    help="wait for each cycle's feedback instead of the clock (deterministic; "
                    "needs `sea-hil emulate --lockstep`)")
    rp.add_argument("--no-rt", action="store_true",
                    help="do not ask for SCHED_FIFO and CPU pinning in real-time mode")
    add_json_arg(rp, "print the metrics, timing and bus figures as one JSON object (in "
                 "lockstep only figures of the cycle data, so two runs print identical JSON; "
                 "wall-clock timing is in the MCAP log)")
    add_out_arg(rp, default_on=True)
    rp.add_argument("--yes", action="store_true",
                    help="confirm enabling the drive without asking (scripts); on a hardware "
                    "interface run otherwise shows its plan and asks on the terminal (any "
                    "answer but yes: exit 2, nothing enabled), and without a terminal refuses "
                    "(exit 2)")
    rp.add_argument("--dry-run", action="store_true",
                    help="write and read back the SDO configuration, read identity, state and "
                    "positions, print the plan and stop: the drive is never enabled (no "
                    "controlword beyond 0x06) and is left in SWITCH ON DISABLED, so no "
                    "confirmation is asked; writes no log")
    rp.set_defaults(func=cmd_run)


def cmd_emulate(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)
    check_faults(cfg, "emulate", lockstep=args.lockstep)
    spec = bus_spec(args, cfg)
    kind = bus_kind(spec)
    if kind.hardware and not args.allow_hardware:
        raise UsageError(f"{spec} is a hardware interface ({kind.kind}): emulate would answer "
                         "as real devices there; pass --allow-hardware if that is meant")
    bus = open_bus(spec)  # closed in the finally below, on every path
    stop: list[str] = []
    try:
        injector = device_injector(cfg)
        emu = PlantEmulator(cfg, bus, lockstep=args.lockstep, device_filter=injector)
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
    check_faults(cfg, "run", lockstep=args.lockstep)
    if args.trajectory:
        cfg = with_trajectory(cfg, args.trajectory)
    spec = bus_spec(args, cfg)
    kind = bus_kind(spec)
    if args.dry_run:
        return cmd_dry_run(args, cfg, spec, kind)
    if kind.hardware and not args.yes and not sys.stdin.isatty():
        raise UsageError(no_terminal_message(str(spec), kind))  # before the bus is opened
    cfg = with_bus(cfg, spec)
    path = log_path(args, "run")
    with ExitStack() as cleanup:  # on every path: close the log, then the bus
        bus = open_bus(spec)
        cleanup.callback(bus.shutdown)
        # --out exists: exit 2; lockstep waits for the recorder (nothing dropped), real time never
        sink = open_recorder(path, cfg, sys.argv, spec, args.config or (), block=args.lockstep)
        cleanup.callback(sink.close)
        clocks = clocks_for(round(cfg.controller.period_s * 1e9), lockstep=args.lockstep)
        node = controller_node(cfg, bus, clocks, RunOptions(
            recorder=sink if path else None,
            realtime_scheduling=not args.no_rt,
            status_line=None if args.json else status_printer(),
        ))
        reading = survey(node) if kind.hardware else None  # read only: nothing is written
        confirmation = confirm(run_plan(cfg, spec, kind, reading), kind, args.yes, sys.stdin,
                               sys.stderr)  # fmt: skip
        sink.add_metadata(md.CONFIRMATION, confirmation)  # a refusal is logged too
        check_confirmed(confirmation)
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


def cmd_dry_run(args: argparse.Namespace, cfg: Config, spec: BusSpec, kind: BusKind) -> int:
    """``run --dry-run``: configure and read back, read, leave the drive disabled, print."""
    bus = open_bus(spec)
    try:
        clocks = clocks_for(round(cfg.controller.period_s * 1e9), lockstep=args.lockstep)
        out = dry_run(controller_node(cfg, bus, clocks))
    finally:
        bus.shutdown()
    report = dry_run_report(run_plan(cfg, spec, kind, out.reading), out)
    print(to_json(report) if args.json else dry_run_text(report))
    return EXIT_OK
