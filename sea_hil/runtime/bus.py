"""Which python-can bus to open, and opening it with clear errors.

:func:`resolve_bus` follows python-can's conventions, key by key: the command line
(``--bus IFACE:CHANNEL`` or ``-i/-c``, ``-b``, ``--fd``, ``--bus-option``), then a ``bus:``
section the user wrote in YAML, then python-can's own configuration (``can.util.load_config``:
``CAN_INTERFACE``/``CAN_CHANNEL``/``CAN_BITRATE``/``CAN_CONFIG``, ``~/.canrc``, ``~/.can``,
``/etc/can.conf``). There is no built-in bus: with none of them it raises UsageError.

Raises UsageError (exit 2) for a bus that cannot be named, and BusError (exit 3) when a
well-named bus cannot be opened. ``udp_multicast`` is refused outside a private network
namespace whose only interface is ``lo`` (multicast must never leave this machine).
"""

from __future__ import annotations

import errno
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can
import can.util

from sea_hil.config import DEFAULT_BITRATE, BusConfig, BusOption
from sea_hil.errors import BusError, UsageError

MULTICAST_GROUP = "239.74.163.2"  # python-can's default IPv4 group for udp_multicast

#: Where a setting came from, for messages (the YAML's file name is not known here).
PYTHON_CAN = "python-can's configuration (CAN_* variables, ~/.canrc)"

#: How to name a bus, for the message when none is named.
WAYS = (
    "give --bus IFACE:CHANNEL (or -i IFACE -c CHANNEL), a bus: section in a --config file "
    "(e.g. config/buses/bench.yaml), or python-can's configuration (CAN_INTERFACE and "
    "CAN_CHANNEL, or an interface and channel in ~/.canrc)"
)

#: Settings python-can takes but the interface does not use, and why.
IGNORED: dict[str, tuple[tuple[str, ...], str]] = {
    "socketcan": (("bitrate", "data_bitrate"),
                  "SocketCAN takes it from the link: ip link set CHANNEL type can bitrate N"),
    "virtual": (("bitrate", "data_bitrate"), "a virtual bus has no bitrate"),
    "udp_multicast": (("bitrate", "data_bitrate"), "udp_multicast has no bitrate"),
}

#: Keys of ``can.Bus`` that have their own flag; an option may set bitrate and fd (the flag
#: wins), never the interface or channel.
OWN_FLAGS = {"interface": "-i/--interface", "bustype": "-i/--interface",
             "channel": "-c/--channel", "bitrate": "-b/--bitrate", "fd": "--fd"}  # fmt: skip
NOT_OPTIONS = ("interface", "bustype", "channel")

#: Vendor libraries a python-can backend loads, for the message when it is missing.
VENDOR_LIBRARIES = {
    "kvaser": "Kvaser CANLIB (libcanlib.so, Kvaser's Linux driver package)",
    "pcan": "PEAK PCAN-Basic (libpcanbasic.so)",
    "vector": "Vector XL Driver Library (vxlapi64.dll, Windows only)",
    "ixxat": "IXXAT VCI (vcinpl2.dll / libvciapi.so)",
    "nican": "NI-CAN (nican.dll, Windows only)",
    "iscan": "IS-CAN (iscandrv)",
}


@dataclass(frozen=True)
class BusSpec:
    """A resolved python-can bus: what ``can.Bus`` is called with."""

    interface: str
    channel: str
    bitrate: int | None = None  # bit/s; None: not set (DEFAULT_BITRATE where it is used)
    fd: bool = False  # CAN FD mode (sea-hil's frames stay classic)
    options: tuple[tuple[str, object], ...] = ()  # more can.Bus keywords, in order
    origins: tuple[tuple[str, str], ...] = ()  # (setting, where it came from)

    def __str__(self) -> str:
        return f"{self.interface}:{self.channel}"

    def origin(self, key: str) -> str:
        """Where the setting ``key`` came from, e.g. ``-b/--bitrate`` or ``bus.bitrate``."""
        return dict(self.origins).get(key, "?")

    def kwargs(self) -> dict[str, object]:
        """The keywords of ``can.Bus`` besides interface and channel."""
        out: dict[str, object] = dict(self.options)
        if self.interface not in IGNORED:
            out["bitrate"] = DEFAULT_BITRATE if self.bitrate is None else self.bitrate
        if self.fd:
            out.update({"protocol": can.CanProtocol.CAN_FD} if self.interface == "virtual"
                       else {"fd": True})  # fmt: skip
        return out


@dataclass(frozen=True)
class BusRequest:
    """The bus settings of a command line; None: not given."""

    short: str | None = None  # --bus IFACE:CHANNEL
    interface: str | None = None
    channel: str | None = None
    bitrate: int | None = None
    fd: bool | None = None
    options: tuple[tuple[str, BusOption], ...] = field(default=())


def _check_interface(interface: str, where: str) -> None:
    valid = sorted(can.interfaces.VALID_INTERFACES)
    if interface not in valid:
        raise UsageError(f"{where} {interface!r}: unknown interface; one of "
                         f"{', '.join(valid)} (e.g. socketcan, virtual)")  # fmt: skip


def parse_bus(text: str, bitrate: int | None = None) -> BusSpec:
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


def parse_option(text: str) -> tuple[str, BusOption]:
    """``KEY=VALUE`` → (key, value typed as python-can types ``~/.canrc`` values: int, float,
    true/false, else str), e.g. ``tty_baudrate=115200`` → 115200. Raises UsageError."""
    key, eq, value = text.partition("=")
    key = key.strip()
    if not eq or not key.isidentifier():
        raise UsageError(f"--bus-option {text!r}: expected KEY=VALUE, e.g. tty_baudrate=115200")
    if key in NOT_OPTIONS:
        raise UsageError(f"--bus-option {text!r}: use {OWN_FLAGS[key]} for {key}")
    return key, can.util.cast_from_string(value.strip())


def _given(request: BusRequest, written: BusConfig) -> tuple[dict[str, Any], dict[str, str]]:
    """The settings of the command line, then of the YAML, key by key, and where each is from."""
    given: dict[str, Any] = {}
    origins: dict[str, str] = {}
    if request.short is not None:
        if request.interface is not None or request.channel is not None:
            raise UsageError("--bus IFACE:CHANNEL is the short form of -i IFACE -c CHANNEL: "
                             "give one or the other")  # fmt: skip
        short = parse_bus(request.short)
        given.update(interface=short.interface, channel=short.channel)
        origins.update(interface="--bus", channel="--bus")
    for key in written.options:
        if key in NOT_OPTIONS:
            raise UsageError(f"bus.options.{key}: write bus.{key} instead (or {OWN_FLAGS[key]})")
    flags: dict[str, object] = {"interface": request.interface, "channel": request.channel,
                                "bitrate": request.bitrate, "fd": request.fd}  # fmt: skip
    yaml: dict[str, object] = {"interface": written.interface, "channel": written.channel,
                               "bitrate": written.bitrate, "fd": written.fd}  # fmt: skip
    sources: tuple[tuple[dict[str, object], str], ...] = (
        (flags, "flag"), (dict(request.options), "option"),
        (yaml, "yaml"), (dict(written.options), "yaml option"),
    )  # fmt: skip
    for values, kind in sources:
        for key, value in values.items():
            if value is not None and key not in given:
                given[key] = value
                origins[key] = _where(key, kind)
    if "interface" in given:
        _check_interface(given["interface"], origins["interface"])
    return given, origins


def _where(key: str, kind: str) -> str:
    """The name of a setting's source, e.g. ``-b/--bitrate``, ``bus.options.tty_baudrate``."""
    return {"flag": OWN_FLAGS.get(key, key), "option": f"--bus-option {key}",
            "yaml": f"bus.{key}", "yaml option": f"bus.options.{key}"}[kind]  # fmt: skip


def resolve_bus(request: BusRequest, written: BusConfig) -> BusSpec:
    """The bus to open: the command line, then the YAML, then python-can's configuration.

    Raises UsageError when no interface or channel is named anywhere, or a setting is bad.
    """
    given, origins = _given(request, written)
    try:
        found = dict(can.util.load_config(config=dict(given)))
    except can.CanInterfaceNotImplementedError as exc:
        if "interface" not in given and '"None"' in str(exc):
            raise UsageError(f"no CAN bus named: {WAYS}") from None
        raise UsageError(f"{PYTHON_CAN}: {exc}") from None
    except ValueError as exc:  # a bad port, CAN_CONFIG that is not JSON, …
        raise UsageError(f"{PYTHON_CAN}: {exc}") from None
    for key in found:
        origins.setdefault(key, PYTHON_CAN)
    interface = str(found.pop("interface"))
    channel = found.pop("channel", None)
    if channel is None and interface == "udp_multicast":
        channel = MULTICAST_GROUP
    if channel is None or not str(channel).strip():
        raise UsageError(f"no CAN channel named for interface {interface!r} "
                         f"(from {origins['interface']}): {WAYS}")  # fmt: skip
    bitrate = found.pop("bitrate", None)
    if bitrate is not None and (isinstance(bitrate, bool) or not isinstance(bitrate, int)):
        raise UsageError(f"{origins['bitrate']}: bitrate: expected an integer, got {bitrate!r}")
    fd = bool(found.pop("fd", False))
    return BusSpec(interface, str(channel).strip(), bitrate, fd, tuple(found.items()),
                   tuple(origins.items()))  # fmt: skip


def ignored_settings(spec: BusSpec) -> list[str]:
    """Settings python-can passes on but this interface does not use, one note each."""
    keys, why = IGNORED.get(spec.interface, ((), ""))
    settings = {"bitrate": spec.bitrate, **dict(spec.options)}
    return [f"{spec.interface} ignores {key} {settings[key]} ({spec.origin(key)}): {why}"
            + ("; bus-load figures use it" if key == "bitrate" else "")
            for key in keys if settings.get(key) is not None]  # fmt: skip


def only_loopback() -> bool:
    """True when this network namespace has no interface but ``lo``."""
    try:
        names = {p.name for p in Path("/sys/class/net").iterdir()}
    except OSError:
        return False
    return names <= {"lo"}


def open_bus(spec: BusSpec, **kwargs: Any) -> can.BusABC:
    """Open the bus (``kwargs`` are defaults below the spec's own options).

    Raises UsageError for udp_multicast outside a private namespace, an interface that needs
    more options, or ``--fd`` where the interface has no CAN FD; BusError with the reason (and
    what to do) when the bus cannot be opened.
    """
    if spec.interface == "udp_multicast" and not only_loopback():
        raise UsageError(
            "udp_multicast is allowed only inside a private network namespace whose only "
            "interface is lo (ip netns add NS; ip -n NS link set lo up; "
            "ip -n NS route add 239.0.0.0/8 dev lo; ip netns exec NS sea-hil ...)"
        )
    options: dict[str, Any] = {**kwargs, **spec.kwargs()}
    if spec.interface in ("virtual", "udp_multicast"):
        options.setdefault("receive_own_messages", False)
    if spec.interface == "udp_multicast":
        options.setdefault("hop_limit", 0)
    bus = _open(spec, options)
    if spec.fd and getattr(bus, "protocol", can.CanProtocol.CAN_FD) is can.CanProtocol.CAN_20:
        bus.shutdown()
        raise UsageError(f"{spec}: --fd: python-can's {spec.interface} interface opened a "
                         "classic CAN bus (no CAN FD there)")  # fmt: skip
    return bus


def _open(spec: BusSpec, options: Mapping[str, Any]) -> can.BusABC:
    """``can.Bus`` with python-can's configuration already applied (``ignore_config``)."""
    try:
        return can.Bus(interface=spec.interface, channel=spec.channel, ignore_config=True,
                       **options)  # fmt: skip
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
    except NameError as exc:  # python-can's kvaser backend when CANLIB did not load
        library = VENDOR_LIBRARIES.get(spec.interface, "the vendor's driver library")
        raise BusError(f"{spec}: cannot open: {library} is not installed or did not load "
                       f"(python-can: {exc})") from None  # fmt: skip
    except TypeError as exc:  # a backend missing keywords, e.g. socketcand's host and port
        raise UsageError(f"{spec}: cannot open: {exc}; give them with --bus-option KEY=VALUE "
                         "or in the bus: section's options") from None  # fmt: skip
    except (can.CanError, ValueError, ImportError) as exc:
        raise BusError(f"{spec}: cannot open: {exc}") from None
