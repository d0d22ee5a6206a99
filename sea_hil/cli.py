"""``sea-hil``: the command line for bench operators.

Exit codes: 0 ok, 1 the run ended in a safety fault, 2 bad usage or configuration,
3 bus or device error.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from sea_hil import __version__
from sea_hil.cli_format import compare_table, metrics_table, to_json
from sea_hil.config import Config, load_config, override, to_yaml
from sea_hil.errors import BusError, ConfigError, SafetyFault, SeaHilError, UsageError

EXIT_OK, EXIT_FAULT, EXIT_USAGE, EXIT_BUS = 0, 1, 2, 3
COMPARE_LOADS_KG = (0.75, 1.5, 2.25)
CONTROLLERS = ("rrc", "l1rrc", "l1rrc-gc")


# ----------------------------------------------------------------- shared argument helpers


def add_config_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--config", metavar="FILE", action="append",
        help="YAML configuration (any subset of sections; the rest keeps the paper's "
        "defaults). Repeat to merge several files in order, e.g. a plant, a controller and "
        "a scenario from config/",
    )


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
    }
    for attr, key in pairs.items():
        value = getattr(args, attr, None)
        if value is not None:
            cfg = override(cfg, f"--{attr.replace('_', '-')}", **{key: value})
    return cfg


# ----------------------------------------------------------------- subcommands


def cmd_config_check(args: argparse.Namespace) -> int:
    cfg = load_config(args.file)
    print(to_yaml(cfg), end="")
    return EXIT_OK


def cmd_sim(args: argparse.Namespace) -> int:
    from sea_hil.sim import simulate

    cfg = resolve_config(args)
    if args.compare:
        rows = compare_runs(cfg)
        print(to_json(rows) if args.json else compare_table(rows))
        return EXIT_FAULT if any(r["metrics"]["faults"] for r in rows) else EXIT_OK
    result = simulate(cfg)
    m = result.metrics()
    if args.json:
        print(to_json(m))
    else:
        print(f"sim: {cfg.controller.kind}, load {cfg.plant.load_kg:g} kg, "
              f"{cfg.scenario.trajectory} to {cfg.scenario.target_deg:g}°, "
              f"{cfg.scenario.duration_s:g} s")
        print(metrics_table(m))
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
    sp.add_argument("--compare", action="store_true",
                    help="RRC against L1-RRC (and L1-RRC-GC) at 0.75, 1.5 and 2.25 kg")
    sp.add_argument("--json", action="store_true", help="print one JSON object (a list with "
                    "--compare)")
    sp.set_defaults(func=cmd_sim)

    cp = sub.add_parser("config", help="configuration tools")
    csub = cp.add_subparsers(dest="config_command", metavar="ACTION", required=True)
    cc = csub.add_parser("check", help="validate a YAML file and print the resolved configuration")
    cc.add_argument("file", metavar="FILE", nargs="+", help="one or more files, merged in order")
    cc.set_defaults(func=cmd_config_check)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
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
        return 130


if __name__ == "__main__":
    sys.exit(main())
