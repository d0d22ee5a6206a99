"""Offline closed loop: controller, guard and plant model, no CAN, fully deterministic.

Timing matches the CAN path exactly: the sample of cycle k is taken at t_k = k·T, and the
command computed from it acts over [t_{k+d}, t_{k+d+1}) with d = actuation_delay_cycles (1 for
a CiA 402 drive in cyclic synchronous torque mode, which applies a target at the next SYNC).
Positions and currents are quantised exactly as the emulated devices quantise them (encoder
increments, whole ‰ in the PDOs), so a lockstep CAN run reproduces ``sim`` bit for bit.

Memory is bounded: a run keeps no per-cycle list. ``CycleTally`` computes the metrics online
and a running digest of every cycle's record; whoever needs the records observes them as
they are made (``on_cycle``) or reads them back from the MCAP log.
"""

from __future__ import annotations

import hashlib
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

from sea_hil import build
from sea_hil.config import Config
from sea_hil.cycle import CycleRecord
from sea_hil.metrics import RunMetrics, StepSpec
from sea_hil.model.encoder import quantise
from sea_hil.model.sea import SeaModel
from sea_hil.safety.guard import Health
from sea_hil.sampling import SampleSchedule, Slot
from sea_hil.trajectory import start_rad

#: ``(record, true contact torque N·m, true link speed rad/s)`` of one offline cycle.
TruthObserver = Callable[[CycleRecord, float, float], None]


def step_spec(cfg: Config) -> StepSpec:
    sc = cfg.scenario
    return StepSpec(
        start_rad(sc, math.radians(cfg.plant.initial_position_deg)),
        math.radians(sc.target_deg),
        sc.step_time_s,
        is_step=sc.trajectory in ("step", "ramp"),
    )


def planned_cycles(cfg: Config) -> int:
    """The cycles the scenario plans: duration / period."""
    return round(cfg.scenario.duration_s / cfg.controller.period_s)


def run_metrics_for(cfg: Config) -> ScenarioMetrics:
    """An empty online metrics accumulator for a run of ``cfg``."""
    return ScenarioMetrics(cfg)


class ScenarioMetrics:
    """A run's online metrics, counted from the scenario's t = 0.

    After a first motion (README, "First motion") the samples of the earlier phases (hold,
    approach, settle) are skipped and times count from the scenario's first sample;
    ``scenario.start_deg: measured`` makes that sample's q the step's start. A run without
    a first motion (``sim``, a link already at the start) is counted from its first sample,
    exactly as before. Faults count in every phase.
    """

    def __init__(self, cfg: Config) -> None:
        self._cfg = cfg
        self.metrics = RunMetrics(step_spec(cfg), planned_cycles(cfg),
                                  cfg.safety.current_limit_permille)  # fmt: skip
        self._t0_ns: int | None = None
        self.cycles = 0  # every cycle added, first motion included
        self.approach_s: float | None = None  # the scenario's t = 0 after enable, s

    @property
    def faults(self) -> list[dict[str, Any]]:
        return self.metrics.faults

    def add(self, t_ns: int, phase: str, q_rad: float, q_d_rad: float, dq_rad_s: float,
            current_cmd_permille: float) -> None:  # fmt: skip
        """One cycle's sample (``phase`` "scenario" once the first motion is over)."""
        self.cycles += 1
        if self._t0_ns is None:
            if phase != "scenario":
                return
            self._t0_ns = t_ns
            if self.cycles > 1:
                self.approach_s = t_ns * 1e-9
            if self._cfg.scenario.start_deg == "measured":
                spec = replace(step_spec(self._cfg), start_rad=q_rad)
                self.metrics = RunMetrics(spec, planned_cycles(self._cfg),
                                          self._cfg.safety.current_limit_permille)  # fmt: skip
        self.metrics.add((t_ns - self._t0_ns) * 1e-9, q_rad, q_d_rad, dq_rad_s,
                         current_cmd_permille)  # fmt: skip

    def fault(self, fault: dict[str, Any]) -> None:
        if not self.metrics.faults:
            self.metrics.fault(fault)

    def contact(self, torque_nm: float) -> None:
        self.metrics.contact(torque_nm)

    def result(self) -> dict[str, Any]:
        m = self.metrics.result()
        if self.approach_s is not None:
            m["approach_s"] = self.approach_s  # the scenario started this long after enable
        return m


def fault_of(rec: CycleRecord) -> dict[str, Any] | None:
    """The latched fault shown by one cycle, as reported in JSON (None: no trip)."""
    st = rec.safe.status
    if st.reason is None:
        return None
    return {"reason": st.reason.name.lower(), "detail": st.detail, "cycle": rec.cycle,
            "t_s": rec.t_ns * 1e-9}  # fmt: skip


def faults_of(records: list[CycleRecord]) -> list[dict[str, Any]]:
    """The latched fault (at most one per run), as reported in JSON."""
    for r in records:
        fault = fault_of(r)
        if fault is not None:
            return [fault]
    return []


def record_digest_bytes(rec: CycleRecord) -> bytes:
    """What the digest hashes of one record: its ``repr`` (every field; floats exactly)."""
    return repr(rec).encode()


class CycleTally:
    """What a run keeps of its cycles: the online metrics and a running digest.

    ``digest`` is blake2b (16 bytes) over ``record_digest_bytes`` of every record in order:
    two runs with equal digests produced the same records bit for bit. ``last`` is the
    latest record. Memory: the metrics window only.
    """

    def __init__(self, cfg: Config, *, digest: bool = True) -> None:
        self.metrics = run_metrics_for(cfg)
        self._hash = hashlib.blake2b(digest_size=16) if digest else None
        self.last: CycleRecord | None = None

    @property
    def cycles(self) -> int:
        return self.metrics.cycles

    def add(self, rec: CycleRecord) -> None:
        """One cycle's record, in cycle order."""
        self.metrics.add(rec.t_ns, rec.phase, rec.q_rad, rec.q_d_rad, rec.estimates.dq_rad_s,
                         rec.safe.current_permille)  # fmt: skip
        if not self.metrics.faults:
            fault = fault_of(rec)
            if fault is not None:
                self.metrics.fault(fault)
        if self._hash is not None:
            self._hash.update(record_digest_bytes(rec))
        self.last = rec

    @property
    def digest(self) -> str | None:
        """Hex digest of the records so far (None: not kept, e.g. in real time)."""
        return None if self._hash is None else self._hash.hexdigest()


@dataclass
class SimResult:
    config: Config
    tally: CycleTally = field(init=False)

    def __post_init__(self) -> None:
        self.tally = CycleTally(self.config)

    @property
    def cycles(self) -> int:
        return self.tally.cycles

    @property
    def digest(self) -> str | None:
        return self.tally.digest

    def metrics(self) -> dict[str, Any]:
        """The figures of ``sim --json`` (without ``events``, which the logger keeps)."""
        return self.tally.metrics.result()


def simulate(
    cfg: Config,
    on_cycle: Callable[[CycleRecord], None] | None = None,
    *,
    truth: TruthObserver | None = None,
) -> SimResult:
    """Run the scenario of ``cfg`` for its duration. Each record goes to ``on_cycle`` and,
    with the plant's true contact torque and link speed, to ``truth``; none is kept."""
    schedule = build.make_schedule(cfg)
    if not schedule.nominal:
        return _simulate_scheduled(cfg, schedule, on_cycle, truth)
    model = build.make_model(cfg)
    period_s = cfg.controller.period_s
    cycle = build.make_cycle(cfg)
    n_link, n_motor = cfg.encoders.link_increments_per_rev, cfg.encoders.motor_increments_per_rev
    delay = cfg.controller.actuation_delay_cycles
    pending: deque[float] = deque([0.0] * delay)
    result = SimResult(cfg)
    healthy = Health()
    n = round(cfg.scenario.duration_s / period_s)
    for k in range(n):
        s = model.state
        rec = cycle.step(
            k,
            quantise(s.q_rad, n_link),
            quantise(s.theta_rad, n_motor),
            float(round(s.current_permille)),  # the drive reports whole ‰
            healthy,
        )
        _keep(result, model, rec, on_cycle, truth)
        pending.append(float(round(rec.safe.current_permille)))  # RPDO carries whole ‰
        model.step(pending.popleft())
    return result


def _keep(
    result: SimResult,
    model: SeaModel,
    rec: CycleRecord,
    on_cycle: Callable[[CycleRecord], None] | None,
    truth: TruthObserver | None,
) -> None:
    """Tally one record (and the plant's true contact torque); hand it on."""
    s = model.state
    result.tally.add(rec)
    contact = model.contact_torque_nm(s.q_rad, s.dq_rad_s)
    result.tally.metrics.contact(contact)
    if on_cycle is not None:
        on_cycle(rec)
    if truth is not None:
        truth(rec, contact, s.dq_rad_s)


def _simulate_scheduled(
    cfg: Config,
    schedule: SampleSchedule,
    on_cycle: Callable[[CycleRecord], None] | None,
    truth: TruthObserver | None,
) -> SimResult:
    """``simulate`` with timing faults: samples at the schedule's times, and the plant
    integrated between two SYNCs with the command the drive latched at the earlier one (the
    last RPDO before it: a later RPDO overwrites an unapplied one, as on the bus).

    The drive applies at each SYNC the RPDO ``actuation_delay_cycles`` RPDOs back.
    """
    model = build.make_model(cfg)
    period_ns = round(cfg.controller.period_s * 1e9)
    cycle = build.make_cycle(cfg)
    n_link, n_motor = cfg.encoders.link_increments_per_rev, cfg.encoders.motor_increments_per_rev
    delay = cfg.controller.actuation_delay_cycles
    pending: deque[float] = deque([0.0] * delay, maxlen=max(delay, 1))
    applied, last_sync_ns = 0.0, 0
    result = SimResult(cfg)
    # no SYNC: no sample. A lost SYNC is stale feedback (safety.stale_feedback_cycles); a
    # stall's cycles are skipped by the controller itself, none owed (as in real time)
    health = {Slot.NORMAL: Health(), Slot.NO_SYNC: Health(fresh=False),
              Slot.STALLED: Health(fresh=False, sample_owed=False)}  # fmt: skip
    n = round(cfg.scenario.duration_s / cfg.controller.period_s)
    for k in range(n):
        t_ns, slot = schedule.cycle(k)
        if slot is Slot.NORMAL:
            if k:
                gap = t_ns - last_sync_ns
                model.step(applied, None if gap == period_ns else gap * 1e-9)
            last_sync_ns = t_ns
            if delay:
                applied = pending.popleft()
        s = model.state
        rec = cycle.step(k, quantise(s.q_rad, n_link), quantise(s.theta_rad, n_motor),
                         float(round(s.current_permille)), health[slot], t_ns)  # fmt: skip
        _keep(result, model, rec, on_cycle, truth)
        if slot is not Slot.STALLED:
            sent = float(round(rec.safe.current_permille))
            if delay:
                pending.append(sent)
            elif slot is Slot.NORMAL:
                applied = sent
    return result
