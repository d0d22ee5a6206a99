"""Replay a logged run through a freshly built control cycle, bit for bit.

The controller and guard are rebuilt from the log's ``sea_hil.config`` (optionally with
overrides) and stepped through ``ControlCycle``, the code a run steps, on each cycle's logged
observation in order: ``q_rad`` and ``theta_rad`` (held ones included), the measured current
``current_meas_permille``, ``t_ns`` and ``fresh``; the last torque the controller gets is the
previous cycle's ``torque_cmd_nm``. The reference comes from the rebuilt scenario, as in the
run (the logged ``q_d_rad`` only when a trajectory file is gone), and is checked against the
log. Each replayed value must equal the logged one exactly (same IEEE 754 bits):
``q_d_rad``, ``torque_request_nm``, ``current_cmd_permille``, ``torque_cmd_nm``, and the
safety status and fault.

What the guard cannot recompute is fed in from the log too: the previous cycle's overrun flag
(``/sea/timing``), and a fault raised outside the watchdog (drive fault, lost heartbeat, bus
error, operator stop) at the cycle the log shows it latched. Faults the watchdog finds itself
(stale feedback, limits, overrun streak) are recomputed.

Raises ``ConfigError`` when the log lacks the fields replay needs or an override is invalid.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from sea_hil import build
from sea_hil.config import Config, override, to_dict
from sea_hil.cycle import parse_trip
from sea_hil.errors import ConfigError, UsageError
from sea_hil.report.log import REPLAY_FIELDS, STATE_TOPIC, RunLog
from sea_hil.safety.guard import Health
from sea_hil.safety.watchdog import TripReason
from sea_hil.trajectory import Reference, reference

#: Faults the watchdog's own checks produce; every other reason comes from outside it.
WATCHDOG_REASONS = frozenset({
    TripReason.STALE_FEEDBACK,
    TripReason.OVERRUN_STREAK,
    TripReason.INVALID_FEEDBACK,
    TripReason.DEFLECTION_LIMIT,
    TripReason.LINK_POSITION_LIMIT,
    TripReason.LINK_SPEED_LIMIT,
})
#: Compared every cycle, in this order (the first that differs is reported): the reference
#: the controller got, its command, what the guard made of it.
COMPARED = ("q_d_rad", "torque_request_nm", "current_cmd_permille", "torque_cmd_nm",
            "safety_status", "fault_reason")


@dataclass(frozen=True)
class Mismatch:
    """The first replayed value that differs from the log."""

    cycle: int
    t_s: float
    field: str
    logged: float | str | None
    replayed: float | str | None
    difference: float | None  # replayed − logged, for numbers


@dataclass(frozen=True)
class ReplayResult:
    cycles: int  # cycles replayed
    matched: int  # cycles whose every compared value matched
    first_mismatch: Mismatch | None
    mismatched_cycles: int
    overrides: dict[str, Any]
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.first_mismatch is None

    def to_json(self) -> dict[str, Any]:
        m = self.first_mismatch
        return {
            "ok": self.ok,
            "cycles": self.cycles,
            "matched_cycles": self.matched,
            "mismatched_cycles": self.mismatched_cycles,
            "first_mismatch": None if m is None else {
                "cycle": m.cycle, "t_s": m.t_s, "field": m.field, "logged": m.logged,
                "replayed": m.replayed, "difference": m.difference,
            },
            "compared": list(COMPARED),
            "overrides": self.overrides,
            "notes": self.notes,
        }


def parse_overrides(pairs: list[str], cfg: Config) -> dict[str, Any]:
    """``KEY=VALUE`` strings → ``{dotted key: value}``, the value read as YAML (12, 0.02,
    null, rrc). Raises UsageError for a malformed pair or an unknown key."""
    import yaml

    out: dict[str, Any] = {}
    tree = to_dict(cfg)
    for pair in pairs:
        key, eq, text = pair.partition("=")
        key = key.strip()
        if not eq or not key:
            raise UsageError(f"--set {pair!r}: expected KEY=VALUE, e.g. "
                             f"controller.l1.adaptive_gain=12")
        node: Any = tree
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                raise UsageError(f"--set {key}: unknown configuration key")
            node = node[part]
        if isinstance(node, dict):
            raise UsageError(f"--set {key}: is a section; name one of its keys")
        try:
            out[key] = yaml.safe_load(text)
        except yaml.YAMLError:
            out[key] = text
    return out


def _same(logged: Any, replayed: Any) -> bool:
    """Equal, numbers to the bit (a logged null is a non-finite number), trips by reason and
    detail (older logs word them differently)."""
    if isinstance(replayed, str) and isinstance(logged, str):
        trips = parse_trip(logged), parse_trip(replayed)
        if trips[0] is not None:
            return trips[0] == trips[1]
    if isinstance(replayed, str) or replayed is None:
        return bool(logged == replayed)
    if logged is None:  # JSON null: a non-finite value was logged
        return not math.isfinite(replayed)
    return struct.pack("<d", float(logged)) == struct.pack("<d", float(replayed))


def _external_fault(log: RunLog) -> tuple[int, TripReason, str] | None:
    """(cycle, reason, detail) of a logged fault that came from outside the watchdog."""
    for s in log.states:
        text = s.get("fault_reason")
        if text is None:
            continue
        trip = parse_trip(str(text))
        if trip is None:
            return None
        reason, detail = trip
        return None if reason in WATCHDOG_REASONS else (int(s["cycle"]), reason, detail)
    return None


def _reference(log: RunLog, cfg: Config, notes: list[str]) -> tuple[Reference, list[float]]:
    """The run's reference q_d(t), rebuilt from the configuration as the run built it; if it
    cannot be (a trajectory file that is gone), the logged q_d of each cycle in turn."""
    try:
        return reference(cfg.scenario), []
    except ConfigError as exc:
        notes.append(f"reference not rebuilt ({exc}): the logged q_d is fed instead")
    current = [0.0]
    return (lambda _t: current[0]), current


def replay(log: RunLog, overrides: Mapping[str, Any] | None = None) -> ReplayResult:
    """Feed the logged observations through a rebuilt control cycle; compare every command.

    The cycle is ``ControlCycle``, the same code a run steps: it holds the last sample when
    feedback is stale, takes q_d from the reference (rebuilt from the configuration; the
    reference the controller got is compared too), and hands the controller the previous
    cycle's torque as sent, which equals the logged ``torque_cmd_nm`` bit for bit up to the
    first mismatch.
    """
    missing = [f for f in REPLAY_FIELDS if f not in log.states[0]]
    if missing:
        raise ConfigError(f"{log.path}: {STATE_TOPIC} lacks {', '.join(missing)} (written by "
                          f"an older sea-hil); replay needs them")
    over = dict(overrides or {})
    cfg = override(log.cfg, "--set", **over) if over else log.cfg
    notes: list[str] = []
    ref, logged_qd = _reference(log, cfg, notes)
    cycle = build.make_cycle(cfg, realtime=log.mode == "realtime", ref=ref)
    external = _external_fault(log)
    if external is not None:
        notes.append(f"fault fed in from the log at cycle {external[0]}: "
                     f"{external[1].name.lower()}")
    if log.recovery is not None:
        notes.append(f"truncated log: replaying the {len(log.states)} recovered cycles")
    states = log.states
    if log.mode != "realtime":  # lockstep and sim log every cycle: a gap is lost records
        for i in range(1, len(states)):
            if int(states[i]["cycle"]) != int(states[i - 1]["cycle"]) + 1:
                notes.append(f"the log skips from cycle {states[i - 1]['cycle']} to "
                             f"{states[i]['cycle']} (records lost): replay stops there")
                states = states[:i]
                break
    if log.mode != "sim" and states:  # a run over CAN began at its measured position
        build.begin_run(cfg, cycle, float(states[0]["q_rad"]), float(states[0]["theta_rad"]))
    overrun = False
    first: Mismatch | None = None
    bad = 0
    for s in states:
        k, t_ns = int(s["cycle"]), int(s["t_ns"])
        if logged_qd:
            logged_qd[0] = float(s["q_d_rad"])
        if external is not None and external[0] == k:
            cycle.guard.watchdog.latch(external[1], external[2], t_ns)
        rec = cycle.step(k, float(s["q_rad"]), float(s["theta_rad"]),
                         float(s["current_meas_permille"]),
                         Health(fresh=bool(s["fresh"]), overrun=overrun), t_ns)
        wrong = next((name for name in COMPARED if not _same(s.get(name), getattr(rec, name))),
                     None)
        if wrong is not None:
            bad += 1
            if first is None:
                a, b = s.get(wrong), getattr(rec, wrong)
                num = isinstance(b, float)
                first = Mismatch(k, t_ns * 1e-9, wrong, a, float(b) if num else b,
                                 float(b) - float(a) if num and a is not None else None)
        t = log.timing.get(t_ns)
        overrun = bool(t["overrun"]) if t is not None else False  # the next cycle's input
    return ReplayResult(len(states), len(states) - bad, first, bad, over, notes)
