"""Is a bus real hardware? Decided by the kind of interface, never by its name.

Not hardware: python-can's ``virtual`` and ``udp_multicast`` interfaces, and SocketCAN links
whose kernel link kind is ``vcan`` (rtnetlink ``IFLA_INFO_KIND``, what
``ip -j -details link show dev IF`` prints as ``linkinfo.info_kind``; iproute2 is the fallback).
Everything else is hardware, including a SocketCAN link whose kind cannot be read (fail safe):
``run`` asks before it enables the drive there and ``emulate`` refuses to answer on it.
"""

from __future__ import annotations

import json
import shutil
import socket
import struct
import subprocess
from collections.abc import Callable
from dataclasses import dataclass

from sea_hil.runtime.bus import BusSpec

#: Reads the kernel link kind of a network interface (``vcan``, ``can``, ``gs_usb``…);
#: None when it cannot tell. Tests pass a stand-in.
LinkKindReader = Callable[[str], str | None]

SOFTWARE_INTERFACES = frozenset({"virtual", "udp_multicast"})
SOFTWARE_LINK_KINDS = frozenset({"vcan"})


RTM_NEWLINK, RTM_GETLINK, NLM_F_REQUEST = 16, 18, 1
IFLA_LINKINFO, IFLA_INFO_KIND = 18, 1
_NLMSG = struct.Struct("=IHHII")  # length, type, flags, sequence, port id
_IFINFO = struct.Struct("=BxHiII")  # family, type, index, flags, change mask
_RTATTR = struct.Struct("=HH")  # length, type


def _attributes(data: bytes) -> dict[int, bytes]:
    """rtnetlink attributes (type → payload), 4-byte aligned."""
    out, at = {}, 0
    while at + _RTATTR.size <= len(data):
        length, kind = _RTATTR.unpack_from(data, at)
        if length < _RTATTR.size:
            break
        out[kind & 0x3FFF] = data[at + _RTATTR.size : at + length]
        at += (length + 3) & ~3
    return out


def netlink_link_kind(ifname: str) -> str | None:
    """The link kind of ``ifname`` from the kernel (RTM_GETLINK): ``vcan``, ``can``…; ``"none"``
    for an interface without one; None when it cannot tell (no such interface, no netlink)."""
    try:
        index = socket.if_nametoindex(ifname)
        with socket.socket(socket.AF_NETLINK, socket.SOCK_RAW, 0) as sock:  # NETLINK_ROUTE
            sock.settimeout(2.0)
            body = _IFINFO.pack(socket.AF_UNSPEC, 0, index, 0, 0)
            sock.send(_NLMSG.pack(_NLMSG.size + len(body), RTM_GETLINK, NLM_F_REQUEST, 1, 0) + body)
            reply = sock.recv(65536)
    except (OSError, AttributeError, ValueError):  # AttributeError: no AF_NETLINK here
        return None
    if len(reply) < _NLMSG.size + _IFINFO.size:
        return None
    length, kind, _, _, _ = _NLMSG.unpack_from(reply)
    if kind != RTM_NEWLINK:
        return None
    attrs = _attributes(reply[_NLMSG.size + _IFINFO.size : length])
    info = _attributes(attrs.get(IFLA_LINKINFO, b""))
    name = info.get(IFLA_INFO_KIND)
    return name.rstrip(b"\0").decode(errors="replace") if name else "none"


def link_kind(ifname: str) -> str | None:
    """The kernel's link kind of ``ifname`` (netlink, else iproute2); None when unknown."""
    return netlink_link_kind(ifname) or ip_link_kind(ifname)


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


def bus_kind(spec: BusSpec, reader: LinkKindReader | None = None) -> BusKind:
    """Classify ``spec``; ``reader`` (default ``link_kind``) reads a SocketCAN link's kind."""
    if spec.interface in SOFTWARE_INTERFACES:
        return BusKind(spec.interface, hardware=False)
    if spec.interface != "socketcan":
        return BusKind(spec.interface, hardware=True)
    kind = (reader or link_kind)(spec.channel)
    return BusKind(f"socketcan/{kind or 'unknown'}", hardware=kind not in SOFTWARE_LINK_KINDS)
