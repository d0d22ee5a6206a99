"""``sea-hil``: the command line for bench operators (parsing and printing only).

One module per command family: ``sim`` (sim, demo), ``hil`` (run, emulate), ``status``
(status, estop), ``report`` (report, replay), ``config``; shared arguments in ``common``,
output formats in ``output``.

Exit codes: 0 ok, 1 the run ended in a safety fault, 2 bad usage or configuration,
3 bus or device error.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from sea_hil import __version__
from sea_hil.cli import config, hil, report, sim, status
from sea_hil.cli.common import EXIT_BUS, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE
from sea_hil.errors import BusError, ConfigError, SeaHilError, UsageError


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sea-hil",
        description="L1-adaptive resonance-ratio control of a series elastic actuator: "
        "offline simulation, CANopen HIL runs against a drive or the emulator, logs and reports.",
        epilog="Exit codes: 0 ok, 1 safety fault, 2 bad usage or config, 3 bus/device error.",
    )
    p.add_argument("--version", action="version", version=f"sea-hil {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)
    sim.add_sim_parser(sub)
    hil.add_parsers(sub)  # emulate, run
    sim.add_demo_parser(sub)
    status.add_parsers(sub)  # status, estop
    config.add_parsers(sub)
    report.add_parsers(sub)  # report, replay
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        config.resolve_config_names(args)
        code: int = args.func(args)
        return code
    except (ConfigError, UsageError) as exc:
        print(f"sea-hil: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BusError as exc:
        print(f"sea-hil: bus error: {exc}", file=sys.stderr)
        return EXIT_BUS
    except SeaHilError as exc:
        print(f"sea-hil: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("sea-hil: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # e.g. `sea-hil sim --json | head`
        sys.stderr.close()
        return EXIT_OK
