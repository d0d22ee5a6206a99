"""``sea-hil``: the command line for bench operators.

Exit codes: 0 ok, 1 the run ended in a safety fault, 2 bad usage or configuration,
3 bus or device error.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sea_hil import __version__
from sea_hil.cli_format import compare_table, metrics_table, to_json
from sea_hil.config import Config, load_config, override, to_yaml
from sea_hil.config_files import find_config, listing
from sea_hil.errors import BusError, ConfigError, SafetyFault, SeaHilError, UsageError

if TYPE_CHECKING:
    from sea_hil.runtime.bus import BusSpec

EXIT_OK, EXIT_FAULT, EXIT_USAGE, EXIT_BUS, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
COMPARE_LOADS_KG = (0.75, 1.5, 2.25)
CONTROLLERS = ("rrc", "l1rrc", "l1rrc-gc")


# ----------------------------------------------------------------- shared argument helpers


def add_config_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--config", metavar="FILE|NAME", action="append",
        help="YAML configuration (any subset of sections; the rest keeps the paper's "
        "defaults): a file, or a name from `sea-hil config list` (e.g. paper, "
        "controllers/l1rrc-T5ms). Repeat to merge several in order, e.g. a plant, a "
        "controller and a scenario",
    )


# -- named configurations (sea_hil/config_files.py): --config NAME and `config list`
def resolve_config_names(args: argparse.Namespace) -> None:
    """Each --config NAME becomes its file (an existing path wins; ConfigError else)."""
    if getattr(args, "config", None):
        args.config = [str(find_config(c)) for c in args.config]


def cmd_config_list(args: argparse.Namespace) -> int:
    print(listing())
    return EXIT_OK
# -- end of named configurations


def add_plant_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--load-kg", type=float, metavar="KG",
                   help="true link load (the controller assumes the nominal 1.5 kg)")
    p.add_argument("--wall-deg", type=float, metavar="DEG",
                   help="put a one-sided wall at this link angle")
    p.add_argument("--wall-stiffness", type=float, metavar="NM_PER_RAD",
                   help="wall stiffness K_e (default from config: 1000 N·m/rad)")


def add_controller_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--controller", choices=CONTROLLERS,
                   help="control law (default from config: l1rrc)")
    p.add_argument("--filter-T", type=float, metavar="S",
                   help="L1 low-pass time constant T of D(s)=1/(s(Ts+1)^3), e.g. 0.005, 0.01, 0.02")
    p.add_argument("--target-deg", type=float, metavar="DEG", help="step target q_d")
    p.add_argument("--duration", type=float, metavar="S", help="run length in seconds")


def add_faults_arg(p: argparse.ArgumentParser, sides: str) -> None:
    p.add_argument(
        "--faults", metavar="SPEC",
        help=f"inject faults ({sides}): comma-separated NAME[=VALUE][@START_S[+DURATION_S]], "
        "e.g. 'wall=45:5000,load=3@1' (plant), 'drop=0.01,delay=2@1+0.1,freeze=link@1,"
        "noise=3,emcy=0x2310@1,hbstop=drive@1' (emulator), 'enobufs=0.05,rxerror@1' (host), "
        "'seed=7'; see sea_hil/runtime/faults.py",
    )


def check_faults(cfg: Config, command: str) -> None:
    """Exit 2 for faults this command cannot apply (they belong to another process)."""
    if not cfg.faults.spec.strip():
        return
    from sea_hil.runtime.faults import Side, check_sides, plan_of

    sides = {"sim": (Side.PLANT,), "emulate": (Side.PLANT, Side.EMULATOR), "run": (Side.HOST,)}
    check_sides(plan_of(cfg), sides[command], f"sea-hil {command}")


def add_bus_arg(p: argparse.ArgumentParser, required: bool = True) -> None:
    p.add_argument(
        "--bus", metavar="IFACE:CHANNEL", required=required,
        help="python-can bus, e.g. socketcan:can0 (bench), socketcan:vcan0 (CI), virtual:sea "
        "(one process), udp_multicast (two processes, private network namespace only)",
    )


def add_out_arg(p: argparse.ArgumentParser, default_on: bool) -> None:
    what = ("default: a timestamped file under runs/" if default_on else "default: no log")
    p.add_argument("--out", metavar="FILE.mcap", help=f"write an MCAP log of the run ({what})")
    if default_on:
        p.add_argument("--no-log", action="store_true", help="do not write an MCAP log")


def log_path(args: argparse.Namespace, command: str) -> Path | None:
    from sea_hil.runtime.session import default_log_path

    if getattr(args, "out", None):
        return Path(args.out)
    if getattr(args, "no_log", True):
        return None
    return default_log_path(command)


def bus_spec(args: argparse.Namespace, cfg: Config) -> BusSpec:
    from sea_hil.runtime.bus import from_config, parse_bus

    if getattr(args, "bus", None):
        return parse_bus(args.bus, cfg.bus.bitrate)
    return from_config(cfg.bus)


def positive_duration(args: argparse.Namespace) -> None:
    d = getattr(args, "duration", None)
    if d is not None and not d > 0:
        raise UsageError(f"--duration must be positive, got {d:g}")


def resolve_config(args: argparse.Namespace) -> Config:
    """The configuration file with the command-line overrides applied and checked."""
    positive_duration(args)
    cfg = load_config(getattr(args, "config", None))
    pairs = {
        "controller": "controller.kind",
        "load_kg": "plant.load_kg",
        "target_deg": "scenario.target_deg",
        "duration": "scenario.duration_s",
        "filter_T": "controller.l1.filter_T_s",
        "wall_deg": "plant.wall.position_deg",
        "wall_stiffness": "plant.wall.stiffness_nm_per_rad",
        "faults": "faults.spec",
    }
    for attr, key in pairs.items():
        value = getattr(args, attr, None)
        if value is not None:
            cfg = override(cfg, f"--{attr.replace('_', '-')}", **{key: value})
    return cfg


# ----------------------------------------------------------------- subcommands


def cmd_config_check(args: argparse.Namespace) -> int:
    cfg = load_config([find_config(f) for f in args.file])
    print(to_yaml(cfg), end="")
    return EXIT_OK


def cmd_sim(args: argparse.Namespace) -> int:
    from sea_hil.cycle import collision_events
    from sea_hil.sim import simulate

    cfg = resolve_config(args)
    check_faults(cfg, "sim")
    if args.compare:
        rows = compare_runs(cfg)
        print(to_json(rows) if args.json else compare_table(rows))
        return EXIT_FAULT if any(r["metrics"]["faults"] for r in rows) else EXIT_OK
    path = log_path(args, "sim")
    result = simulate(cfg)
    m = result.metrics()
    collisions = collision_events(result.records)
    if path is not None:
        from sea_hil.runtime.session import open_recorder, record_sim

        sink = open_recorder(path, cfg, sys.argv, None, args.config or ())
        try:
            record_sim(sink, result)
        finally:
            sink.close()
        report_dropped(sink, path)
    if args.json:
        print(to_json(m))
    else:
        print(f"sim: {cfg.controller.kind}, load {cfg.plant.load_kg:g} kg, "
              f"{cfg.scenario.trajectory} to {cfg.scenario.target_deg:g}°, "
              f"{cfg.scenario.duration_s:g} s")
        print(metrics_table(m))
        for c in collisions:
            print(f"  {c['t_s']:.3f} s: {c['event']}")
    return EXIT_FAULT if m["faults"] else EXIT_OK


def compare_runs(cfg: Config) -> list[dict[str, Any]]:
    """RRC against L1-RRC (and the gravity-compensated variant) across the paper's loads."""
    from sea_hil.sim import simulate

    rows = []
    for kind in CONTROLLERS:
        for load in COMPARE_LOADS_KG:
            c = override(cfg, "--compare", **{"controller.kind": kind, "plant.load_kg": load})
            rows.append({"controller": kind, "load_kg": load,
                         "metrics": simulate(c).metrics()})
    return rows


def report_dropped(sink: Any, path: Path) -> None:
    st = sink.stats
    if st.dropped:
        print(f"sea-hil: warning: {st.dropped} log records dropped (queue full) in {path}",
              file=sys.stderr)
    if st.error:
        print(f"sea-hil: warning: the log {path} is incomplete: {st.error}", file=sys.stderr)


def cmd_emulate(args: argparse.Namespace) -> int:
    from sea_hil.runtime.bus import open_bus
    from sea_hil.runtime.emulator import EmulatorNode
    from sea_hil.runtime.session import stop_on_signals

    cfg = resolve_config(args)
    check_faults(cfg, "emulate")
    spec = bus_spec(args, cfg)
    bus = open_bus(spec)
    stop: list[str] = []
    try:
        emu = EmulatorNode(cfg, bus, lockstep=args.lockstep)
        emu.boot()
        mode = "lockstep" if args.lockstep else "real time"
        if not args.lockstep and not args.no_rt:
            from sea_hil.runtime.clock import try_realtime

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
    if emu.faults is not None:
        injected = ", ".join(f"{k} {v}" for k, v in vars(emu.faults.stats).items() if v)
        print(f"sea-hil emulate: faults injected: {injected or 'none yet'}", file=sys.stderr)
    return EXIT_OK


def cmd_run(args: argparse.Namespace) -> int:
    from sea_hil.runtime.bus import open_bus
    from sea_hil.runtime.controller import ControllerNode, RunOptions
    from sea_hil.runtime.session import (
        open_recorder,
        record_outcome,
        run_summary,
        status_printer,
        stop_on_signals,
    )

    cfg = resolve_config(args)
    check_faults(cfg, "run")
    if args.trajectory:
        cfg = apply_trajectory(cfg, args.trajectory)
    spec = bus_spec(args, cfg)
    path = log_path(args, "run")
    bus = open_bus(spec)
    sink = open_recorder(path, cfg, sys.argv, spec, args.config or ())
    try:
        node = ControllerNode(cfg, bus, RunOptions(
            lockstep=args.lockstep, recorder=sink if path else None,
            realtime_scheduling=not args.no_rt,
            status_line=None if args.json else status_printer(),
        ))
        with stop_on_signals(node.request_stop):
            res = node.execute()
        record_outcome(sink, res)
    finally:
        bus.shutdown()
        sink.close()
    if not args.json and sys.stderr.isatty():
        print(file=sys.stderr)
    m = run_summary(res)
    if path is not None:
        report_dropped(sink, path)
        m["log"] = str(path)
    if args.json:
        print(to_json(m))
    else:
        print(f"run: {cfg.controller.kind} on {spec}, {m['mode']}, {m['cycles']} cycles, "
              f"exit: {m['exit']}")
        print(metrics_table(m))
        if "timing" in m:
            t = m["timing"]
            print(f"  period error p50/p99/max {fmt_us(t['period_error_us'])} µs, "
                  f"missed deadlines {t['missed_deadlines']}, {t['scheduler']}")
        if path is not None:
            print(f"  log: {path}")
    if res.exit_reason == "fault":
        return EXIT_FAULT
    if res.exit_reason == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_OK


def fmt_us(s: dict[str, Any]) -> str:
    return "/".join("—" if s[k] is None else f"{s[k]:.0f}" for k in ("p50", "p99", "max"))


def apply_trajectory(cfg: Config, text: str) -> Config:
    """``step:DEG``, ``ramp[:DEG[:DPS]]``, ``sine[:AMPL_DEG[:HZ]]`` or a CSV file."""
    kind, _, rest = text.partition(":")
    parts = [p for p in rest.split(":") if p]
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        raise UsageError(f"--trajectory {text!r}: expected step:DEG, ramp[:DEG[:DPS]], "
                         f"sine[:AMPL[:HZ]] or a CSV file") from None
    src = "--trajectory"
    if kind == "step" and len(nums) == 1:
        return override(cfg, src, **{"scenario.trajectory": "step", "scenario.target_deg": nums[0]})
    if kind == "ramp" and len(nums) <= 2:
        keys: dict[str, Any] = {"scenario.trajectory": "ramp"}
        if nums:
            keys["scenario.target_deg"] = nums[0]
        if len(nums) > 1:
            keys["scenario.ramp_speed_dps"] = nums[1]
        return override(cfg, src, **keys)
    if kind == "sine" and len(nums) <= 2:
        keys = {"scenario.trajectory": "sine"}
        if nums:
            keys["scenario.target_deg"] = nums[0]
        if len(nums) > 1:
            keys["scenario.sine_frequency_hz"] = nums[1]
        return override(cfg, src, **keys)
    if Path(text).is_file():
        from sea_hil.trajectory import from_csv

        from_csv(text)  # validate now: nothing starts on a bad file
        return override(cfg, src, **{"scenario.trajectory": "file", "scenario.file": text})
    raise UsageError(f"--trajectory {text!r}: expected step:DEG, ramp[:DEG[:DPS]], "
                     f"sine[:AMPL[:HZ]] or an existing CSV file (t_s,q_d_deg)")


def cmd_demo(args: argparse.Namespace) -> int:
    from sea_hil.runtime.session import open_recorder, run_in_process, run_summary

    cfg = resolve_config(args)
    base = log_path(args, "demo")
    rows: list[dict[str, Any]] = []
    logs: list[Path] = []
    for kind in CONTROLLERS:
        for load in COMPARE_LOADS_KG:
            c = override(cfg, "demo", **{"controller.kind": kind, "plant.load_kg": load})
            path = None if base is None else base.with_name(f"{base.stem}-{kind}-{load:g}kg.mcap")
            sink = open_recorder(path, c, sys.argv, None, args.config or ())
            try:
                res, _ = run_in_process(c, f"sea-demo-{kind}-{load}",
                                        recorder=sink if path else None)
            finally:
                sink.close()
            rows.append({"controller": kind, "load_kg": load, "metrics": run_summary(res),
                         "log": None if path is None else str(path)})
            if path is not None:
                logs.append(path)
            if not args.json:
                print(f"  {kind:<9} {load:4.2f} kg: {res.exit_reason}, {len(res.records)} cycles "
                      f"over CAN (virtual bus, lockstep)", file=sys.stderr)
    if args.json:
        print(to_json(rows))
    else:
        print("demo: the paper's comparison over the CAN stack (CiA 402 drive + CiA 406 encoder "
              "emulated, virtual bus, lockstep)")
        print(compare_table(rows))
        if logs:
            print(f"logs: {logs[0].parent}/ ({len(logs)} files)")
    write_demo_report(logs, base)
    return EXIT_FAULT if any(r["metrics"]["faults"] for r in rows) else EXIT_OK


def write_demo_report(logs: list[Path], base: Path | None) -> None:
    """Report of the demo next to its logs: ``<base>-report.md`` (a table) and
    ``<base>-report.png`` (RRC vs L1-RRC at each load), computed from the logs."""
    if base is None or not logs:
        return
    from sea_hil.report.demo import write_demo_report as write
    from sea_hil.report.plots import HAVE_MATPLOTLIB, PLOTS_MISSING

    paths = write(logs, base)
    print(f"report: {', '.join(str(p) for p in paths)}", file=sys.stderr)
    if not HAVE_MATPLOTLIB:  # the demo still completes, with its table and report
        print(f"sea-hil: no figure: {PLOTS_MISSING}", file=sys.stderr)


def cmd_status(args: argparse.Namespace) -> int:
    from sea_hil.runtime.bus import open_bus
    from sea_hil.runtime.inspect import status

    cfg = resolve_config(args)
    spec = bus_spec(args, cfg)
    bus = open_bus(spec)
    try:
        out = status(cfg, bus, args.listen)
    finally:
        bus.shutdown()
    if args.json:
        print(to_json(out))
    else:
        print(f"status of {spec}")
        print("  heartbeats: " + (", ".join(f"node {n} {s}" for n, s in
                                            out["nodes_seen"].items()) or "none"))
        for key in ("drive", "encoder"):
            d = out[key]
            print(f"  {key} (node {d['node']}): " + ", ".join(
                f"{k} {v}" for k, v in d.items() if k != "node" and v is not None))
        for e in out["emcy"]:
            print(f"  EMCY node {e['node']}: {e['code']} {e['name']}")
    return EXIT_OK


def cmd_estop(args: argparse.Namespace) -> int:
    from sea_hil.runtime.bus import open_bus
    from sea_hil.runtime.inspect import estop

    cfg = resolve_config(args)
    spec = bus_spec(args, cfg)
    bus = open_bus(spec)
    try:
        out = estop(cfg, bus)
    finally:
        bus.shutdown()
    print(to_json(out) if args.json else
          f"estop on {spec}: quick stop {out['quick_stop']}, NMT stop sent to all nodes")
    return EXIT_OK


# ----------------------------------------------------------------- parser and main


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sea-hil",
        description="L1-adaptive resonance-ratio control of a series elastic actuator: "
        "offline simulation, CANopen HIL runs against a drive or the emulator, logs and reports.",
        epilog="Exit codes: 0 ok, 1 safety fault, 2 bad usage or config, 3 bus/device error.",
    )
    p.add_argument("--version", action="version", version=f"sea-hil {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)

    sp = sub.add_parser("sim", help="closed loop offline (controller + model, no CAN)",
                        description="Simulate the controller against the SEA model, no CAN. "
                        "Deterministic: the same inputs give the same output, bit for bit.")
    add_config_arg(sp)
    add_controller_args(sp)
    add_plant_args(sp)
    add_faults_arg(sp, "plant side only: wall, load")
    sp.add_argument("--compare", action="store_true",
                    help="RRC against L1-RRC (and L1-RRC-GC) at 0.75, 1.5 and 2.25 kg")
    sp.add_argument("--json", action="store_true", help="print one JSON object (a list with "
                    "--compare)")
    add_out_arg(sp, default_on=False)
    sp.set_defaults(func=cmd_sim)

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
                        epilog="Exit codes: 0 ok, 1 safety fault, 2 bad usage or config, "
                        "3 bus/device error, 130 interrupted (drive brought down).")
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
    rp.add_argument("--json", action="store_true",
                    help="print the metrics, timing and bus figures as one JSON object (in "
                    "lockstep only figures of the cycle data, so two runs print identical JSON; "
                    "wall-clock timing is in the MCAP log)")
    add_out_arg(rp, default_on=True)
    rp.set_defaults(func=cmd_run)

    dp = sub.add_parser("demo", help="the paper's comparison over the CAN stack, in one process",
                        description="RRC against L1-RRC (and L1-RRC-GC) at 0.75, 1.5 and 2.25 kg, "
                        "each run over the full CAN stack (controller, CiA 402 drive and CiA 406 "
                        "encoder emulated on a virtual bus, lockstep). Needs no privileges.")
    add_config_arg(dp)
    dp.add_argument("--json", action="store_true", help="print the rows as JSON")
    add_out_arg(dp, default_on=True)
    dp.set_defaults(func=cmd_demo)

    stp = sub.add_parser("status", help="nodes on the bus, drive state and faults, encoder")
    add_config_arg(stp)
    add_bus_arg(stp)
    stp.add_argument("--listen", type=float, default=1.0, metavar="S",
                     help="how long to listen for heartbeats (default 1 s)")
    stp.add_argument("--json", action="store_true")
    stp.set_defaults(func=cmd_status)

    esp = sub.add_parser("estop", help="quick stop the drive and NMT-stop every node at once")
    add_config_arg(esp)
    add_bus_arg(esp)
    esp.add_argument("--json", action="store_true")
    esp.set_defaults(func=cmd_estop)

    cp = sub.add_parser("config", help="configuration tools")
    csub = cp.add_subparsers(dest="config_command", metavar="ACTION", required=True)
    cc = csub.add_parser("check", help="validate a YAML file and print the resolved configuration")
    cc.add_argument("file", metavar="FILE|NAME", nargs="+",
                    help="one or more files or names, merged in order")
    cc.set_defaults(func=cmd_config_check)
    cl = csub.add_parser("list", help="the named configurations, for --config NAME")
    cl.set_defaults(func=cmd_config_list)

    from sea_hil.cli_report import add_report_parsers

    add_report_parsers(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        resolve_config_names(args)
        code: int = args.func(args)
        return code
    except (ConfigError, UsageError) as exc:
        print(f"sea-hil: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BusError as exc:
        print(f"sea-hil: bus error: {exc}", file=sys.stderr)
        return EXIT_BUS
    except SafetyFault as exc:
        print(f"sea-hil: safety fault: {exc}", file=sys.stderr)
        return EXIT_FAULT
    except SeaHilError as exc:
        print(f"sea-hil: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("sea-hil: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # e.g. `sea-hil sim --json | head`
        sys.stderr.close()
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
