#!/usr/bin/env python3
"""Benchmark of the core: controller step time (median, p99) and the simulator's real-time factor.

Usage: .venv/bin/python tools/bench_core.py [--cycles N]
All controllers are measured in one run, interleaved, on the same recorded observations.
"""

from __future__ import annotations

import argparse
import statistics
import time

from sea_hil import build
from sea_hil.config import load_config, override
from sea_hil.safety.guard import Health
from sea_hil.signals import Observation
from sea_hil.sim import simulate


def percentile(values: list[float], p: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, int(p / 100 * len(s)))]


def controller_times(cycles: int) -> dict[str, list[float]]:
    base = load_config(None)
    trace = simulate(override(base, "bench", **{"scenario.duration_s": cycles / 1000}))
    obs = [
        Observation(r.t_ns, r.q_rad, r.theta_rad, r.q_d_rad, r.current_meas_permille,
                    r.safe.torque_nm)
        for r in trace.records
    ]
    names = ["rrc", "l1rrc", "l1rrc-gc"]
    ctrls = {n: build.make_controller(override(base, "bench", **{"controller.kind": n}))
             for n in names}
    guards = {n: build.make_guard(base) for n in names}
    times: dict[str, list[float]] = {f"{n}{s}": [] for n in names for s in ("", " + safety")}
    healthy = Health()
    clock = time.perf_counter_ns
    for o in obs:  # interleaved so that machine noise hits every variant alike
        for n in names:
            c = ctrls[n]
            t0 = clock()
            c.step(o)
            t1 = clock()
            cmd = c.step(o)
            guards[n].apply(cmd, o, healthy)
            t2 = clock()
            times[n].append((t1 - t0) / 1e3)
            times[f"{n} + safety"].append((t2 - t1) / 1e3)
    return times


def sim_rtf(duration_s: float, kind: str) -> float:
    cfg = override(load_config(None), "bench", **{"scenario.duration_s": duration_s,
                                                  "controller.kind": kind})
    t0 = time.perf_counter()
    simulate(cfg)
    return duration_s / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cycles", type=int, default=5000)
    args = ap.parse_args()
    print(f"controller step time over {args.cycles} cycles (µs)")
    print(f"  {'variant':<20} {'median':>8} {'p99':>8}")
    for name, t in controller_times(args.cycles).items():
        print(f"  {name:<20} {statistics.median(t):8.1f} {percentile(t, 99):8.1f}")
    print("offline simulator real-time factor (3 s scenario, best of 3)")
    for kind in ("rrc", "l1rrc"):
        print(f"  {kind:<20} {max(sim_rtf(3.0, kind) for _ in range(3)):8.1f}×")


if __name__ == "__main__":
    main()
