"""Fault injection: one spec format for the plant, the emulated devices and the host's bus.

A spec is a comma-separated list of items ``NAME[=VALUE][@START_S[+DURATION_S]]``; times are
seconds since the run's start (cycle 0, the plant's t = 0), a window without ``+`` lasts to
the end, an item without ``@`` is active for the whole run. Random choices come from one
``random.Random(seed)`` per side, drawn in frame order, so a lockstep run is reproducible.

==================  ========  ================================================================
item                side      effect
==================  ========  ================================================================
``wall=DEG:KE``     plant     a one-sided wall at q0 = DEG with stiffness KE N·m/rad
                              (replaces ``plant.wall``; no window)
``load=KG@T``       plant     the true load becomes KG at T (gravity and link inertia jump)
``drop=P``          emulator  each TPDO is lost with probability P (``drop=1@T+D``: a burst)
``delay=N``         emulator  TPDOs reach the bus N SYNC periods late
``freeze=link``     emulator  the link encoder repeats its last position (``motor``: the
                              drive's position actual)
``noise=N``         emulator  Gaussian noise of σ = N increments on the link encoder position
``emcy=CODE@T``     emulator  the drive faults with EMCY CODE (e.g. 0x2310) at T
``hbstop=NODE@T``   emulator  ``drive`` or ``encoder`` stops its heartbeat at T (``+D``: a gap)
``enobufs=P``       host      each send fails with ENOBUFS (``can.CanOperationError``) with
                              probability P (``enobufs=1@T+D``: the TX queue full for D)
``rxerror@T``       host      receiving raises ``can.CanOperationError`` (bus off) from T
``seed=N``          all       the seed (default ``faults.seed``)
==================  ========  ================================================================

``sim`` applies the plant side; ``emulate`` the plant and emulator sides; ``run`` the host
side; an in-process run (``demo``, tests) all of them. The plant side lives in the model
built by :func:`sea_hil.build.make_model`, so ``sim`` and the emulator see the same plant.

Raises FaultSpecError (a ValueError) for a malformed spec.
"""

from __future__ import annotations

import enum
import errno
import math
import random
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import can

from sea_hil.errors import SeaHilError
from sea_hil.model.sea import SeaModel, SeaParams, SeaState

if TYPE_CHECKING:
    from sea_hil.runtime.emulator import EmulatorNode


class FaultSpecError(SeaHilError, ValueError):
    """A fault spec item cannot be parsed."""


class Side(enum.Enum):
    PLANT = "plant"
    EMULATOR = "emulator"
    HOST = "host"


@dataclass(frozen=True)
class _Kind:
    side: Side
    value: str  # "float", "int", "node", "sensor", "wall", "code", "none"
    needs_time: bool = False
    window: bool = True  # may take @T+D


KINDS: dict[str, _Kind] = {
    "wall": _Kind(Side.PLANT, "wall", window=False),
    "load": _Kind(Side.PLANT, "float", needs_time=True),
    "drop": _Kind(Side.EMULATOR, "float"),
    "delay": _Kind(Side.EMULATOR, "int"),
    "freeze": _Kind(Side.EMULATOR, "sensor"),
    "noise": _Kind(Side.EMULATOR, "float"),
    "emcy": _Kind(Side.EMULATOR, "code", needs_time=True),
    "hbstop": _Kind(Side.EMULATOR, "node", needs_time=True),
    "enobufs": _Kind(Side.HOST, "float"),
    "rxerror": _Kind(Side.HOST, "none", needs_time=True),
}


@dataclass(frozen=True)
class Fault:
    """One item of a spec."""

    name: str
    value: Any  # float, int, str or (deg, stiffness) by kind
    start_s: float | None = None  # None: from the start
    duration_s: float | None = None  # None: to the end
    text: str = ""  # the item as written

    @property
    def side(self) -> Side:
        return KINDS[self.name].side

    def active(self, t_ns: int) -> bool:
        """True while the fault acts at ``t_ns`` (ns since the run's start)."""
        start = 0 if self.start_s is None else round(self.start_s * 1e9)
        if t_ns < start:
            return False
        return self.duration_s is None or t_ns < start + round(self.duration_s * 1e9)


@dataclass(frozen=True)
class FaultPlan:
    faults: tuple[Fault, ...] = ()
    seed: int | None = None  # from ``seed=N``; None: the config's

    def of(self, side: Side) -> tuple[Fault, ...]:
        return tuple(f for f in self.faults if f.side is side)

    def named(self, name: str) -> tuple[Fault, ...]:
        return tuple(f for f in self.faults if f.name == name)

    @property
    def wall(self) -> tuple[float, float] | None:
        walls = self.named("wall")
        if not walls:
            return None
        deg, ke = walls[-1].value
        return float(deg), float(ke)

    def __bool__(self) -> bool:
        return bool(self.faults)


def _number(text: str, item: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise FaultSpecError(f"{item!r}: {text!r} is not a number") from None
    if not math.isfinite(x):
        raise FaultSpecError(f"{item!r}: {text!r} must be finite")
    return x


def _value(name: str, kind: _Kind, text: str | None, item: str) -> Any:
    if kind.value == "none":
        if text is not None:
            raise FaultSpecError(f"{item!r}: {name} takes no value")
        return None
    if text is None or not text.strip():
        raise FaultSpecError(f"{item!r}: {name} needs a value ({_HELP[name]})")
    text = text.strip()
    if kind.value == "float":
        x = _number(text, item)
        if name in ("drop", "enobufs") and not 0.0 <= x <= 1.0:
            raise FaultSpecError(f"{item!r}: {name} is a probability in [0, 1]")
        if name == "noise" and x < 0:
            raise FaultSpecError(f"{item!r}: noise must be ≥ 0 increments")
        if name == "load" and not x > 0:
            raise FaultSpecError(f"{item!r}: load must be > 0 kg")
        return x
    if kind.value == "int":
        try:
            n = int(text)
        except ValueError:
            raise FaultSpecError(f"{item!r}: {text!r} is not a whole number of periods") from None
        if not 1 <= n <= 1000:
            raise FaultSpecError(f"{item!r}: delay must be 1..1000 periods")
        return n
    if kind.value == "code":
        try:
            code = int(text, 0)
        except ValueError:
            raise FaultSpecError(f"{item!r}: {text!r} is not an error code (e.g. 0x2310)") from None
        if not 0x1000 <= code <= 0xFFFF:
            raise FaultSpecError(f"{item!r}: an EMCY error code is 0x1000..0xFFFF")
        return code
    if kind.value == "node":
        if text not in ("drive", "encoder"):
            raise FaultSpecError(f"{item!r}: hbstop takes drive or encoder")
        return text
    if kind.value == "sensor":
        if text not in ("link", "motor"):
            raise FaultSpecError(f"{item!r}: freeze takes link or motor")
        return text
    deg_text, sep, ke_text = text.partition(":")
    if not sep:
        raise FaultSpecError(f"{item!r}: wall needs DEG:STIFFNESS, e.g. wall=45:5000")
    deg, ke = _number(deg_text, item), _number(ke_text, item)
    if not -360.0 <= deg <= 360.0 or ke < 0:
        raise FaultSpecError(f"{item!r}: wall angle in [-360, 360]°, stiffness ≥ 0 N·m/rad")
    return (deg, ke)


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
}


def parse_faults(spec: str) -> FaultPlan:
    """Parse a spec (see the module docstring). Raises FaultSpecError."""
    faults: list[Fault] = []
    seed: int | None = None
    for raw in spec.split(","):
        item = raw.strip()
        if not item:
            continue
        head, at, when = item.partition("@")
        name, eq, value_text = head.partition("=")
        name = name.strip()
        if name == "seed":
            try:
                seed = int(value_text)
            except ValueError:
                raise FaultSpecError(f"{item!r}: seed=N takes a whole number") from None
            if seed < 0 or at:
                raise FaultSpecError(f"{item!r}: seed=N takes a whole number ≥ 0, no time")
            continue
        kind = KINDS.get(name)
        if kind is None:
            known = ", ".join([*KINDS, "seed"])
            raise FaultSpecError(f"{item!r}: unknown fault {name!r} (known: {known})")
        value = _value(name, kind, value_text if eq else None, item)
        start = duration = None
        if at:
            if not kind.window:
                raise FaultSpecError(f"{item!r}: {name} takes no time window")
            start_text, plus, dur_text = when.partition("+")
            start = _number(start_text, item)
            if start < 0:
                raise FaultSpecError(f"{item!r}: the start time must be ≥ 0 s")
            if plus:
                duration = _number(dur_text, item)
                if duration <= 0:
                    raise FaultSpecError(f"{item!r}: the duration must be > 0 s")
                if name in ("load", "emcy", "rxerror"):
                    raise FaultSpecError(f"{item!r}: {name} is an event; it takes @T only")
        elif kind.needs_time:
            raise FaultSpecError(f"{item!r}: {name} needs a time, {_HELP[name]}")
        faults.append(Fault(name, value, start, duration, item))
    return FaultPlan(tuple(faults), seed)


def plan_of(cfg: Any) -> FaultPlan:
    """The plan of ``cfg.faults`` (already validated by the config loader)."""
    spec: str = cfg.faults.spec
    return parse_faults(spec) if spec.strip() else FaultPlan()


def seed_of(cfg: Any, plan: FaultPlan, side: Side) -> int:
    """The seed of one side: the spec's or the config's, distinct per side."""
    base = cfg.faults.seed if plan.seed is None else plan.seed
    return int(base) * 3 + list(Side).index(side)


def check_sides(plan: FaultPlan, allowed: Iterable[Side], command: str) -> None:
    """UsageError naming the items ``command`` cannot apply (they belong to another side)."""
    from sea_hil.errors import UsageError

    allowed = set(allowed)
    bad = [f for f in plan.faults if f.side not in allowed]
    if bad:
        where = {
            Side.PLANT: "sim or emulate",
            Side.EMULATOR: "emulate (or an in-process demo)",
            Side.HOST: "run (or an in-process demo)",
        }
        names = "; ".join(f"{f.text!r} belongs to {where[f.side]}" for f in bad)
        raise UsageError(f"{command}: cannot apply these faults here: {names}")


# --------------------------------------------------------------------------- plant side


class ScheduledSeaModel(SeaModel):
    """The plant with load changes at given times (the time is counted in integrated steps).

    Before the first change it is the plain model; at a change the dynamics switch to a model
    with the new load, from the same state, so ``sim`` and the emulator see the same jump.
    """

    def __init__(
        self, params: SeaParams, period_s: float, substeps: int, loads: Iterable[tuple[int, float]]
    ) -> None:
        super().__init__(params, period_s, substeps)
        self._changes = sorted(loads)  # (t_ns, load_kg)
        self._t_ns = 0
        self._period_ns = round(period_s * 1e9)
        self._initial: SeaState | None = None
        self._active: SeaModel | None = None

    def reset(self, state: SeaState) -> None:
        super().reset(state)
        self._initial = state
        self._active = None
        self._t_ns = 0

    def step(self, current_cmd_permille: float, duration_s: float | None = None) -> SeaState:
        while self._changes and self._t_ns >= self._changes[0][0]:
            _, load = self._changes.pop(0)
            nxt = SeaModel(replace(self.params, load_kg=load), self.period_s, self.substeps)
            nxt.reset(self._initial if self._initial is not None else self.state)
            self._active = nxt
        dt_ns = self._period_ns if duration_s is None else max(0, round(duration_s * 1e9))
        self._t_ns += dt_ns
        model = self._active
        if model is None:
            return super().step(current_cmd_permille, duration_s)
        model.state = self.state
        model.external_torque_nm = self.external_torque_nm
        self.state = model.step(current_cmd_permille, duration_s)
        return self.state

    @property
    def load_kg(self) -> float:
        return (self._active or self).params.load_kg


def load_changes(plan: FaultPlan) -> list[tuple[int, float]]:
    return [(round((f.start_s or 0.0) * 1e9), float(f.value)) for f in plan.named("load")]


# --------------------------------------------------------------------------- emulator side


@dataclass
class EmulatorFaultStats:
    dropped: int = 0
    delayed: int = 0
    frozen: int = 0
    noisy: int = 0
    heartbeats_suppressed: int = 0
    emcy_sent: int = 0


class EmulatorFaults:
    """Device-side faults on an :class:`EmulatorNode`: filters its frames and fires events.

    ``install`` sets the node's ``tx_filter`` and chains its ``on_sync`` hook. Time is the
    plant's (``plant.t_ns``: k·T at SYNC k in lockstep); nothing acts before the drive is
    enabled for the first time (bring-up is never disturbed).
    """

    def __init__(self, faults: Iterable[Fault], seed: int, drive_node: int, encoder_node: int):
        from drivers.cia301.cob_id import FunctionCode, cob_id

        self.faults = tuple(faults)
        self.rng = random.Random(seed)
        self.stats = EmulatorFaultStats()
        # the predefined connection set (DESIGN.md): TPDO1 of both devices, TPDO2 of the drive
        self._drive_tpdo1 = cob_id(FunctionCode.TPDO1, drive_node)
        self._encoder_tpdo1 = cob_id(FunctionCode.TPDO1, encoder_node)
        self._tpdos = {
            self._drive_tpdo1,
            cob_id(FunctionCode.TPDO2, drive_node),
            self._encoder_tpdo1,
        }
        self._heartbeat = {
            "drive": cob_id(FunctionCode.HEARTBEAT, drive_node),
            "encoder": cob_id(FunctionCode.HEARTBEAT, encoder_node),
        }
        self._held: list[tuple[int, can.Message]] = []  # (release at SYNC count, frame)
        self._frozen: dict[str, bytes] = {}
        self._last: dict[str, bytes] = {}
        self._fired: set[int] = set()
        self._syncs = 0
        self._t_ns = 0
        self._started = False
        self._node: EmulatorNode | None = None

    def install(self, node: EmulatorNode) -> None:
        self._node = node
        previous = node.on_sync

        def on_sync(emu: EmulatorNode) -> None:
            self._on_sync(emu)
            if previous is not None:
                previous(emu)

        node.on_sync = on_sync
        node.tx_filter = self.filter

    def _on_sync(self, emu: EmulatorNode) -> None:
        self._syncs += 1
        if not emu.running:
            return
        self._started = True
        self._t_ns = emu.plant.t_ns
        for i, f in enumerate(self.faults):
            if f.name == "emcy" and i not in self._fired and f.active(self._t_ns):
                self._fired.add(i)
                self.stats.emcy_sent += 1
                emu.inject_fault(int(f.value))

    def _active(self, name: str) -> list[Fault]:
        return [f for f in self.faults if f.name == name and f.active(self._t_ns)]

    def filter(self, frames: list[can.Message]) -> list[can.Message]:
        """The frames the emulator really puts on the bus this time."""
        out: list[can.Message] = []
        if self._held:
            delaying = bool(self._started and self._active("delay"))
            due = [m for when, m in self._held if when <= self._syncs or not delaying]
            self._held = [(w, m) for w, m in self._held if w > self._syncs and delaying]
            out.extend(due)
        for msg in frames:
            cob = msg.arbitration_id
            if cob in self._heartbeat.values() and self._started:
                node = "drive" if cob == self._heartbeat["drive"] else "encoder"
                if any(f.value == node for f in self._active("hbstop")):
                    self.stats.heartbeats_suppressed += 1
                    continue
            if cob not in self._tpdos or not self._started:
                out.append(msg)
                continue
            msg = self._sensor(msg)
            if self._drop():
                self.stats.dropped += 1
                continue
            delay = self._active("delay")
            if delay:
                self.stats.delayed += 1
                self._held.append((self._syncs + int(delay[-1].value), msg))
                continue
            out.append(msg)
        return out

    def _drop(self) -> bool:
        for f in self._active("drop"):
            p = float(f.value)
            if p >= 1.0 or self.rng.random() < p:
                return True
        return False

    def _sensor(self, msg: can.Message) -> can.Message:
        cob = msg.arbitration_id
        data = bytes(msg.data)
        if cob == self._encoder_tpdo1:
            key, span = "link", slice(0, 8)  # position and speed
        elif cob == self._drive_tpdo1:
            key, span = "motor", slice(4, 8)  # position actual only
        else:
            return msg
        freezing = any(f.value == key for f in self._active("freeze"))
        if freezing:
            frozen = self._frozen.setdefault(key, self._last.get(key, data[span]))
            data = data[: span.start] + frozen + data[span.stop :]
            self.stats.frozen += 1
        else:
            self._frozen.pop(key, None)
            self._last[key] = data[span]
        if key == "link" and not freezing:
            for f in self._active("noise"):
                sigma = float(f.value)
                if sigma > 0:
                    pos = int.from_bytes(data[0:4], "little", signed=True)
                    pos += round(self.rng.gauss(0.0, sigma))
                    pos = (pos + 2**31) % 2**32 - 2**31
                    data = pos.to_bytes(4, "little", signed=True) + data[4:]
                    self.stats.noisy += 1
        if data == bytes(msg.data):
            return msg
        return can.Message(
            arbitration_id=cob,
            is_extended_id=msg.is_extended_id,
            data=data,
            timestamp=msg.timestamp,
        )


def install_emulator_faults(node: EmulatorNode) -> EmulatorFaults | None:
    """Install the emulator side of ``node.cfg.faults``; None when there is none."""
    plan = plan_of(node.cfg)
    faults = plan.of(Side.EMULATOR)
    if not faults:
        return None
    c = node.cfg.can
    inj = EmulatorFaults(
        faults, seed_of(node.cfg, plan, Side.EMULATOR), c.drive_node, c.encoder_node
    )
    inj.install(node)
    return inj


# --------------------------------------------------------------------------- host side


class FaultyBus(can.BusABC):
    """A python-can bus wrapper that makes sends fail (ENOBUFS) and receiving raise.

    ``now_ns`` gives the run's time (ns since cycle 0), or None outside the run loop (then
    nothing is injected).
    """

    def __init__(
        self,
        inner: can.BusABC,
        faults: Iterable[Fault],
        seed: int,
        now_ns: Callable[[], int | None],
    ) -> None:
        self.inner = inner
        self.faults = tuple(faults)
        self.rng = random.Random(seed)
        self.now_ns = now_ns
        self.send_failures = 0
        self.recv_failures = 0
        self.channel_info = getattr(inner, "channel_info", "faulty")
        super().__init__(channel=self.channel_info)

    def _active(self, name: str) -> list[Fault]:
        t = self.now_ns()
        if t is None:
            return []
        return [f for f in self.faults if f.name == name and f.active(t)]

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        for f in self._active("enobufs"):
            p = float(f.value)
            if p >= 1.0 or self.rng.random() < p:
                self.send_failures += 1
                raise can.CanOperationError(
                    f"Failed to transmit: [Errno {errno.ENOBUFS}] No buffer space available "
                    f"(injected: {f.text})",
                    error_code=errno.ENOBUFS,
                )
        self.inner.send(msg, timeout)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        faults = self._active("rxerror")
        if faults:
            self.recv_failures += 1
            raise can.CanOperationError(f"bus off: receive failed (injected: {faults[0].text})")
        msg: can.Message | None = self.inner.recv(timeout)
        return msg

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        raise NotImplementedError  # recv is overridden

    def shutdown(self) -> None:
        """Marks the wrapper shut; the inner bus stays its owner's to shut down."""
        super().shutdown()

    def __del__(self) -> None:  # owns nothing; python-can would warn about a missed shutdown
        pass


def wrap_host_bus(cfg: Any, bus: can.BusABC, now_ns: Callable[[], int | None]) -> can.BusABC:
    """``bus`` with the host side of ``cfg.faults`` injected (``bus`` itself when none)."""
    plan = plan_of(cfg)
    faults = plan.of(Side.HOST)
    if not faults:
        return bus
    return FaultyBus(bus, faults, seed_of(cfg, plan, Side.HOST), now_ns)


# --------------------------------------------------------------------------- the fault matrix


@dataclass(frozen=True)
class MatrixCase:
    """One row of the fault matrix: a fault, the reaction it must get and its bound."""

    name: str
    spec: str  # the fault spec ("" for the baseline)
    expect: str  # "completed" (recovered or tolerated) or a FaultReason name (latched)
    bound: str  # the bound, in words
    max_cycles: int | None = None  # latched: at most this many cycles after the onset
    overrides: tuple[tuple[str, Any], ...] = ()  # config keys for this case
    onset_s: float | None = None  # when the fault starts (default: its spec's start)


MATRIX_DURATION_S = 1.0
MATRIX: tuple[MatrixCase, ...] = (
    MatrixCase("baseline", "", "completed", "no fault, no collision"),
    MatrixCase(
        "TPDO loss 1 %", "drop=0.01", "completed", "no latch: never 3 stale cycles in a row"
    ),
    MatrixCase("TPDO burst 2 ms", "drop=1@0.5+0.002", "completed", "2 stale cycles, then fresh"),
    MatrixCase(
        "TPDO burst 10 ms", "drop=1@0.5+0.01", "STALE_FEEDBACK", "latched on the 3rd stale cycle", 3
    ),
    MatrixCase(
        "TPDO delay 1 period, 2 ms",
        "delay=1@0.5+0.002",
        "completed",
        "a late sample costs a stale cycle, then fresh",
    ),
    MatrixCase(
        "TPDO delay 5 periods", "delay=5@0.5", "STALE_FEEDBACK", "latched on the 3rd stale cycle", 3
    ),
    MatrixCase(
        "link encoder frozen",
        "freeze=link@0.1",
        "FEEDBACK_FROZEN",
        "latched once q is bit-identical ≥ 20 cycles while θ moved ≥ 3°",
        60,
    ),
    MatrixCase(
        "motor position frozen",
        "freeze=motor@0.1",
        "FEEDBACK_FROZEN",
        "latched once θ is bit-identical ≥ 20 cycles while q moved ≥ 3°",
        60,
    ),
    MatrixCase(
        "link encoder noise σ = 3 inc", "noise=3", "completed", "no fault, no false collision"
    ),
    MatrixCase(
        "drive fault EMCY 0x2310",
        "emcy=0x2310@0.5",
        "DRIVE_FAULT",
        "latched within 2 cycles, named",
        2,
    ),
    MatrixCase(
        "drive heartbeat stops",
        "hbstop=drive@0.5",
        "DRIVE_HEARTBEAT_LOST",
        "latched within the 300 ms consumer time + one 100 ms period",
        400,
    ),
    MatrixCase(
        "encoder heartbeat stops",
        "hbstop=encoder@0.5",
        "ENCODER_HEARTBEAT_LOST",
        "latched within the 300 ms consumer time + one 100 ms period",
        400,
    ),
    MatrixCase(
        "drive heartbeat gap 150 ms",
        "hbstop=drive@0.5+0.15",
        "completed",
        "a gap shorter than the consumer time is tolerated",
    ),
    MatrixCase(
        "wall at 45°, K_e = 5000",
        "wall=45:5000",
        "completed",
        "collision logged, |I| ≤ limit, contact torque bounded",
    ),
    MatrixCase(
        "wall at 45°, reaction stop",
        "wall=45:5000",
        "COLLISION",
        "latched within 10 cycles of the first contact",
        10,
        (("collision.reaction", "stop"),),
    ),
    MatrixCase(
        "load 1.5 → 3 kg at 0.7 s", "load=3.0@0.7", "completed", "no fault, no false collision"
    ),
    MatrixCase(
        "ENOBUFS on 5 % of sends", "enobufs=0.05", "completed", "retried within the cycle, no latch"
    ),
    MatrixCase(
        "TX queue full 10 ms",
        "enobufs=1@0.5+0.01",
        "BUS_ERROR",
        "latched after 3 cycles of failed sends",
        3,
    ),
    MatrixCase(
        "receive path raises (bus off)", "rxerror@0.5", "BUS_ERROR", "latched in the same cycle", 1
    ),
)


@dataclass
class CaseResult:
    case: MatrixCase
    exit_reason: str
    reason: str | None  # the latched FaultReason name, None when none
    detail: str
    cycles: int
    onset_cycle: int | None
    latched_cycle: int | None
    peak_current_permille: float
    current_limit_permille: float
    peak_contact_torque_nm: float
    stale_cycles: int
    max_stale_run: int
    collisions: int
    events: list[str]
    send_retries: int
    send_errors: int
    log_cycles_continuous: bool | None = None  # checked when a log was written
    log_events: list[str] | None = None
    records: list[Any] = field(default_factory=list, repr=False)  # the run's CycleRecords
    contact_torque_nm: list[float] = field(default_factory=list, repr=False)  # plant, per cycle

    @property
    def reaction_cycles(self) -> int | None:
        if self.latched_cycle is None or self.onset_cycle is None:
            return None
        return self.latched_cycle - self.onset_cycle

    @property
    def ok(self) -> bool:
        """The expected outcome, within its bound, with the current within its limit."""
        c = self.case
        within = self.peak_current_permille <= self.current_limit_permille
        if c.expect == "completed":
            return self.exit_reason == "completed" and self.reason is None and within
        if self.reason != c.expect or not within:
            return False
        return c.max_cycles is None or (
            self.reaction_cycles is not None and 0 <= self.reaction_cycles <= c.max_cycles
        )


def case_config(case: MatrixCase, base: Any = None) -> Any:
    from sea_hil.config import load_config, override

    cfg = base if base is not None else load_config(None)
    keys: dict[str, Any] = {
        "scenario.duration_s": MATRIX_DURATION_S,
        "can.feedback_timeout_s": 0.003,  # lockstep: a lost TPDO costs 3 ms (fake) of waiting
        "faults.spec": case.spec,
    }
    keys.update(dict(case.overrides))
    return override(cfg, f"fault matrix: {case.name}", **keys)


def run_case(
    case: MatrixCase, channel: str, log_path: str | None = None, base: Any = None
) -> CaseResult:
    """One matrix row, in process on a ``virtual`` bus, lockstep, with a fake wall clock
    (1 ms per wait), so heartbeats and timeouts are as reproducible as the control data."""
    from sea_hil.cycle import collision_events
    from sea_hil.record.recorder import Recorder
    from sea_hil.runtime.clock import SteppedClocks
    from sea_hil.runtime.controller import RunOptions
    from sea_hil.runtime.session import in_process_pair

    cfg = case_config(case, base)
    recorder = Recorder(log_path, overwrite=True) if log_path else None
    contact: list[float] = []

    def watch_contact(emu: EmulatorNode) -> None:
        previous = emu.on_sync

        def on_sync(e: EmulatorNode) -> None:
            if previous is not None:
                previous(e)
            if e.running:
                contact.append(e.plant.contact_torque_nm())

        emu.on_sync = on_sync

    try:
        clocks = SteppedClocks(round(cfg.controller.period_s * 1e9), step_ns=1_000_000)
        pair = in_process_pair(cfg, channel, clocks=clocks, options=RunOptions(recorder=recorder),
                               on_emulator=watch_contact)  # fmt: skip
        try:
            res = pair.node.execute()
        finally:
            pair.shutdown()
    finally:
        if recorder is not None:
            recorder.close()
    period = cfg.controller.period_s
    plan = plan_of(cfg)
    onset_s = case.onset_s
    if onset_s is None:
        starts = [f.start_s or 0.0 for f in plan.faults]
        onset_s = min(starts) if starts else None
    onset = None if onset_s is None else round(onset_s / period)
    if plan.wall is not None:  # a wall's onset is the first contact
        onset = next((k for k, c in enumerate(contact) if c > 0.0), onset)
    latched = next((r.cycle for r in res.records if r.safe.quick_stop), None)
    stale = [not r.fresh for r in res.records]
    run = best = 0
    for s in stale:
        run = run + 1 if s else 0
        best = max(best, run)
    limit = cfg.safety.current_limit_permille
    out = CaseResult(
        case=case,
        exit_reason=res.exit_reason,
        reason=None if res.fault is None else res.fault.reason.name,
        detail="" if res.fault is None else res.fault.detail,
        cycles=len(res.records),
        onset_cycle=onset,
        latched_cycle=latched,
        peak_current_permille=max((abs(r.safe.current_permille) for r in res.records), default=0.0),
        current_limit_permille=limit,
        peak_contact_torque_nm=max(contact, default=0.0),
        stale_cycles=sum(stale),
        max_stale_run=best,
        collisions=sum(1 for e in collision_events(res.records) if e["state"] == "contact"),
        events=list(res.events),
        send_retries=res.bus.send_retries,
        send_errors=res.bus.send_errors,
        records=res.records,
        contact_torque_nm=contact,
    )
    if log_path:
        out.log_cycles_continuous, out.log_events = _check_log(log_path, len(res.records))
    return out


def _check_log(path: str, cycles: int) -> tuple[bool, list[str]]:
    """The log holds every cycle 0..n−1 once, in order, and the events."""
    from sea_hil.record.reader import LogReader

    with LogReader(path) as log:
        seen = [int(m.data["cycle"]) for m in log.messages("/sea/state")]
        events = [str(m.data.get("message", "")) for m in log.messages("/sea/events")]
    return seen == list(range(cycles)), events


def matrix_markdown(results: Iterable[CaseResult]) -> str:
    """The matrix as a markdown table (README)."""
    rows = [
        "| fault | spec | expected | outcome | reaction | bound | peak \\|I\\| / limit ‰ | log |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        c = r.case
        expected = "recovers" if c.expect == "completed" else f"latch {c.expect.lower()}"
        if r.reason is None:
            outcome = r.exit_reason
            extra = []
            if r.stale_cycles:
                extra.append(f"{r.stale_cycles} stale")
            if r.collisions:
                extra.append(
                    f"{r.collisions} collision{'s' if r.collisions > 1 else ''}, "
                    f"contact ≤ {r.peak_contact_torque_nm:.0f} N·m"
                )
            if r.send_retries:
                extra.append(f"{r.send_retries} retries, {r.send_errors} lost")
            if extra:
                outcome += f" ({', '.join(extra)})"
            reaction = "—"
        else:
            outcome = f"latched {r.reason.lower()}"
            rc = r.reaction_cycles
            reaction = "—" if rc is None else f"{rc} cycles after onset"
            if c.spec.startswith("wall"):
                outcome += f" (contact ≤ {r.peak_contact_torque_nm:.0f} N·m)"
        log = (
            "—"
            if r.log_cycles_continuous is None
            else ("continuous" if r.log_cycles_continuous else "GAP")
        )
        mark = "" if r.ok else " **FAIL**"
        cells = (
            c.name,
            f"`{c.spec or '—'}`",
            expected,
            outcome + mark,
            reaction,
            c.bound,
            f"{r.peak_current_permille:.0f} / {r.current_limit_permille:.0f}",
            log,
        )
        rows.append("| " + " | ".join(x.replace("|", "\\|") for x in cells) + " |")
    return "\n".join(rows) + "\n"
