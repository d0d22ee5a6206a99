"""``sea-hil config``: configuration tools."""

from __future__ import annotations

import argparse
from typing import Any

from sea_hil.cli.common import EXIT_OK
from sea_hil.config import load_config, to_yaml
from sea_hil.config_files import find_config, listing


def add_parsers(sub: Any) -> None:
    """Add ``config`` (and its actions) to the ``sea-hil`` subcommands."""
    cp = sub.add_parser("config", help="configuration tools")
    csub = cp.add_subparsers(dest="config_command", metavar="ACTION", required=True)
    cc = csub.add_parser("check", help="validate a YAML file and print the resolved configuration")
    cc.add_argument("file", metavar="FILE|NAME", nargs="+",
                    help="one or more files or names, merged in order")
    cc.set_defaults(func=cmd_config_check)
    cl = csub.add_parser("list", help="the named configurations, for --config NAME")
    cl.set_defaults(func=cmd_config_list)


def cmd_config_check(args: argparse.Namespace) -> int:
    cfg = load_config([find_config(f) for f in args.file])
    print(to_yaml(cfg), end="")
    return EXIT_OK


def cmd_config_list(args: argparse.Namespace) -> int:
    print(listing())
    return EXIT_OK


def resolve_config_names(args: argparse.Namespace) -> None:
    """Each ``--config NAME`` becomes its file (an existing path wins; ConfigError else)."""
    if getattr(args, "config", None):
        args.config = [str(find_config(c)) for c in args.config]
