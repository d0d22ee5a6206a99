"""A run's MCAP log read back: its configuration, outcome and per-cycle records.

``load_run(path)`` reads what ``report`` and ``replay`` need from the log alone: the resolved
configuration (``sea_hil.config`` metadata), the ``sea_hil.outcome`` record (absent from a
truncated log), ``/sea/state`` and ``/sea/timing`` per cycle, and ``/sea/events``. A
truncated file (a killed run) is read in recovery mode up to its last complete chunk, and
``RunLog.recovery`` says so.

Raises ``UsageError`` for a missing, unreadable or non-MCAP file and ``ConfigError`` for a
log without the metadata or messages a sea-hil run log has (both name the file).
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sea_hil.config import Config, parse_config
from sea_hil.errors import ConfigError, UsageError
from sea_hil.record import LogReader, RecordError, Recovery
from sea_hil.record import metadata as md
from sea_hil.record.events import Event, event_of_log
from sea_hil.sim import run_metrics_for
from sea_hil.summary.run import OUTCOME, Outcome, fault_of_reason, timing_of
from sea_hil.summary.timing import TimingStats

STATE_TOPIC, TIMING_TOPIC, EVENTS_TOPIC = "/sea/state", "/sea/timing", "/sea/events"
#: ``/sea/state`` fields that ``replay`` needs (older logs lack the last four).
REPLAY_FIELDS = ("cycle", "q_rad", "theta_rad", "q_d_rad", "current_meas_permille",
                 "t_ns", "fresh", "torque_request_nm", "torque_cmd_nm")


@dataclass
class RunLog:
    """Everything ``report`` and ``replay`` read from one log."""

    path: Path
    cfg: Config
    config_source: str  # the file(s) the run's configuration came from
    run_info: dict[str, str]  # the sea_hil.run record (version, commit, command line, bus)
    outcome: Outcome | None  # None: a truncated log (the record is written at the end)
    states: list[dict[str, Any]]  # /sea/state messages in log-time order
    timing: dict[int, dict[str, Any]]  # /sea/timing by log time (= the cycle's t_ns)
    events: list[Event]  # /sea/events (older logs: kinds inferred from the text)
    recovery: Recovery | None  # set when the file was truncated
    mode: str  # lockstep | realtime | sim: the outcome's, else inferred
    notes: list[str] = field(default_factory=list)  # what the reader had to work around

    @property
    def label(self) -> str:
        """e.g. ``l1rrc 1.5 kg``."""
        return f"{self.cfg.controller.kind} {self.cfg.plant.load_kg:g} kg"

    @property
    def period_ns(self) -> int:
        return round(self.cfg.controller.period_s * 1e9)

    def column(self, name: str) -> list[float]:
        """One numeric /sea/state field per cycle, null (non-finite) as NaN."""
        return [_num(s.get(name)) for s in self.states]

    def t_ns(self) -> list[int]:
        return [int(s["t_ns"]) for s in self.states]

    def metrics(self) -> dict[str, Any]:
        """The run's metrics recomputed online from /sea/state, as the run computed them."""
        acc = run_metrics_for(self.cfg)
        for s in self.states:
            acc.add(int(s["t_ns"]), str(s.get("phase", "scenario")), _num(s.get("q_rad")),
                    _num(s.get("q_d_rad")), _num(s.get("dq_rad_s")),
                    _num(s.get("current_cmd_permille")))  # fmt: skip
            reason = s.get("fault_reason")
            if reason is not None:
                acc.fault(fault_of_reason(str(reason), int(s["cycle"]), int(s["t_ns"])))
        return acc.result()

    def events_json(self) -> list[dict[str, Any]]:
        """The ``events`` of ``--json``."""
        return [e.to_json() for e in self.events]

    def timing_stats(self) -> TimingStats | None:
        """Loop timing from /sea/timing (None for a sim log, which has none).

        Feedback latency counts only cycles whose feedback was complete; missed deadlines
        are the overrun cycles plus the cycles skipped by stalls longer than the tolerance
        (gaps in the cycle count); every skipped cycle is counted in ``skipped_cycles``.
        """
        if not self.timing:
            return None
        rows = [(s, self.timing.get(int(s["t_ns"]))) for s in self.states]
        pairs = [(s, t) for s, t in rows if t is not None]
        cycles = [int(s["cycle"]) for s in self.states]
        # cycles skipped after a stall: gaps in the cycle count (older logs), or runs of state
        # messages without a timing message (the runtime logs skipped cycles as stale ones)
        cycles = sorted(set(cycles))
        gaps = [b - a - 1 for a, b in itertools.pairwise(cycles) if b - a > 1]
        run = 0
        for _, t in rows:
            if t is None:
                run += 1
            elif run:
                gaps.append(run)
                run = 0
        if run:
            gaps.append(run)
        tolerance = (self.outcome.deadline_tolerance_us if self.outcome is not None
                     else self.cfg.safety.deadline_tolerance_us)
        period_us = self.cfg.controller.period_s * 1e6
        skipped = sum(gaps)
        missed_by_stalls = sum(g for g in gaps if g * period_us > tolerance)
        return timing_of(
            (_num(t["period_error_us"]) for _, t in pairs),
            (_num(t["compute_us"]) for _, t in pairs),
            (_num(t["feedback_latency_us"]) if s.get("fresh", True) else None for s, t in pairs),
            (bool(t["overrun"]) for _, t in pairs),
            skipped,
            missed_by_stalls,
            tolerance,
        )

    def outcome_or_inferred(self) -> Outcome:
        """The outcome record, or what the log shows of it when the record is missing."""
        if self.outcome is not None:
            return self.outcome
        fault = any(s.get("fault_reason") is not None for s in self.states)
        return Outcome(
            mode=self.mode,
            exit_reason="fault" if fault else "unknown",
            cycles=len(self.states),
            deadline_tolerance_us=self.cfg.safety.deadline_tolerance_us,
            bitrate=self.cfg.bus.bitrate_or_default,
        )


def _num(value: Any) -> float:
    return math.nan if value is None else float(value)


def _infer_mode(states: Sequence[dict[str, Any]], timing: dict[int, dict[str, Any]],
                period_ns: int) -> str:
    if not timing:
        return "sim"
    exact = all(int(s["t_ns"]) == int(s["cycle"]) * period_ns for s in states)
    still = all(t.get("period_error_us") == 0.0 for t in timing.values())
    return "lockstep" if exact and still else "realtime"


def load_run(path: str | os.PathLike[str]) -> RunLog:
    """Read a sea-hil run log (complete or truncated). See the module docstring for errors."""
    p = Path(path)
    if not p.exists():
        raise UsageError(f"{p}: no such file")
    if p.is_dir():
        raise UsageError(f"{p}: is a directory, not an MCAP log")
    try:
        with LogReader(p, recover=True) as reader:
            meta = reader.metadata()
            recovery = reader.recovery
            states, timing, events = [], {}, []
            for msg in reader.messages((STATE_TOPIC, TIMING_TOPIC, EVENTS_TOPIC)):
                if msg.topic == STATE_TOPIC:
                    data = msg.data
                    data.setdefault("t_ns", msg.log_time_ns)  # older logs: the log time is t_ns
                    states.append(data)
                elif msg.topic == TIMING_TOPIC:
                    timing[msg.log_time_ns] = msg.data
                else:
                    events.append(event_of_log(msg.log_time_ns, msg.data))
    except RecordError as exc:
        raise UsageError(f"not a readable MCAP log: {exc}") from None
    states.sort(key=lambda s: int(s["cycle"]))  # cycle order, as the run computed its metrics
    where = str(p)
    if recovery is not None and not meta:
        raise ConfigError(f"{where}: not a complete MCAP file and nothing readable in it "
                          f"({recovery.reason})")
    config = meta.get(md.CONFIG)
    if config is None or "yaml" not in config:
        raise ConfigError(f"{where}: no {md.CONFIG} metadata record: not a sea-hil run log "
                          f"(the configuration is needed to rebuild the run)")
    cfg = parse_config(config["yaml"], f"{where} [{md.CONFIG}]")
    if not states:
        raise ConfigError(f"{where}: no {STATE_TOPIC} messages: the run logged no cycle")
    outcome = None
    if OUTCOME in meta:
        outcome = Outcome.from_metadata(meta[OUTCOME], where)
    period_ns = round(cfg.controller.period_s * 1e9)
    notes: list[str] = []
    if outcome is not None:
        mode = outcome.mode
    else:
        mode = _infer_mode(states, timing, period_ns)
        notes.append(f"no {OUTCOME} record (run cut short?): mode inferred as {mode}, "
                     f"exit reason and bus counts unknown")
    if recovery is not None:
        notes.insert(0, f"truncated log read in recovery mode: {recovery.valid_bytes} of "
                        f"{recovery.file_bytes} bytes, {recovery.chunks} complete chunks "
                        f"({recovery.reason}); {len(states)} cycles recovered")
    if outcome is not None and outcome.log_dropped:
        notes.append(f"the recorder dropped {outcome.log_dropped} records (queue full)")
    if outcome is not None and outcome.cycles and outcome.cycles != len(states) \
            and recovery is None:
        notes.append(f"{outcome.cycles} cycles ran but {len(states)} are in the log")
    return RunLog(p, cfg, config.get("source", "?"), dict(meta.get(md.RUN, {})), outcome,
                  states, timing, events, recovery, mode, notes)
