"""What the ``sea-hil`` subcommands share: exit codes, argument helpers, config and bus."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from sea_hil.compare import CONTROLLERS
from sea_hil.config import DEFAULT_BITRATE, Config, load_config, override
from sea_hil.errors import UsageError
from sea_hil.exit_codes import ExitCode, ExitStatus
from sea_hil.injection import Side
from sea_hil.record.recorder import RecordSink
from sea_hil.record.timing_replay import read_replays
from sea_hil.runtime.bus import BusRequest, BusSpec, ignored_settings, parse_option, resolve_bus
from sea_hil.runtime.session import default_log_path

#: The exit codes (sea_hil/exit_codes.py has the table and which wins when several apply).
EXIT_OK, EXIT_FAULT, EXIT_USAGE = ExitCode.OK, ExitCode.SAFETY_FAULT, ExitCode.USAGE
EXIT_BUS, EXIT_INTERNAL, EXIT_INTERRUPTED = ExitCode.BUS, ExitCode.INTERNAL, ExitCode.INTERRUPTED


def exit_status(args: argparse.Namespace) -> ExitStatus:
    """The command's ExitStatus (``main`` makes it): a command records there what it knows
    (a safety fault, an incomplete log) so that a later error does not hide it."""
    status = getattr(args, "exit_status", None)
    if not isinstance(status, ExitStatus):
        status = args.exit_status = ExitStatus()
    return status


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


BUS_HELP = (
    "Which bus, key by key: these flags, then a bus: section in a --config file (e.g. "
    "config/buses/bench.yaml; keys interface, channel, bitrate, fd, options), then python-can's "
    "own configuration (CAN_INTERFACE, CAN_CHANNEL, CAN_BITRATE, CAN_CONFIG; ~/.canrc, ~/.can, "
    "/etc/can.conf). There is no default bus: with none of them the command exits 2."
)


def add_bus_arg(p: argparse.ArgumentParser) -> None:
    """The python-can bus flags, named as python-can's own tools name them."""
    g = p.add_argument_group("CAN bus (python-can)", BUS_HELP)
    g.add_argument(
        "--bus", metavar="IFACE:CHANNEL",
        help="short for -i IFACE -c CHANNEL, e.g. socketcan:can0 (bench), socketcan:vcan0 (CI), "
        "virtual:sea (one process), udp_multicast (two processes, private network namespace "
        "only)",
    )
    g.add_argument("-i", "--interface", metavar="IFACE",
                   help="python-can interface, e.g. socketcan, pcan, kvaser, slcan, gs_usb")
    g.add_argument("-c", "--channel", metavar="CHANNEL",
                   help="python-can channel, e.g. can0, PCAN_USBBUS1, 0, /dev/ttyACM0")
    g.add_argument("-b", "--bitrate", type=int, metavar="BIT_S",
                   help=f"nominal bitrate in bit/s (default {DEFAULT_BITRATE}, also what bus-load "
                   "figures assume); SocketCAN ignores it: set it with `ip link set can0 type can "
                   "bitrate N`")
    g.add_argument("--fd", action="store_true", default=None,
                   help="open the bus in CAN FD mode where the interface supports it (python-can "
                   "fd=True; data_bitrate etc. with --bus-option); sea-hil still sends classic "
                   "CANopen frames, so the bus can carry FD traffic of others")
    g.add_argument("--bus-option", action="append", metavar="KEY=VALUE", default=[],
                   help="one more can.Bus keyword, typed as in ~/.canrc (int, float, true/false, "
                   "else text), e.g. tty_baudrate=115200 (slcan), index=0 (gs_usb); repeatable")


def bus_request(args: argparse.Namespace) -> BusRequest:
    """The bus flags of a command line (see add_bus_arg)."""
    return BusRequest(
        short=getattr(args, "bus", None),
        interface=getattr(args, "interface", None),
        channel=getattr(args, "channel", None),
        bitrate=getattr(args, "bitrate", None),
        fd=getattr(args, "fd", None),
        options=tuple(parse_option(o) for o in getattr(args, "bus_option", None) or ()),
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
    """The bus of the flags, else of the YAML, else of python-can's configuration; prints a
    note for each setting the interface ignores. Raises UsageError when none names a bus."""
    spec = resolve_bus(bus_request(args), cfg.bus)
    for note in ignored_settings(spec):
        print(f"sea-hil: note: {note}", file=sys.stderr)
    return spec


def with_bus(cfg: Config, spec: BusSpec) -> Config:
    """``cfg`` with the bus that is used (so the log's configuration shows it, and bus-load
    figures use its bitrate). Raises ConfigError for a bitrate out of range."""
    keys = {"bus.interface": spec.interface, "bus.channel": spec.channel, "bus.fd": spec.fd}
    if spec.bitrate is not None:
        keys["bus.bitrate"] = spec.bitrate
    return override(cfg, spec.origin("bitrate") if spec.bitrate is not None else "the bus",
                    **keys)  # fmt: skip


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


def with_exit(m: dict[str, Any], status: ExitStatus) -> dict[str, Any]:
    """A run summary for ``run --json`` with the command's exit code and causes (``exit_code``,
    ``exit_causes``; ``report --json`` prints the summary without them)."""
    return {**m, "exit_code": int(status.code), "exit_causes": status.to_json()}


def run_exit_status(
    args: argparse.Namespace, m: dict[str, Any], sink: RecordSink, path: Path | None
) -> ExitStatus:
    """The command's ExitStatus with what a finished run adds: its trip (1), a stop by signal
    (130), an incomplete log (2, storage). Warns about dropped log records."""
    status = exit_status(args)
    if m["exit"] == "fault":
        f = (m.get("faults") or [{}])[0]
        status.add(EXIT_FAULT, f"{f.get('reason', '?')} at {f.get('t_s', math.nan):.3f} s")
    elif m["exit"] == "interrupted":
        status.add(EXIT_INTERRUPTED, "stopped by a signal; the drive was brought down")
    if path is not None:
        report_dropped(sink, path)
        if sink.stats.error:
            status.add(EXIT_USAGE, f"the log {path} is incomplete: {sink.stats.error}")
    return status
