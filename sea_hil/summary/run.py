"""The summary of a run, from plain inputs: what ``run --json`` prints and ``report --json`` reads.

One implementation for both sides. A live run hands in its online metrics (``CycleTally``),
events and ``RunResult`` figures (``sea_hil.runtime.session.run_summary``); ``sea-hil
report`` hands in the same metrics recomputed online from the MCAP log (``/sea/state``,
``/sea/timing``, ``/sea/events`` and the ``sea_hil.outcome`` metadata record). JSON floats
round-trip exactly, so for a lockstep run both give the same dict, key by key.

``Outcome`` is the ``sea_hil.outcome`` metadata record written when a recording closes: how
the run ended and the counts that are not per-cycle data (bus frames, send errors, wall time).

No I/O here.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

from sea_hil.config import Config
from sea_hil.cycle import parse_trip
from sea_hil.errors import ConfigError
from sea_hil.summary.bus import BusStats, frame_bits
from sea_hil.summary.timing import TimingStats

#: Name of the metadata record written at the end of a recording.
OUTCOME = "sea_hil.outcome"
MODES = ("lockstep", "realtime", "sim")


def cyclic_bus_load_pct(cfg: Config) -> float:
    """Load of one cycle's frames (SYNC, RPDO1, 3 TPDOs) at the configured rate and bitrate."""
    bits = frame_bits(0) + frame_bits(4) + frame_bits(8) + frame_bits(4) + frame_bits(8)
    return 100.0 * bits / (cfg.controller.period_s * cfg.bus.bitrate_or_default)


def fault_of_reason(text: str, cycle: int, t_ns: int) -> dict[str, Any]:
    """A logged ``fault_reason`` (``cycle.trip_text``) → the fault as ``sim.fault_of``
    reports it."""
    trip = parse_trip(text)
    reason, detail = (text, "") if trip is None else (trip[0].name.lower(), trip[1])
    return {"reason": reason, "detail": detail, "cycle": cycle, "t_s": t_ns * 1e-9}


@dataclass(frozen=True)
class Outcome:
    """How a recorded run ended: the ``sea_hil.outcome`` metadata record.

    Counts are those of the whole run (bring-up and bring-down frames included); ``wall_s``
    is the loop's wall-clock duration, s; ``log_dropped`` the records the recorder dropped.
    """

    mode: str  # lockstep | realtime | sim
    exit_reason: str  # completed | fault | interrupted (unknown: a truncated log)
    cycles: int = 0
    send_errors: int = 0
    send_retries: int = 0
    frames_tx: int = 0
    frames_rx: int = 0
    bus_bits: int = 0  # estimated bits on the wire of those frames
    bitrate: int = 1_000_000
    wall_s: float = 0.0
    missed_deadlines: int = 0
    deadline_tolerance_us: float = 1000.0
    scheduler: str | None = None  # real time: what the loop got (SCHED_FIFO or why not)
    affinity: str | None = None
    peak_contact_torque_nm: float | None = None  # sim: from the true wall torque
    log_dropped: int = 0

    def to_metadata(self) -> dict[str, str]:
        """Metadata values are strings; floats as ``repr`` (exact), None left out."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if value is not None:
                out[f.name] = repr(value) if isinstance(value, float) else str(value)
        return out

    @classmethod
    def from_metadata(cls, data: Mapping[str, str], source: str) -> Outcome:
        """Parse a ``sea_hil.outcome`` record. Raises ConfigError naming ``source``."""
        types = {f.name: f.type for f in fields(cls)}
        kwargs: dict[str, Any] = {}
        for key, text in data.items():
            kind = types.get(key)
            if kind is None:
                continue  # a newer writer's extra key
            try:
                if kind == "int":
                    kwargs[key] = int(text)
                elif kind in ("float", "float | None"):
                    kwargs[key] = float(text)
                else:
                    kwargs[key] = text
            except ValueError:
                raise ConfigError(f"{source}: {OUTCOME}.{key}: not a number: {text!r}") from None
        for key in ("mode", "exit_reason"):
            if key not in kwargs:
                raise ConfigError(f"{source}: {OUTCOME}: no {key!r}")
        if kwargs["mode"] not in MODES:
            raise ConfigError(f"{source}: {OUTCOME}.mode: unknown mode {kwargs['mode']!r}")
        return cls(**kwargs)


def timing_of(
    period_error_us: Iterable[float],
    compute_us: Iterable[float],
    feedback_latency_us: Iterable[float | None],
    overrun: Iterable[bool],
    skipped_cycles: int,
    missed_by_stalls: int,
    tolerance_us: float,
) -> TimingStats:
    """Loop timing statistics from per-cycle figures (latency None: no complete feedback)."""
    stats = TimingStats(tolerance_us=tolerance_us)
    for e, c, lat, miss in zip(period_error_us, compute_us, feedback_latency_us, overrun,
                               strict=True):
        stats.add(e, c, lat, miss)
    stats.skipped_cycles = skipped_cycles
    stats.missed_deadlines += missed_by_stalls
    return stats


def run_summary_of(
    cfg: Config,
    metrics: Mapping[str, Any],
    outcome: Outcome,
    timing: TimingStats | None,
    events: Sequence[Mapping[str, Any]],
) -> dict[str, Any]:
    """``run --json`` (``sim --json`` for mode "sim"): the metrics (``RunMetrics.result``),
    timing and bus figures, and last the ``events`` (``record.events.Event.to_json``).

    In lockstep every figure is a function of the cycle data alone, so two runs print
    identical JSON; wall-clock timing and frame counts (heartbeats are wall-clock) are only
    reported in real time (the MCAP log has them in both modes). ``timing`` is needed in
    real time only.
    """
    m = dict(metrics)
    if outcome.mode == "sim":
        m["peak_contact_torque_nm"] = outcome.peak_contact_torque_nm
        m["events"] = [dict(e) for e in events]
        return m
    m["mode"] = outcome.mode
    m["exit"] = outcome.exit_reason
    m["bus"] = {"cyclic_bus_load_pct": round(cyclic_bus_load_pct(cfg), 2),
                "send_errors": outcome.send_errors}
    if outcome.mode == "realtime":
        m["timing"] = (timing or TimingStats(outcome.deadline_tolerance_us)).summary()
        bus = BusStats(outcome.bitrate, outcome.frames_tx, outcome.frames_rx, outcome.bus_bits,
                       outcome.send_errors, outcome.send_retries)
        m["bus"].update(bus.summary(outcome.wall_s, 0, 0))
        if outcome.scheduler is not None:
            m["timing"]["scheduler"] = outcome.scheduler
        if outcome.affinity is not None:
            m["timing"]["affinity"] = outcome.affinity
    m["events"] = [dict(e) for e in events]
    return m
