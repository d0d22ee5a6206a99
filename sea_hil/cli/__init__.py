"""``sea-hil``: the command line for bench operators (parsing and printing only).

One module per command family: ``sim`` (sim, demo), ``hil`` (run, emulate), ``status``
(status, estop), ``report`` (report, replay), ``config``; shared arguments in ``common``,
output formats in ``output``.

Exit codes: sea_hil/exit_codes.py (0 ok, 1 safety fault, 2 usage/config/storage, 3 bus or
device, 4 internal error, 130 interrupted; the worst wins); what stderr says and the traceback
file of exit 4: ``exits``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from sea_hil import __version__
from sea_hil.cli import config, hil, report, sim, status
from sea_hil.cli.common import EXIT_OK, exit_status
from sea_hil.cli.exits import EXIT_EPILOG, report_exception
from sea_hil.cli.help import HelpParser


def build_parser() -> argparse.ArgumentParser:
    p = HelpParser(  # every subcommand's --help shows its defaults
        prog="sea-hil",
        description="L1-adaptive resonance-ratio control of a series elastic actuator: "
        "offline simulation, CANopen HIL runs against a drive or the emulator, logs and reports.",
        epilog=EXIT_EPILOG,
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
    """Run one command; its exit code (sea_hil/exit_codes.py), the worst of what happened."""
    parser = build_parser()
    args = parser.parse_args(argv)
    outcome = exit_status(args)
    try:
        config.resolve_config_names(args)
        outcome.add(args.func(args))
    except BrokenPipeError:  # e.g. `sea-hil sim --json | head`
        sys.stderr.close()
        return EXIT_OK
    except (Exception, KeyboardInterrupt) as exc:
        report_exception(exc, outcome, sys.argv if argv is None else ["sea-hil", *argv])
    if len(outcome.causes) > 1:
        print(f"sea-hil: {outcome.summary()}", file=sys.stderr)
    return int(outcome.code)
