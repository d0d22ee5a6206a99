"""``sea-hil status`` and ``sea-hil estop``: operator tools on a live bus."""

from __future__ import annotations

import argparse
from typing import Any

from sea_hil.cli.common import (
    EXIT_OK,
    add_bus_arg,
    add_config_arg,
    add_json_arg,
    bus_spec,
    resolve_config,
)
from sea_hil.cli.output import to_json
from sea_hil.runtime.bus import BusSpec, open_bus
from sea_hil.runtime.probe import estop, status


def add_parsers(sub: Any) -> None:
    """Add ``status`` and ``estop`` to the ``sea-hil`` subcommands."""
    stp = sub.add_parser("status", help="nodes on the bus, drive state and faults, encoder")
    add_config_arg(stp)
    add_bus_arg(stp)
    stp.add_argument("--listen", type=float, default=1.0, metavar="S",
                     help="how long to listen for heartbeats (default 1 s)")
    add_json_arg(stp)
    stp.set_defaults(func=cmd_status)

    esp = sub.add_parser("estop", help="quick stop the drive and NMT-stop every node at once")
    add_config_arg(esp)
    add_bus_arg(esp)
    add_json_arg(esp)
    esp.set_defaults(func=cmd_estop)


def status_text(spec: BusSpec, out: dict[str, Any]) -> str:
    """``status``'s findings for the terminal."""
    lines = [f"status of {spec}",
             "  heartbeats: " + (", ".join(f"node {n} {s}" for n, s in
                                          out["nodes_seen"].items()) or "none")]
    for key in ("drive", "encoder"):
        d = out[key]
        lines.append(f"  {key} (node {d['node']}): " + ", ".join(
            f"{k} {v}" for k, v in d.items() if k != "node" and v is not None))
    lines += [f"  EMCY node {e['node']}: {e['code']} {e['name']}" for e in out["emcy"]]
    return "\n".join(lines)


def cmd_status(args: argparse.Namespace) -> int:
    cfg = resolve_config(args)
    spec = bus_spec(args, cfg)
    bus = open_bus(spec)
    try:
        out = status(cfg, bus, args.listen)
    finally:
        bus.shutdown()
    print(to_json(out) if args.json else status_text(spec, out))
    return EXIT_OK


def cmd_estop(args: argparse.Namespace) -> int:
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
