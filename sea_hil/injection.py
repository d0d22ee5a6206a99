"""Fault injection, the spec and its plan: one format for the plant, the devices and the host.

A spec (``faults.spec``, ``--faults``) is a comma-separated list of items
``NAME[=VALUE][@START_S[+DURATION_S]]``; times are seconds since the run's start (cycle 0, the
plant's t = 0), a window without ``+`` lasts to the end, an item without ``@`` is active for the
whole run. Random choices come from one ``random.Random(seed)`` per side, drawn in frame order,
so a lockstep run is reproducible.

==================  ========  ================================================================
item                side      effect
==================  ========  ================================================================
``wall=DEG:KE``     plant     a one-sided wall at q0 = DEG with stiffness KE N·m/rad
                              (replaces ``plant.wall``; ``@T+D``: there from T for D s)
``load=KG@T``       plant     the true load becomes KG at T (gravity and link inertia jump)
``drop=P``          device    each TPDO is lost with probability P (``drop=1@T+D``: a burst)
``delay=N``         device    TPDOs reach the bus N SYNC periods late
``freeze=link``     device    the link encoder repeats its last position (``motor``: the
                              drive's position actual)
``noise=N``         device    Gaussian noise of σ = N increments on the link encoder position
``emcy=CODE@T``     device    the drive faults with EMCY CODE (e.g. 0x2310) at T
``hbstop=NODE@T``   device    ``drive`` or ``encoder`` stops its heartbeat at T (``+D``: a gap)
``enobufs=P``       host      each send fails with ENOBUFS (``can.CanOperationError``) with
                              probability P (``enobufs=1@T+D``: the TX queue full for D)
``rxerror@T``       host      receiving raises ``can.CanOperationError`` (bus off) from T
``jitter=DIST:X``   timing    each sample time is off its k·T: ``normal:S``, a Gaussian of
                              σ = S µs (``uniform:M``: uniform in ±M µs;
                              ``replay:PATH.mcap``: the wake-up errors of a recorded
                              real-time run's ``/sea/timing``)
``stall=D@T``       timing    the controller stalls D ms at T: no SYNC, no RPDO, stale cycles
                              (``stall=D:P``: a stall starts at each cycle with probability P)
``syncloss=P``      timing    the controller skips a SYNC with probability P (``@T+D``: all
                              in the window; ``syncloss@T+D`` means P = 1): a stale cycle
``seed=N``          all       the seed (default ``faults.seed``)
==================  ========  ================================================================

``sim`` applies the plant and timing sides; ``emulate`` the plant, device and timing sides;
``run`` the host and timing sides (timing: ``--lockstep`` only, on both nodes); an in-process
run (``demo``, tests) all of them. The timing
side acts on both nodes at once (the controller's sample times and the plant's step), from one
schedule (``sea_hil.sampling``) both compute from the spec and its seed, so a lockstep run
with timing faults still equals ``sim`` bit for bit; jitter is clipped to ±0.45·T so samples
stay in order. The config loader parses the spec once
(``FaultsConfig.plan``); the plant side is the model :func:`sea_hil.build.make_model` builds
(``sea_hil.model.schedule`` for load changes and a wall's window), so ``sim`` and the
emulator see the same plant;
the device and host sides live in ``sea_hil.runtime.inject``, wired in by the session.

An *injection* is an item of this spec; a *trip* is what the safety layer latches in reply.
Raises InjectionSpecError (a UsageError, so a ValueError) for a malformed spec.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Literal

from sea_hil.errors import UsageError


class InjectionSpecError(UsageError):
    """A fault spec item cannot be parsed; the message quotes the item."""


class Side(enum.Enum):
    """Where an injection acts (the order fixes each side's seed)."""

    PLANT = "plant"
    DEVICE = "device"
    HOST = "host"
    TIMING = "timing"  # last: the other sides keep their seeds


ValueKind = Literal[
    "float", "int", "node", "sensor", "wall", "code", "none", "jitter", "stall", "prob"
]


@dataclass(frozen=True)
class Jitter:
    """The value of ``jitter=``: a distribution of the sample-time error, or a replay."""

    distribution: Literal["normal", "uniform", "replay"]
    amount_us: float = 0.0  # σ (normal) or the bound (uniform), µs; 0 for a replay
    path: str = ""  # the MCAP of a replay
    errors_ns: tuple[int, ...] = field(default=(), compare=False)  # a replay's, once read


InjectionValue = float | int | str | tuple[float, float] | Jitter | None


@dataclass(frozen=True)
class _Kind:
    side: Side
    value: ValueKind
    needs_time: bool = False
    window: bool = True  # may take @T+D


KINDS: dict[str, _Kind] = {
    "wall": _Kind(Side.PLANT, "wall"),
    "load": _Kind(Side.PLANT, "float", needs_time=True),
    "drop": _Kind(Side.DEVICE, "float"),
    "delay": _Kind(Side.DEVICE, "int"),
    "freeze": _Kind(Side.DEVICE, "sensor"),
    "noise": _Kind(Side.DEVICE, "float"),
    "emcy": _Kind(Side.DEVICE, "code", needs_time=True),
    "hbstop": _Kind(Side.DEVICE, "node", needs_time=True),
    "enobufs": _Kind(Side.HOST, "float"),
    "rxerror": _Kind(Side.HOST, "none", needs_time=True),
    "jitter": _Kind(Side.TIMING, "jitter", window=False),
    "stall": _Kind(Side.TIMING, "stall"),
    "syncloss": _Kind(Side.TIMING, "prob"),
}

_HELP = {
    "wall": "wall=DEG:STIFFNESS",
    "load": "load=KG@T",
    "drop": "drop=PROBABILITY",
    "delay": "delay=PERIODS",
    "freeze": "freeze=link|motor",
    "noise": "noise=INCREMENTS",
    "emcy": "emcy=0xCODE@T",
    "hbstop": "hbstop=drive|encoder@T",
    "enobufs": "enobufs=PROBABILITY",
    "rxerror": "rxerror@T",
    "jitter": "jitter=normal:SIGMA_US|uniform:MAX_US|replay:PATH.mcap",
    "stall": "stall=D_MS@T or stall=D_MS:PROBABILITY",
    "syncloss": "syncloss=PROBABILITY or syncloss@T+D",
}

# where each side's items can be applied (the words of check_sides)
_WHERE = {
    Side.PLANT: "sim or emulate",
    Side.DEVICE: "emulate (or an in-process demo)",
    Side.HOST: "run (or an in-process demo)",
    Side.TIMING: "sim, emulate or run (or an in-process demo)",
}


@dataclass(frozen=True)
class Injection:
    """One item of a spec: a fault to inject, with its window."""

    name: str
    value: InjectionValue  # by kind: float, int, "link"/"motor"/"drive"/"encoder", (deg, N·m/rad)
    start_s: float | None = None  # None: from the start
    duration_s: float | None = None  # None: to the end
    text: str = ""  # the item as written

    @property
    def side(self) -> Side:
        return KINDS[self.name].side

    @property
    def number(self) -> float:
        """The value of a numeric item (probability, kg, increments, periods, EMCY code)."""
        if isinstance(self.value, (int, float)):
            return float(self.value)
        raise TypeError(f"{self.text!r} has no numeric value")

    def active(self, t_ns: int) -> bool:
        """True while the item acts at ``t_ns`` (ns since the run's start)."""
        start = 0 if self.start_s is None else round(self.start_s * 1e9)
        if t_ns < start:
            return False
        return self.duration_s is None or t_ns < start + round(self.duration_s * 1e9)


@dataclass(frozen=True)
class InjectionPlan:
    """A parsed spec: its items in order and its own seed."""

    items: tuple[Injection, ...] = ()
    seed: int | None = None  # from ``seed=N``; None: the config's ``faults.seed``

    def of(self, side: Side) -> tuple[Injection, ...]:
        return tuple(f for f in self.items if f.side is side)

    def named(self, name: str) -> tuple[Injection, ...]:
        return tuple(f for f in self.items if f.name == name)

    @property
    def wall(self) -> tuple[float, float] | None:
        """(q0 in degrees, stiffness in N·m/rad) of the last ``wall=`` item, None without."""
        walls = self.named("wall")
        if not walls or not isinstance(walls[-1].value, tuple):
            return None
        deg, ke = walls[-1].value
        return float(deg), float(ke)

    def wall_window_ns(self) -> tuple[int, int | None] | None:
        """(start, end or None: to the end) in ns since the run's start of the last ``wall=``
        item with a time window; None: no window (the wall is there for the whole run)."""
        walls = self.named("wall")
        if not walls or walls[-1].start_s is None:
            return None
        w = walls[-1]
        start = round((w.start_s or 0.0) * 1e9)
        end = None if w.duration_s is None else start + round(w.duration_s * 1e9)
        return start, end

    def load_changes(self) -> list[tuple[int, float]]:
        """(t_ns since the run's start, load_kg) of every ``load=`` item, in spec order."""
        return [(round((f.start_s or 0.0) * 1e9), f.number) for f in self.named("load")]

    def seed_for(self, side: Side, default_seed: int) -> int:
        """The seed of one side: the spec's or ``default_seed``, distinct per side."""
        base = default_seed if self.seed is None else self.seed
        return int(base) * 3 + list(Side).index(side)

    def check_sides(self, allowed: Iterable[Side], command: str) -> None:
        """UsageError naming the items ``command`` cannot apply (they belong to another side)."""
        sides = set(allowed)
        bad = [f for f in self.items if f.side not in sides]
        if bad:
            names = "; ".join(f"{f.text!r} belongs to {_WHERE[f.side]}" for f in bad)
            raise UsageError(f"{command}: cannot apply these faults here: {names}")

    def __bool__(self) -> bool:
        return bool(self.items)


def _number(text: str, item: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise InjectionSpecError(f"{item!r}: {text!r} is not a number") from None
    if not math.isfinite(x):
        raise InjectionSpecError(f"{item!r}: {text!r} must be finite")
    return x


def _float_value(name: str, text: str, item: str) -> float:
    x = _number(text, item)
    if name in ("drop", "enobufs") and not 0.0 <= x <= 1.0:
        raise InjectionSpecError(f"{item!r}: {name} is a probability in [0, 1]")
    if name == "noise" and x < 0:
        raise InjectionSpecError(f"{item!r}: noise must be ≥ 0 increments")
    if name == "load" and not x > 0:
        raise InjectionSpecError(f"{item!r}: load must be > 0 kg")
    return x


def _wall_value(text: str, item: str) -> tuple[float, float]:
    deg_text, sep, ke_text = text.partition(":")
    if not sep:
        raise InjectionSpecError(f"{item!r}: wall needs DEG:STIFFNESS, e.g. wall=45:5000")
    deg, ke = _number(deg_text, item), _number(ke_text, item)
    if not -360.0 <= deg <= 360.0 or ke < 0:
        raise InjectionSpecError(f"{item!r}: wall angle in [-360, 360]°, stiffness ≥ 0 N·m/rad")
    return (deg, ke)


def _jitter_value(text: str, item: str) -> Jitter:
    dist, sep, rest = text.partition(":")
    if not sep or not rest.strip():
        raise InjectionSpecError(f"{item!r}: jitter needs a value ({_HELP['jitter']})")
    rest = rest.strip()
    if dist == "replay":
        if not rest.endswith(".mcap"):
            raise InjectionSpecError(f"{item!r}: jitter=replay takes a recorded run's .mcap")
        return Jitter("replay", 0.0, rest)
    if dist not in ("normal", "uniform"):
        raise InjectionSpecError(f"{item!r}: jitter takes normal, uniform or replay")
    amount = _number(rest, item)
    if not 0.0 <= amount <= 1e5:
        raise InjectionSpecError(f"{item!r}: jitter is 0..100000 µs")
    return Jitter("normal" if dist == "normal" else "uniform", amount)


def _stall_value(text: str, item: str) -> tuple[float, float]:
    ms_text, sep, p_text = text.partition(":")
    ms = _number(ms_text, item)
    if not 0.0 < ms <= 10_000.0:
        raise InjectionSpecError(f"{item!r}: a stall lasts 0..10000 ms")
    p = _number(p_text, item) if sep else 0.0
    if not 0.0 <= p <= 1.0:
        raise InjectionSpecError(f"{item!r}: stall is a probability in [0, 1]")
    return (ms, p)


def _value(name: str, kind: _Kind, text: str | None, item: str) -> InjectionValue:
    if kind.value == "jitter" and text is not None and text.strip():
        return _jitter_value(text.strip(), item)
    if kind.value == "stall" and text is not None and text.strip():
        return _stall_value(text.strip(), item)
    if kind.value == "prob" and text is not None and text.strip():
        x = _number(text.strip(), item)
        if not 0.0 <= x <= 1.0:
            raise InjectionSpecError(f"{item!r}: {name} is a probability in [0, 1]")
        return x
    if kind.value == "none":
        if text is not None:
            raise InjectionSpecError(f"{item!r}: {name} takes no value")
        return None
    if text is None or not text.strip():
        raise InjectionSpecError(f"{item!r}: {name} needs a value ({_HELP[name]})")
    text = text.strip()
    if kind.value == "float":
        return _float_value(name, text, item)
    if kind.value == "int":
        try:
            n = int(text)
        except ValueError:
            raise InjectionSpecError(
                f"{item!r}: {text!r} is not a whole number of periods"
            ) from None
        if not 1 <= n <= 1000:
            raise InjectionSpecError(f"{item!r}: delay must be 1..1000 periods")
        return n
    if kind.value == "code":
        try:
            code = int(text, 0)
        except ValueError:
            raise InjectionSpecError(
                f"{item!r}: {text!r} is not an error code (e.g. 0x2310)"
            ) from None
        if not 0x1000 <= code <= 0xFFFF:
            raise InjectionSpecError(f"{item!r}: an EMCY error code is 0x1000..0xFFFF")
        return code
    if kind.value == "node":
        if text not in ("drive", "encoder"):
            raise InjectionSpecError(f"{item!r}: hbstop takes drive or encoder")
        return text
    if kind.value == "sensor":
        if text not in ("link", "motor"):
            raise InjectionSpecError(f"{item!r}: freeze takes link or motor")
        return text
    return _wall_value(text, item)


def _seed(value_text: str, timed: bool, item: str) -> int:
    try:
        seed = int(value_text)
    except ValueError:
        raise InjectionSpecError(f"{item!r}: seed=N takes a whole number") from None
    if seed < 0 or timed:
        raise InjectionSpecError(f"{item!r}: seed=N takes a whole number ≥ 0, no time")
    return seed


def _window(name: str, kind: _Kind, when: str, item: str) -> tuple[float, float | None]:
    """(start_s, duration_s or None) of ``@START[+DURATION]``."""
    if not kind.window:
        raise InjectionSpecError(f"{item!r}: {name} takes no time window")
    start_text, plus, dur_text = when.partition("+")
    start = _number(start_text, item)
    if start < 0:
        raise InjectionSpecError(f"{item!r}: the start time must be ≥ 0 s")
    if not plus:
        return start, None
    duration = _number(dur_text, item)
    if duration <= 0:
        raise InjectionSpecError(f"{item!r}: the duration must be > 0 s")
    if name in ("load", "emcy", "rxerror"):
        raise InjectionSpecError(f"{item!r}: {name} is an event; it takes @T only")
    return start, duration


def _check_stall(
    value: InjectionValue, timed: str, duration: float | None, item: str
) -> None:
    """``stall=D@T`` (one stall) or ``stall=D:P`` (a rate, optionally in a window)."""
    if not isinstance(value, tuple) or value[1] != 0.0:
        return
    if not timed:
        raise InjectionSpecError(f"{item!r}: stall needs a time or a probability, "
                                 f"{_HELP['stall']}")  # fmt: skip
    if duration is not None:
        raise InjectionSpecError(f"{item!r}: a single stall takes @T only")


def parse_plan(spec: str) -> InjectionPlan:
    """Parse a spec (see the module docstring); "" is the empty plan. Raises InjectionSpecError."""
    items: list[Injection] = []
    seed: int | None = None
    for raw in spec.split(","):
        item = raw.strip()
        if not item:
            continue
        head, at, when = item.partition("@")
        name, eq, value_text = head.partition("=")
        name = name.strip()
        if name == "seed":
            seed = _seed(value_text, bool(at), item)
            continue
        kind = KINDS.get(name)
        if kind is None:
            known = ", ".join([*KINDS, "seed"])
            raise InjectionSpecError(f"{item!r}: unknown fault {name!r} (known: {known})")
        if name == "syncloss" and not eq and at:
            value: InjectionValue = 1.0  # syncloss@T+D: every SYNC of the window
        else:
            value = _value(name, kind, value_text if eq else None, item)
        start: float | None = None
        duration: float | None = None
        if at:
            start, duration = _window(name, kind, when, item)
        elif kind.needs_time:
            raise InjectionSpecError(f"{item!r}: {name} needs a time, {_HELP[name]}")
        if name == "stall":
            _check_stall(value, at, duration, item)
        items.append(Injection(name, value, start, duration, item))
    return InjectionPlan(tuple(items), seed)
