"""What the ``sea-hil`` subcommands share: exit codes, argument helpers, config and bus."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sea_hil.compare import CONTROLLERS
from sea_hil.config import Config, load_config, override
from sea_hil.errors import UsageError
from sea_hil.injection import Side
from sea_hil.record.recorder import RecordSink
from sea_hil.record.timing_replay import read_replays
from sea_hil.runtime.bus import BusSpec, from_config, parse_bus
from sea_hil.runtime.session import default_log_path

EXIT_OK, EXIT_FAULT, EXIT_USAGE, EXIT_BUS, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


def add_config_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--config", metavar="FILE|NAME", action="append",
        help="YAML configuration (any subset of sections; the rest keeps the paper's "
        "defaults): a file, or a name from `sea-hil config list` (e.g. paper, "
        "controllers/l1rrc-T5ms). Repeat to merge several in order, e.g. a plant, a "
        "controller and a scenario",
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
    p.add_argument("--target-deg", type=float, metavar="DEG",
                   help="step target q_d, an absolute link angle")
    p.add_argument("--duration", type=float, metavar="S", help="run length in seconds")


def add_faults_arg(p: argparse.ArgumentParser, sides: str) -> None:
    p.add_argument(
        "--faults", metavar="SPEC",
        help=f"inject faults ({sides}): comma-separated NAME[=VALUE][@START_S[+DURATION_S]], "
        "e.g. 'wall=45:5000,load=3@1' (plant), 'drop=0.01,delay=2@1+0.1,freeze=link@1,"
        "noise=3,emcy=0x2310@1,hbstop=drive@1' (emulator), 'enobufs=0.05,rxerror@1' (host), "
        "'seed=7'; see sea_hil/injection.py",
    )


def check_faults(cfg: Config, command: str, lockstep: bool = True) -> None:
    """Exit 2 for faults this command cannot apply (they belong to another process); reads
    the recorded errors of a ``jitter=replay:`` (``timing_replay.read_replays``)."""
    sides = {"sim": (Side.PLANT, Side.TIMING), "emulate": (Side.PLANT, Side.DEVICE, Side.TIMING),
             "run": (Side.HOST, Side.TIMING)}  # fmt: skip
    cfg.faults.plan.check_sides(sides[command], f"sea-hil {command}")
    timing = cfg.faults.plan.of(Side.TIMING)
    if timing and not lockstep:
        raise UsageError(f"sea-hil {command}: timing faults ({timing[0].text!r}) need "
                         "--lockstep on both nodes (real time has timing of its own)")  # fmt: skip
    read_replays(cfg.faults)


def add_bus_arg(p: argparse.ArgumentParser, required: bool = True) -> None:
    p.add_argument(
        "--bus", metavar="IFACE:CHANNEL", required=required,
        help="python-can bus, e.g. socketcan:can0 (bench), socketcan:vcan0 (CI), virtual:sea "
        "(one process), udp_multicast (two processes, private network namespace only)",
    )


def add_json_arg(p: argparse.ArgumentParser, text: str | None = None) -> None:
    p.add_argument("--json", action="store_true", help=text)


def add_out_arg(p: argparse.ArgumentParser, default_on: bool) -> None:
    what = ("default: a timestamped file under runs/" if default_on else "default: no log")
    p.add_argument("--out", metavar="FILE.mcap", help=f"write an MCAP log of the run ({what})")
    if default_on:
        p.add_argument("--no-log", action="store_true", help="do not write an MCAP log")


def log_path(args: argparse.Namespace, command: str) -> Path | None:
    """The MCAP log of a run: ``--out``, none with ``--no-log``, else a timestamped file."""
    if getattr(args, "out", None):
        return Path(args.out)
    if getattr(args, "no_log", True):
        return None
    return default_log_path(command)


def bus_spec(args: argparse.Namespace, cfg: Config) -> BusSpec:
    """The bus of ``--bus``, else the configuration's."""
    if getattr(args, "bus", None):
        return parse_bus(args.bus, cfg.bus.bitrate)
    return from_config(cfg.bus)


def positive_duration(args: argparse.Namespace) -> None:
    d = getattr(args, "duration", None)
    if d is not None and not d > 0:
        raise UsageError(f"--duration must be positive, got {d:g}")


#: Command-line attributes and the configuration keys they override.
OVERRIDES = {
    "controller": "controller.kind",
    "load_kg": "plant.load_kg",
    "target_deg": "scenario.target_deg",
    "duration": "scenario.duration_s",
    "filter_T": "controller.l1.filter_T_s",
    "wall_deg": "plant.wall.position_deg",
    "wall_stiffness": "plant.wall.stiffness_nm_per_rad",
    "faults": "faults.spec",
}


def resolve_config(args: argparse.Namespace) -> Config:
    """The configuration file with the command-line overrides applied and checked."""
    positive_duration(args)
    cfg = load_config(getattr(args, "config", None))
    for attr, key in OVERRIDES.items():
        value = getattr(args, attr, None)
        if value is not None:
            cfg = override(cfg, f"--{attr.replace('_', '-')}", **{key: value})
    return cfg


def report_dropped(sink: RecordSink, path: Path) -> None:
    """Warn on stderr when the recorder dropped records or could not finish the log."""
    st = sink.stats
    if st.dropped:
        print(f"sea-hil: warning: {st.dropped} log records dropped (queue full) in {path}",
              file=sys.stderr)
    if st.error:
        print(f"sea-hil: warning: the log {path} is incomplete: {st.error}", file=sys.stderr)
