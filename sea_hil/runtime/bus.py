"""Opening a python-can bus from ``INTERFACE:CHANNEL`` with clear errors.

Raises UsageError (exit 2) for a spec that cannot name a bus, and BusError (exit 3) when a
well-formed bus cannot be opened. ``udp_multicast`` is refused outside a private network
namespace whose only interface is ``lo`` (multicast must never leave this machine).
"""

from __future__ import annotations

import errno
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can

from sea_hil.config import BusConfig
from sea_hil.errors import BusError, UsageError

MULTICAST_GROUP = "239.74.163.2"  # python-can's default IPv4 group for udp_multicast


@dataclass(frozen=True)
class BusSpec:
    interface: str
    channel: str
    bitrate: int = 1_000_000

    def __str__(self) -> str:
        return f"{self.interface}:{self.channel}"


def parse_bus(text: str, bitrate: int = 1_000_000) -> BusSpec:
    """``socketcan:can0``, ``virtual:sea``, ``udp_multicast:239.74.163.2`` → BusSpec.

    ``udp_multicast`` alone means its default group. Raises UsageError for anything else.
    """
    interface, _, channel = text.partition(":")
    interface = interface.strip()
    valid = sorted(can.interfaces.VALID_INTERFACES)
    if interface not in valid:
        raise UsageError(
            f"--bus {text!r}: unknown interface {interface!r}; expected INTERFACE:CHANNEL with "
            f"INTERFACE one of {', '.join(valid)} (e.g. socketcan:can0, virtual:sea)"
        )
    if not channel.strip() and interface == "udp_multicast":
        channel = MULTICAST_GROUP
    if not channel.strip():
        raise UsageError(
            f"--bus {text!r}: missing channel; expected INTERFACE:CHANNEL, "
            f"e.g. {interface}:{'can0' if interface == 'socketcan' else 'sea'}"
        )
    return BusSpec(interface, channel.strip(), bitrate)


def from_config(cfg: BusConfig) -> BusSpec:
    return parse_bus(f"{cfg.interface}:{cfg.channel}", cfg.bitrate)


def only_loopback() -> bool:
    """True when this network namespace has no interface but ``lo``."""
    try:
        names = {p.name for p in Path("/sys/class/net").iterdir()}
    except OSError:
        return False
    return names <= {"lo"}


def open_bus(spec: BusSpec, **kwargs: Any) -> can.BusABC:
    """Open the bus. Raises BusError with the reason (and what to do) when it cannot."""
    if spec.interface == "udp_multicast" and not only_loopback():
        raise UsageError(
            "udp_multicast is allowed only inside a private network namespace whose only "
            "interface is lo (ip netns add NS; ip -n NS link set lo up; "
            "ip -n NS route add 239.0.0.0/8 dev lo; ip netns exec NS sea-hil ...)"
        )
    options: dict[str, Any] = dict(kwargs)
    if spec.interface == "virtual":
        options.setdefault("receive_own_messages", False)
    elif spec.interface == "udp_multicast":
        options.setdefault("receive_own_messages", False)
        options.setdefault("hop_limit", 0)
    elif spec.interface not in ("socketcan",):
        options.setdefault("bitrate", spec.bitrate)
    try:
        return can.Bus(interface=spec.interface, channel=spec.channel, **options)
    except OSError as exc:
        if exc.errno == errno.EAFNOSUPPORT:
            raise BusError(
                f"{spec}: this kernel has no SocketCAN (AF_CAN unsupported); use "
                "virtual:NAME, or tools/vm/vcan-vm for a real vcan0"
            ) from None
        if exc.errno in (errno.ENODEV, errno.ENXIO):
            hint = (
                " (create it with tools/vcan-setup.sh)" if spec.channel.startswith("vcan") else ""
            )
            raise BusError(f"{spec}: no such CAN interface{hint}") from None
        raise BusError(
            f"{spec}: cannot open: {os.strerror(exc.errno) if exc.errno else exc}"
        ) from None
    except (can.CanError, ValueError, ImportError) as exc:
        raise BusError(f"{spec}: cannot open: {exc}") from None
