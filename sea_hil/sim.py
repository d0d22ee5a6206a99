"""Offline closed loop: controller, guard and plant model, no CAN, fully deterministic.

Timing matches the CAN path exactly: the sample of cycle k is taken at t_k = k·T, and the
command computed from it acts over [t_{k+d}, t_{k+d+1}) with d = actuation_delay_cycles (1 for
a CiA 402 drive in cyclic synchronous torque mode, which applies a target at the next SYNC).
Positions and currents are quantised exactly as the emulated devices quantise them (encoder
increments, whole ‰ in the PDOs), so a lockstep CAN run reproduces ``sim`` bit for bit.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sea_hil import build
from sea_hil.config import Config
from sea_hil.cycle import CycleRecord
from sea_hil.metrics import StepSpec, run_metrics
from sea_hil.model.encoder import quantise
from sea_hil.model.sea import SeaModel
from sea_hil.safety.guard import Health
from sea_hil.sampling import SampleSchedule, Slot
from sea_hil.trajectory import start_rad


@dataclass
class SimResult:
    config: Config
    records: list[CycleRecord] = field(default_factory=list)
    contact_torque_nm: list[float] = field(default_factory=list)  # true wall torque per cycle
    true_dq_rad_s: list[float] = field(default_factory=list)

    def metrics(self) -> dict[str, Any]:
        return result_metrics(self.config, self.records, self.contact_torque_nm)


def step_spec(cfg: Config) -> StepSpec:
    sc = cfg.scenario
    return StepSpec(
        start_rad(sc, math.radians(cfg.plant.initial_position_deg)),
        math.radians(sc.target_deg),
        sc.step_time_s,
        is_step=sc.trajectory in ("step", "ramp"),
    )


def faults_of(records: list[CycleRecord]) -> list[dict[str, Any]]:
    """The latched fault (at most one per run), as reported in JSON."""
    for r in records:
        st = r.safe.status
        if st.reason is not None:
            return [
                {
                    "reason": st.reason.name.lower(),
                    "detail": st.detail,
                    "cycle": r.cycle,
                    "t_s": r.t_ns * 1e-9,
                }
            ]
    return []


def result_metrics(
    cfg: Config, records: list[CycleRecord], contact_torque_nm: list[float] | None
) -> dict[str, Any]:
    t = np.array([r.t_ns for r in records], dtype=float) * 1e-9
    return run_metrics(
        t,
        np.array([r.q_rad for r in records]),
        np.array([r.q_d_rad for r in records]),
        np.array([r.estimates.dq_rad_s for r in records]),
        np.array([r.safe.current_permille for r in records]),
        cfg.safety.current_limit_permille,
        step_spec(cfg),
        faults_of(records),
        None if contact_torque_nm is None else np.array(contact_torque_nm),
    )


def simulate(cfg: Config, on_cycle: Callable[[CycleRecord], None] | None = None) -> SimResult:
    """Run the scenario of ``cfg`` for its duration; returns every cycle's record."""
    schedule = build.make_schedule(cfg)
    if not schedule.nominal:
        return _simulate_scheduled(cfg, schedule, on_cycle)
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
        _keep(result, model, rec, on_cycle)
        pending.append(float(round(rec.safe.current_permille)))  # RPDO carries whole ‰
        model.step(pending.popleft())
    return result


def _keep(
    result: SimResult,
    model: SeaModel,
    rec: CycleRecord,
    on_cycle: Callable[[CycleRecord], None] | None,
) -> None:
    s = model.state
    result.records.append(rec)
    result.contact_torque_nm.append(model.contact_torque_nm(s.q_rad, s.dq_rad_s))
    result.true_dq_rad_s.append(s.dq_rad_s)
    if on_cycle is not None:
        on_cycle(rec)


def _simulate_scheduled(
    cfg: Config, schedule: SampleSchedule, on_cycle: Callable[[CycleRecord], None] | None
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
        _keep(result, model, rec, on_cycle)
        if slot is not Slot.STALLED:
            sent = float(round(rec.safe.current_permille))
            if delay:
                pending.append(sent)
            elif slot is Slot.NORMAL:
                applied = sent
    return result
