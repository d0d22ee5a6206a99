"""Figures 1 and 2: controller step time, the offline simulator; a cycle hot vs paced."""

from __future__ import annotations

import collections
import contextlib
import os
import time
from typing import Any

from sea_hil import build
from sea_hil.config import Config, load_config, override
from sea_hil.cycle import CycleRecord
from sea_hil.runtime.clock import RealTimeClock, try_realtime
from sea_hil.safety.guard import Health
from sea_hil.signals import Observation
from sea_hil.sim import simulate
from tools.bench.common import med, percentile


def records_of(cfg: Config) -> list[CycleRecord]:
    """Every record of a sim of ``cfg`` (the benchmarks replay them)."""
    records: list[CycleRecord] = []
    simulate(cfg, records.append)
    return records


def bench_controller(cycles: int, repeats: int) -> dict[str, dict[str, Any]]:
    """Per variant: median and p99 of the step time in µs, per repeat and overall (median)."""

    base = load_config(None)
    trace = records_of(override(base, "bench", **{"scenario.duration_s": cycles / 1000}))
    obs = [
        Observation(r.t_ns, r.q_rad, r.theta_rad, r.q_d_rad, r.current_meas_permille,
                    r.safe.torque_nm)
        for r in trace
    ]  # fmt: skip
    kinds = {"RRC": "rrc", "L1-RRC": "l1rrc", "L1-RRC-GC": "l1rrc-gc"}
    healthy = Health()
    clock = time.perf_counter_ns
    per_repeat: dict[str, list[dict[str, float]]] = collections.defaultdict(list)
    for _ in range(repeats):
        alone = {n: build.make_controller(override(base, "b", **{"controller.kind": k}))
                 for n, k in kinds.items()}  # fmt: skip
        guarded = {n: (build.make_controller(override(base, "b", **{"controller.kind": k})),
                       build.make_guard(base)) for n, k in kinds.items()}  # fmt: skip
        times: dict[str, list[float]] = collections.defaultdict(list)
        for o in obs:  # interleaved: machine noise hits every variant alike
            for n in kinds:
                c = alone[n]
                t0 = clock()
                c.step(o)
                t1 = clock()
                times[n].append((t1 - t0) * 1e-3)
                c, g = guarded[n]
                t0 = clock()
                g.apply(c.step(o), o, healthy)
                t1 = clock()
                times[f"{n} + safety"].append((t1 - t0) * 1e-3)
        for name, t in times.items():
            per_repeat[name].append({"p50": percentile(t, 50) or 0.0,
                                     "p99": percentile(t, 99) or 0.0})  # fmt: skip
    return {
        name: {"p50": med([r["p50"] for r in reps]), "p99": med([r["p99"] for r in reps]),
               "p99_range": (min(r["p99"] for r in reps), max(r["p99"] for r in reps))}
        for name, reps in per_repeat.items()
    }  # fmt: skip


def bench_sim(duration_s: float, repeats: int) -> dict[str, Any]:
    """Real-time factor per controller (median of repeats) and a per-cycle breakdown (µs)."""

    out: dict[str, Any] = {"duration_s": duration_s}
    for kind in ("rrc", "l1rrc"):
        cfg = override(load_config(None), "bench", **{"scenario.duration_s": duration_s,
                                                      "controller.kind": kind})  # fmt: skip
        rtf = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            simulate(cfg)
            rtf.append(duration_s / (time.perf_counter() - t0))
        n = round(duration_s / cfg.controller.period_s)
        # breakdown: the plant alone, and the control cycle alone, on the same run's data
        trace = records_of(cfg)
        model = build.make_model(cfg)
        t0 = time.perf_counter_ns()
        for r in trace:
            model.step(r.safe.current_permille)
        plant_us = (time.perf_counter_ns() - t0) * 1e-3 / n
        cycle = build.make_cycle(cfg)
        t0 = time.perf_counter_ns()
        for r in trace:
            cycle.step(r.cycle, r.q_rad, r.theta_rad, r.current_meas_permille)
        cycle_us = (time.perf_counter_ns() - t0) * 1e-3 / n
        out[kind] = {"rtf": med(rtf), "rtf_all": rtf, "cycle_total_us": 1e6 / med(rtf) / 1e3,
                     "plant_us": plant_us, "control_cycle_us": cycle_us}  # fmt: skip
    return out


def bench_hot_vs_paced(cycles: int) -> dict[str, float]:
    """ControlCycle.step (L1-RRC) back to back, and paced at 1 kHz by RealTimeClock (sleep, then
    spin the last 150 µs) and by a clock that spins the whole period; median µs per step.
    Pinned with SCHED_FIFO where permitted, like the controller loop."""

    cfg = override(load_config(None), "bench", **{"scenario.duration_s": cycles / 1000})
    trace = records_of(cfg)
    out: dict[str, float] = {}
    saved = os.sched_getaffinity(0), os.sched_getscheduler(0)
    try_realtime()
    try:
        for name, spin_ns in (("hot", None), ("paced", 150_000), ("paced_spinning", 1_000_000)):
            cycle = build.make_cycle(cfg)  # 1 kHz: the default period
            clock = RealTimeClock(1_000_000, spin_ns or 0)
            clock.start()
            times = []
            for k, r in enumerate(trace):
                if spin_ns is not None:
                    clock.wait_cycle(k + 1)
                t0 = time.perf_counter_ns()
                cycle.step(k, r.q_rad, r.theta_rad, r.current_meas_permille)
                times.append((time.perf_counter_ns() - t0) * 1e-3)
            out[name] = percentile(times, 50) or 0.0
    finally:
        with contextlib.suppress(OSError):
            os.sched_setscheduler(0, saved[1], os.sched_param(0))
            os.sched_setaffinity(0, saved[0])
    return out
