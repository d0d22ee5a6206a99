"""``sea-hil config``: configuration tools."""

from __future__ import annotations

import argparse
from typing import Any

from sea_hil.cli.common import EXIT_OK
from sea_hil.config import load_config, to_yaml


def add_parsers(sub: Any) -> None:
    """Add ``config`` (and its actions) to the ``sea-hil`` subcommands."""
    cp = sub.add_parser("config", help="configuration tools")
    csub = cp.add_subparsers(dest="config_command", metavar="ACTION", required=True)
    cc = csub.add_parser("check", help="validate a YAML file and print the resolved configuration")
    cc.add_argument("file", metavar="FILE", nargs="+", help="one or more files, merged in order")
    cc.set_defaults(func=cmd_config_check)


def cmd_config_check(args: argparse.Namespace) -> int:
    cfg = load_config(args.file)
    print(to_yaml(cfg), end="")
    return EXIT_OK
