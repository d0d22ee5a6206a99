"""Is a bus real hardware? Decided by the kind of interface, never by its name.

Not hardware: python-can's ``virtual`` and ``udp_multicast`` interfaces, and SocketCAN links
whose kernel link kind is ``vcan`` (``ip -j -details link show dev IF`` → ``linkinfo.info_kind``).
Everything else is hardware, including a SocketCAN link whose kind cannot be read (fail safe):
``run`` asks before it enables the drive there and ``emulate`` refuses to answer on it.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from collections.abc import Callable
from dataclasses import dataclass

from sea_hil.runtime.bus import BusSpec

#: Reads the kernel link kind of a network interface (``vcan``, ``can``, ``gs_usb``…);
#: None when it cannot tell. Tests pass a stand-in.
LinkKindReader = Callable[[str], str | None]

SOFTWARE_INTERFACES = frozenset({"virtual", "udp_multicast"})
SOFTWARE_LINK_KINDS = frozenset({"vcan"})


def ip_link_kind(ifname: str) -> str | None:
    """The link kind of ``ifname`` from iproute2 (``ip -j -details link show dev IF``); a
    real CAN controller has ``can``, a plain interface none (``"none"``); None when ``ip`` is
    missing, fails within 2 s, or the interface does not exist."""
    ip = shutil.which("ip")
    if ip is None:
        return None
    try:
        done = subprocess.run([ip, "-j", "-details", "link", "show", "dev", ifname],
                              capture_output=True, text=True, timeout=2, check=True)  # fmt: skip
        links = json.loads(done.stdout)
    except (OSError, subprocess.SubprocessError, ValueError):
        return None
    if not isinstance(links, list) or not links or not isinstance(links[0], dict):
        return None
    info = links[0].get("linkinfo") or {}
    kind = info.get("info_kind") if isinstance(info, dict) else None
    return kind if isinstance(kind, str) else "none"


@dataclass(frozen=True)
class BusKind:
    """What the bus is: ``kind`` is the python-can interface, or for SocketCAN the link kind
    (``socketcan/vcan``, ``socketcan/can``, ``socketcan/unknown``)."""

    kind: str
    hardware: bool

    def __str__(self) -> str:
        return f"{self.kind} ({'hardware' if self.hardware else 'no hardware'})"


def bus_kind(spec: BusSpec, link_kind: LinkKindReader | None = None) -> BusKind:
    """Classify ``spec``; ``link_kind`` (default ``ip_link_kind``) reads a SocketCAN link's
    kind."""
    if spec.interface in SOFTWARE_INTERFACES:
        return BusKind(spec.interface, hardware=False)
    if spec.interface != "socketcan":
        return BusKind(spec.interface, hardware=True)
    kind = (link_kind or ip_link_kind)(spec.channel)
    return BusKind(f"socketcan/{kind or 'unknown'}", hardware=kind not in SOFTWARE_LINK_KINDS)
