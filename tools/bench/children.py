"""What runs in a child process (``tools/bench.py --child JSON``): one controller run, the
empty loop, the UDP ping-pong."""

from __future__ import annotations

import gc
import json
import os
import socket
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from sea_hil.config import Config, load_config, override
from sea_hil.cycle import CycleRecord
from sea_hil.runtime.bus import open_bus, parse_bus
from sea_hil.runtime.clock import LockstepClocks, RealTimeClock, RealTimeClocks, try_realtime
from sea_hil.runtime.controller import ControllerNode, RunOptions
from sea_hil.sim import simulate
from sea_hil.summary.timing import TimingStats
from tools.bench.common import ENTRY, PYTHON, percentile, stats


@dataclass
class GcPauses:
    """gc.callbacks hook: how long each collection took, by generation (µs)."""

    pauses: dict[int, list[float]] = field(default_factory=lambda: {0: [], 1: [], 2: []})
    _t0: int = 0

    def __call__(self, phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            self._t0 = time.perf_counter_ns()
        else:
            self.pauses[info["generation"]].append((time.perf_counter_ns() - self._t0) * 1e-3)

    def summary(self) -> dict[str, Any]:
        return {f"gen{g}": {"count": len(p), "max_us": max(p, default=0.0),
                            "total_ms": sum(p) * 1e-3} for g, p in self.pauses.items()}  # fmt: skip


def child_config(p: dict[str, Any]) -> Config:
    keys = {"scenario.duration_s": p["seconds"], "controller.kind": p.get("kind_ctrl", "l1rrc")}
    if "period_s" in p:
        keys["controller.period_s"] = p["period_s"]
    return override(load_config(None), "bench", **keys)


class PollingLockstepClocks(LockstepClocks):
    """A wait for TPDOs polls (receive timeout 0) instead of blocking in select: the vCPU
    never idles while the loop waits (an experiment, not the stack)."""

    def recv_timeout_s(self, remaining_ns: int) -> float | None:
        del remaining_ns
        return 0.0


class PollingRealTimeClocks(RealTimeClocks):
    """Real time, waiting for TPDOs as ``PollingLockstepClocks`` (an experiment)."""

    def recv_timeout_s(self, remaining_ns: int) -> float | None:
        del remaining_ns
        return 0.0


def child_lockstep(p: dict[str, Any]) -> dict[str, Any]:
    cfg = child_config(p)
    if "cpu" in p:  # local experiment: pin the controller process
        os.sched_setaffinity(0, {p["cpu"]})
    poll = p.get("gather") == "poll"  # local experiment, as in child_realtime
    clocks = (PollingLockstepClocks if poll else LockstepClocks)(
        round(cfg.controller.period_s * 1e9)
    )
    bus = open_bus(parse_bus("udp_multicast"))
    try:
        res = ControllerNode(cfg, bus, clocks).execute()
    finally:
        bus.shutdown()
    same = res.tally.digest == simulate(cfg).digest
    return {"exit": res.exit_reason, "cycles": res.cycles, "loop_s": res.wall_s,
            "bit_identical": same}  # fmt: skip


@dataclass
class KeptTiming(TimingStats):
    """TimingStats that also keeps every figure (the benchmark's exact percentiles; the
    stack keeps histograms only)."""

    kept: dict[str, list[float]] = field(
        default_factory=lambda: {"period_error_us": [], "compute_us": [], "latency_us": [],
                                 "late_us": []})  # fmt: skip

    def add(self, period_error_us: float, compute_us: float, latency_us: float | None,
            missed: bool, late_us: float | None = None) -> None:  # fmt: skip
        super().add(period_error_us, compute_us, latency_us, missed, late_us)
        self.kept["period_error_us"].append(period_error_us)
        self.kept["compute_us"].append(compute_us)
        if latency_us is not None:
            self.kept["latency_us"].append(latency_us)
        if late_us is not None:
            self.kept["late_us"].append(late_us)


def child_realtime(p: dict[str, Any]) -> dict[str, Any]:
    """One real-time run as ``sea-hil run --no-log``; local experiments: ``spin_ns`` (the
    clock's spin before each deadline), ``gather="poll"``. (``gc="off"`` was the experiment
    that made ``execute`` collect, freeze and disable the collector for the loop: it is the
    stack's own behaviour now.)"""
    cfg = child_config(p)
    period_ns = round(cfg.controller.period_s * 1e9)
    # wait for TPDOs: the stack's default at 1 kHz, the same fraction of other periods
    budget_ns = RunOptions().feedback_budget_ns * period_ns // 1_000_000
    poll = p.get("gather") == "poll"
    clocks = (PollingRealTimeClocks if poll else RealTimeClocks)(
        period_ns, p.get("spin_ns", 150_000)
    )
    pauses = GcPauses()
    gc.callbacks.append(pauses)
    bus = open_bus(parse_bus("udp_multicast"))
    try:
        stale = [0]

        def count_stale(rec: CycleRecord) -> None:
            stale[0] += not rec.fresh

        node = ControllerNode(cfg, bus, clocks, RunOptions(feedback_budget_ns=budget_ns,
                                                           on_cycle=count_stale))
        timing = KeptTiming(tolerance_us=node.result.timing.tolerance_us)
        node.result.timing = timing
        cpu0 = time.process_time()
        res = node.execute()
        cpu_s = time.process_time() - cpu0
    finally:
        bus.shutdown()
    t, kept = timing, timing.kept
    # per cycle, how late its work ended (µs after its deadline): wake-up error + SYNC to
    # the end of its work (feedback wait, compute, RPDO)
    late = kept["late_us"]
    expected = round(p["seconds"] * 1e9 / period_ns)
    skipped = expected - res.cycles if res.exit_reason == "completed" else 0
    return {
        "exit": res.exit_reason, "fault": None if res.fault is None else res.fault.reason.value,
        "cycles": res.cycles, "expected": expected,
        "period_error_us": kept["period_error_us"], "compute_us": stats(kept["compute_us"]),
        "latency_us": stats(kept["latency_us"]), "late_us": stats(late),
        "missed": sum(x > period_ns * 1e-3 for x in late) + skipped,
        "missed_stack": t.missed_deadlines, "tolerance_us": t.tolerance_us,
        "stale": stale[0],
        "scheduler": res.realtime.scheduler if res.realtime else "",
        "affinity": res.realtime.affinity if res.realtime else "",
        "cpu_s": cpu_s, "wall_s": res.wall_s, "gc": pauses.summary(),
    }  # fmt: skip


def child_floor(p: dict[str, Any]) -> dict[str, Any]:
    """The empty loop: the stack's RealTimeClock and scheduling, no work at all."""

    period_ns = round(p["period_s"] * 1e9)
    n = round(p["seconds"] * 1e9 / period_ns)
    setup = try_realtime()
    clock = RealTimeClock(period_ns)
    tolerance_ns = p["tolerance_us"] * 1000  # the stack's deadline_tolerance_us
    errors: list[float] = []
    missed = missed_stack = 0
    clock.start()
    k = 1
    while k < n:
        err = clock.wait_cycle(k)
        errors.append(err * 1e-3)
        missed += err > period_ns
        missed_stack += err > tolerance_ns
        k += 1
        behind = clock.now_ns() // period_ns - k  # same stall rule as ControllerNode.run
        if behind > 1:
            missed += behind
            missed_stack += behind
            k += behind
    return {"period_error_us": errors, "missed": missed, "missed_stack": missed_stack,
            "scheduler": setup.scheduler, "affinity": setup.affinity}  # fmt: skip


def child_pingpong(p: dict[str, Any]) -> dict[str, Any]:
    """Ping a ``pong`` child (this script) over UDP on 127.0.0.1; round-trip times in µs."""

    os.sched_setaffinity(0, {p["cpu"]})
    mine = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mine.bind(("127.0.0.1", 0))
    mine.settimeout(10.0)
    count = p["round_trips"] + 100  # the first 100 are a warm-up
    pong = {"kind": "pong", "cpu": p["peer_cpu"], "reply": mine.getsockname()[1], "count": count}
    peer = subprocess.Popen([PYTHON, str(ENTRY), "--child", json.dumps(pong)],
                            stdout=subprocess.DEVNULL)  # fmt: skip
    rtt: list[float] = []
    try:
        _, address = mine.recvfrom(64)  # the peer's "ready", from the port it listens on
        for k in range(count):
            t0 = time.perf_counter_ns()
            mine.sendto(b"x" * 16, address)
            mine.recv(64)
            if k >= 100:
                rtt.append((time.perf_counter_ns() - t0) * 1e-3)
    finally:
        peer.wait(timeout=10)
    return {"rtt_us": percentile(rtt, 50), "rtt_p99_us": percentile(rtt, 99)}


def child_pong(p: dict[str, Any]) -> dict[str, Any]:

    os.sched_setaffinity(0, {p["cpu"]})
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(10.0)
    reply = ("127.0.0.1", p["reply"])
    s.sendto(b"ready", reply)
    for _ in range(p["count"]):
        s.sendto(s.recv(64), reply)
    return {}


CHILDREN: dict[str, Callable[[dict[str, Any]], dict[str, Any]]] = {
    "lockstep": child_lockstep, "realtime": child_realtime, "floor": child_floor,
    "pingpong": child_pingpong, "pong": child_pong,
}  # fmt: skip
