#!/usr/bin/env python3
"""sea-hil performance figures, measured side by side in one run; writes BENCHMARKS.md.

Usage (root: network namespaces and SCHED_FIFO)::

    .venv/bin/python tools/bench.py --profile  # the full set with profiles, about 4.5 minutes
    .venv/bin/python tools/bench.py            # the same without py-spy
    .venv/bin/python tools/bench.py --quick    # short runs, for a smoke check (~1 minute)

What it measures, in this order (each part repeated where the machine is noisy):

1. controller step time: RRC and L1-RRC, alone and with the safety layer (Guard.apply),
   interleaved on the same recorded observations; median and p99.
2. the offline simulator's real-time factor (``simulate``), and where its cycle goes.
3. our PDO encode/decode per cycle against the ``canopen`` package's PDO path, same mapping.
4. the MCAP recorder's cost per cycle on a paced 1 kHz loop (absorbs bench_recorder.py).
5. lockstep over CAN between two processes (``sea-hil emulate --lockstep`` and a controller
   process, python-can ``udp_multicast`` in a private network namespace): cycles per second.
6. real time at 1 kHz between two processes for 60 s, bracketed by the machine's floor: an
   empty loop that only sleeps to the same absolute deadlines with the same RealTimeClock
   (30 s before and 30 s after the stack's run).
7. a loop-rate sweep, stack and empty loop side by side at each rate.

Between 4 and 5 it also measures what the machine does to such a loop: a control cycle back to
back against the same cycle paced at 1 kHz, and a UDP round trip to a process on the same and
on the other vCPU. ``--profile`` adds py-spy profiles of the simulator and of both lockstep
processes (``.venv/bin/pip install py-spy``).

The controller process runs ``ControllerNode.execute()`` exactly as ``sea-hil run --no-log``
does (in a child of this script, so that the loop time and per-cycle figures come back
whole); the emulator is the real ``sea-hil emulate`` command. A missed deadline, for both the
stack and the empty loop, is a cycle whose work ends more than one period after its deadline
(wake-up error + SYNC to feedback + compute), plus every deadline skipped after a stall; the
stack's own counter, at its ``safety.deadline_tolerance_us`` (10 ms), is reported beside it.

Not part of the tests. The hand-written analysis at the end of BENCHMARKS.md (from the line
``<!-- analysis -->``) is kept when the file is rewritten.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import gc
import itertools
import json
import math
import os
import platform
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
import types
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from sea_hil.runtime.timing import percentile  # noqa: E402  (nearest rank, as `run --json`)

PYTHON = sys.executable
SEA_HIL = str(Path(PYTHON).with_name("sea-hil"))
ANALYSIS_MARK = "<!-- analysis -->"
EMULATOR_PREFIX: list[str] = []  # --emulator-prefix, e.g. ["chrt", "-f", "40"] (experiments)
_names = itertools.count()


# --- small helpers ---------------------------------------------------------------------------


def stats(values: list[float]) -> dict[str, float]:
    """p50/p99/max with the stack's own percentile (nearest rank)."""
    if not values:
        return {"p50": math.nan, "p99": math.nan, "max": math.nan}
    return {"p50": percentile(values, 50) or 0.0, "p99": percentile(values, 99) or 0.0,
            "max": max(values)}  # fmt: skip


def med(values: list[float]) -> float:
    return statistics.median(values) if values else math.nan


def fmt(x: float, digits: int = 1) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def log(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


# --- 1. controller step ----------------------------------------------------------------------


def bench_controller(cycles: int, repeats: int) -> dict[str, dict[str, Any]]:
    """Per variant: median and p99 of the step time in µs, per repeat and overall (median)."""
    from sea_hil import build
    from sea_hil.config import load_config, override
    from sea_hil.safety.guard import Health
    from sea_hil.signals import Observation
    from sea_hil.sim import simulate

    base = load_config(None)
    trace = simulate(override(base, "bench", **{"scenario.duration_s": cycles / 1000}))
    obs = [
        Observation(r.t_ns, r.q_rad, r.theta_rad, r.q_d_rad, r.current_meas_permille,
                    r.safe.torque_nm)
        for r in trace.records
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


# --- 2. offline simulator --------------------------------------------------------------------


def bench_sim(duration_s: float, repeats: int) -> dict[str, Any]:
    """Real-time factor per controller (median of repeats) and a per-cycle breakdown (µs)."""
    from sea_hil import build
    from sea_hil.config import load_config, override
    from sea_hil.cycle import ControlCycle
    from sea_hil.sim import simulate
    from sea_hil.trajectory import reference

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
        trace = simulate(cfg).records
        model = build.make_model(cfg)
        t0 = time.perf_counter_ns()
        for r in trace:
            model.step(r.safe.current_permille)
        plant_us = (time.perf_counter_ns() - t0) * 1e-3 / n
        cycle = ControlCycle(build.make_controller(cfg), build.make_guard(cfg),
                             reference(cfg.scenario), round(cfg.controller.period_s * 1e9),
                             cfg.plant.spring_stiffness_nm_per_rad)  # fmt: skip
        t0 = time.perf_counter_ns()
        for r in trace:
            cycle.step(r.cycle, r.q_rad, r.theta_rad, r.current_meas_permille)
        cycle_us = (time.perf_counter_ns() - t0) * 1e-3 / n
        out[kind] = {"rtf": med(rtf), "rtf_all": rtf, "cycle_total_us": 1e6 / med(rtf) / 1e3,
                     "plant_us": plant_us, "control_cycle_us": cycle_us}  # fmt: skip
    return out


# --- 3. PDO codecs: ours against canopen's PDO path ------------------------------------------


class _NullBus:
    """A bus that accepts frames and drops them (both codecs pay the same for a send)."""

    channel_info = "null"

    def send(self, msg: Any, timeout: float | None = None) -> None:
        del msg, timeout


def bench_pdo(cycles: int, repeats: int) -> dict[str, Any]:
    """One cycle's PDO work on the host: encode RPDO1, decode drive TPDO1/TPDO2 + encoder TPDO1.

    Ours: DriveHost.make_rpdo and HostNode.receive (every frame to both hosts, as the
    controller loop does) then the feedback values. canopen: RemoteNode PDO maps read from the
    same EDS files; ``.raw`` writes + ``transmit()``, ``network.notify`` + ``.raw`` reads.
    """
    import can
    import canopen

    from drivers.cia402 import EDS_PATH as DRIVE_EDS
    from drivers.cia402 import DriveHost, DriveStatus, DriveVelocity
    from drivers.cia406 import EDS_PATH as ENCODER_EDS
    from drivers.cia406 import EncoderHost
    from drivers.cia406.pdo import EncoderSample

    frames = [
        can.Message(arbitration_id=0x181, is_extended_id=False,
                    data=DriveStatus(0x1237, -120, 123456).encode()),
        can.Message(arbitration_id=0x281, is_extended_id=False,
                    data=DriveVelocity(-4567).encode()),
        can.Message(arbitration_id=0x182, is_extended_id=False,
                    data=EncoderSample(654321, 999).encode()),
    ]  # fmt: skip
    bus = _NullBus()

    drive, encoder = DriveHost(1), EncoderHost(2)
    hosts = (drive, encoder)

    def ours(k: int) -> tuple[float, ...]:
        for msg in frames:
            for h in hosts:
                h.receive(msg, k)
        fb, efb = drive.feedback, encoder.feedback
        bus.send(drive.make_rpdo(k % 500))
        return (fb.statusword, fb.current_actual_permille, fb.position_actual_inc,
                fb.velocity_actual_inc_s, efb.position_inc, efb.speed_inc_s)  # fmt: skip

    network = canopen.Network(bus)  # type: ignore[arg-type]
    nodes = [canopen.RemoteNode(1, str(DRIVE_EDS)), canopen.RemoteNode(2, str(ENCODER_EDS))]
    for node in nodes:
        network.add_node(node)
        node.tpdo.read(from_od=True)  # type: ignore[no-untyped-call]
        node.rpdo.read(from_od=True)  # type: ignore[no-untyped-call]
        node.tpdo.subscribe()  # type: ignore[no-untyped-call]
    d_t1, d_t2, e_t1 = nodes[0].tpdo[1], nodes[0].tpdo[2], nodes[1].tpdo[1]
    rpdo = nodes[0].rpdo[1]
    cw, torque = rpdo["Controlword"], rpdo["Target torque"]
    sw, cur, pos = d_t1["Statusword"], d_t1["Current actual value"], d_t1["Position actual value"]
    vel = d_t2["Velocity actual value"]
    epos, espeed = e_t1[0], e_t1[1]

    def theirs(k: int) -> tuple[float, ...]:
        for msg in frames:
            network.notify(msg.arbitration_id, msg.data, k * 1e-3)
        values = (sw.raw, cur.raw, pos.raw, vel.raw, epos.raw, espeed.raw)
        cw.raw = 0x0F
        torque.raw = k % 500
        rpdo.transmit()
        return values

    assert ours(1) == theirs(1), (ours(1), theirs(1))  # same mapping, same values
    res: dict[str, list[float]] = {"ours": [], "canopen": []}
    for _ in range(repeats):
        for name, fn in (("ours", ours), ("canopen", theirs)):
            t0 = time.perf_counter_ns()
            for k in range(cycles):
                fn(k)
            res[name].append((time.perf_counter_ns() - t0) * 1e-3 / cycles)
    o, c = med(res["ours"]), med(res["canopen"])
    return {"ours_us": o, "canopen_us": c, "ratio": c / o}


# --- 4. recorder -----------------------------------------------------------------------------


def bench_recorder(seconds: float) -> dict[str, Any]:
    """Paced 1 kHz loop, 7 records per cycle (state, timing, 5 CAN frames), with a NullRecorder
    and with a Recorder writing a temporary MCAP file; cost of the puts and of the whole cycle."""
    from sea_hil.config import load_config, override
    from sea_hil.record import CanFrame, NullRecorder, Recorder, RecordSink, add_sea_channels
    from sea_hil.runtime.controller import TimingRecord
    from sea_hil.sim import simulate

    period_ns = 1_000_000
    cycles = int(seconds * 1000)
    trace = simulate(override(load_config(None), "bench", **{"scenario.duration_s": 3.0})).records

    def loop(recorder: RecordSink) -> dict[str, list[float]]:
        ch = add_sea_channels(recorder)
        put = recorder.put
        out: dict[str, list[float]] = {"put": [], "busy": []}
        clock = time.perf_counter_ns
        start = clock() + period_ns
        for k in range(cycles):
            deadline = start + k * period_ns
            delay = deadline - clock()
            if delay > 0:
                time.sleep(delay * 1e-9)
            woke = clock()
            rec = trace[k % len(trace)]
            t_ns = k * period_ns
            frames = (
                CanFrame(t_ns, 0x080, False, 0, b"", False),
                CanFrame(t_ns, 0x201, False, 4, b"\x0f\x00\x78\x00", False),
                CanFrame(t_ns, 0x181, False, 8, b"\x27\x06\x76\x00\x10\x27\x00\x00", True),
                CanFrame(t_ns, 0x281, False, 4, b"\x00\x00\x00\x00", True),
                CanFrame(t_ns, 0x182, False, 8, b"\x10\x27\x00\x00\x00\x00\x00\x00", True),
            )
            timing = TimingRecord((woke - deadline) * 1e-3, 30.0, 300.0, False)
            before = clock()
            put(ch.state, t_ns, rec)
            put(ch.timing, t_ns, timing)
            for frame in frames:
                put(ch.frames, t_ns, frame)
            done = clock()
            out["put"].append((done - before) * 1e-3)
            out["busy"].append((done - woke) * 1e-3)
        return out

    loop(NullRecorder())  # warm-up (the first cycles pay for imports and caches)
    null = loop(NullRecorder())
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.mcap"
        with Recorder(path, overwrite=True) as recorder:
            real = loop(recorder)
        st = recorder.stats
        size = path.stat().st_size
    return {
        "cycles": cycles, "records_per_cycle": 7,
        "put_us": stats(real["put"]), "put_null_us": stats(null["put"]),
        "busy_us": stats(real["busy"]), "busy_null_us": stats(null["busy"]),
        "written": st.written, "dropped": st.dropped, "bytes_per_record": size / max(1, st.written),
    }  # fmt: skip


# --- machine effects that set the real-time figures ------------------------------------------


def bench_hot_vs_paced(cycles: int) -> dict[str, float]:
    """ControlCycle.step (L1-RRC) back to back, and paced at 1 kHz by RealTimeClock (sleep, then
    spin the last 150 µs) and by a clock that spins the whole period; median µs per step.
    Pinned with SCHED_FIFO where permitted, like the controller loop."""
    from sea_hil import build
    from sea_hil.config import load_config, override
    from sea_hil.cycle import ControlCycle
    from sea_hil.runtime.clock import RealTimeClock, try_realtime
    from sea_hil.sim import simulate
    from sea_hil.trajectory import reference

    cfg = override(load_config(None), "bench", **{"scenario.duration_s": cycles / 1000})
    trace = simulate(cfg).records
    out: dict[str, float] = {}
    saved = os.sched_getaffinity(0), os.sched_getscheduler(0)
    try_realtime()
    try:
        for name, spin_ns in (("hot", None), ("paced", 150_000), ("paced_spinning", 1_000_000)):
            cycle = ControlCycle(build.make_controller(cfg), build.make_guard(cfg),
                                 reference(cfg.scenario), 1_000_000,
                                 cfg.plant.spring_stiffness_nm_per_rad)  # fmt: skip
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


def bench_wakeup(round_trips: int) -> dict[str, float]:
    """UDP round trip (127.0.0.1, no work) to a second process on the same vCPU and on the
    other one: what one hand-off between the controller and the emulator costs at least."""
    out: dict[str, float] = {}
    cpus = sorted(os.sched_getaffinity(0))
    for name, peer_cpu in (("same_cpu", cpus[-1]), ("cross_cpu", cpus[0])):
        if name == "cross_cpu" and len(cpus) < 2:
            continue
        r = run_child(None, {"kind": "pingpong", "round_trips": round_trips,
                             "cpu": cpus[-1], "peer_cpu": peer_cpu})  # fmt: skip
        out[name] = r["rtt_us"]
        out[f"{name}_p99"] = r["rtt_p99_us"]
    return out


def child_pingpong(p: dict[str, Any]) -> dict[str, Any]:
    """Ping a ``pong`` child (this script) over UDP on 127.0.0.1; round-trip times in µs."""
    import socket

    os.sched_setaffinity(0, {p["cpu"]})
    mine = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mine.bind(("127.0.0.1", 0))
    mine.settimeout(10.0)
    count = p["round_trips"] + 100  # the first 100 are a warm-up
    pong = {"kind": "pong", "cpu": p["peer_cpu"], "reply": mine.getsockname()[1], "count": count}
    peer = subprocess.Popen([PYTHON, str(Path(__file__).resolve()), "--child", json.dumps(pong)],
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
    import socket

    os.sched_setaffinity(0, {p["cpu"]})
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(10.0)
    reply = ("127.0.0.1", p["reply"])
    s.sendto(b"ready", reply)
    for _ in range(p["count"]):
        s.sendto(s.recv(64), reply)
    return {}


# --- two processes: network namespace, emulator, children --------------------------------------


@contextlib.contextmanager
def netns() -> Iterator[str]:
    """A private network namespace with only ``lo`` and a multicast route on it."""
    name = f"seahil-bench-{os.getpid()}-{next(_names)}"
    subprocess.run(["ip", "netns", "add", name], check=True)
    try:
        subprocess.run(["ip", "-n", name, "link", "set", "lo", "up"], check=True)
        subprocess.run(["ip", "-n", name, "route", "add", "239.0.0.0/8", "dev", "lo"], check=True)
        yield name
    finally:
        subprocess.run(["ip", "netns", "del", name], check=False)


def write_config(tmp: Path, period_s: float) -> Path:
    path = tmp / f"period-{period_s:g}.yaml"
    path.write_text(f"controller:\n  period_s: {period_s!r}\n", encoding="utf-8")
    return path


@contextlib.contextmanager
def emulator(ns: str, lockstep: bool, config: Path | None = None,
             profile: Path | None = None) -> Iterator[subprocess.Popen[str]]:  # fmt: skip
    """``sea-hil emulate`` in ``ns``; stopped with SIGTERM (then SIGKILL) on the way out."""
    cmd = [SEA_HIL, "emulate", "--bus", "udp_multicast"]
    if lockstep:
        cmd.append("--lockstep")
    if config is not None:
        cmd += ["--config", str(config)]
    if profile is not None:
        cmd = [str(Path(PYTHON).with_name("py-spy")), "record", "--nonblocking", "-r", "997",
               "-f", "raw", "-o", str(profile), "--", *cmd]  # fmt: skip
    proc = subprocess.Popen(["ip", "netns", "exec", ns, *EMULATOR_PREFIX, *cmd],
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert proc.stderr is not None
        line = proc.stderr.readline()  # "... Ctrl-C to stop" once the devices are up
        while line and "Ctrl-C" not in line:
            line = proc.stderr.readline()
        if not line:
            raise RuntimeError(f"the emulator did not start: {proc.wait()}")
        yield proc
    finally:
        target = proc.pid
        if profile is not None:  # py-spy's child is the emulator; stop it, py-spy then writes
            kids = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
            with contextlib.suppress(OSError, ValueError):
                target = int(kids.read_text().split()[0])
        with contextlib.suppress(ProcessLookupError):
            os.kill(target, signal.SIGTERM)
        try:
            proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()


def run_child(
    ns: str | None, params: dict[str, Any], profile: Path | None = None
) -> dict[str, Any]:
    """This script with ``--child`` (in ``ns`` when given); returns the child's JSON result."""
    cmd = [PYTHON, str(Path(__file__).resolve()), "--child", json.dumps(params)]
    if profile is not None:
        cmd = [str(Path(PYTHON).with_name("py-spy")), "record", "--nonblocking", "-r", "997",
               "-f", "raw", "-o", str(profile), "--", *cmd]  # fmt: skip
    if ns is not None:
        cmd = ["ip", "netns", "exec", ns, *cmd]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        raise RuntimeError(f"child {params['kind']} failed ({done.returncode}):\n{done.stderr}")
    last = [line for line in done.stdout.splitlines() if line.startswith("{")][-1]  # not py-spy's
    result: dict[str, Any] = json.loads(last)
    return result


# --- children (run in their own process) -----------------------------------------------------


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


def child_config(p: dict[str, Any]) -> Any:
    from sea_hil.config import load_config, override

    keys = {"scenario.duration_s": p["seconds"], "controller.kind": p.get("kind_ctrl", "l1rrc")}
    if "period_s" in p:
        keys["controller.period_s"] = p["period_s"]
    return override(load_config(None), "bench", **keys)


def polling_gather(node: Any, drive_seen: int, enc_seen: int, deadline_wall_ns: int) -> bool:
    """ControllerNode._gather that polls (recv with timeout 0) instead of blocking in select:
    the vCPU never idles while the loop waits for the TPDOs (an experiment, not the stack)."""
    while True:
        node._idle()
        node._drain()
        if node.drive.feedback.samples > drive_seen and node.encoder.feedback.samples > enc_seen:
            return True
        if node.wall_ns() >= deadline_wall_ns or getattr(node, "_rx_error", None) is not None:
            return False


def child_lockstep(p: dict[str, Any]) -> dict[str, Any]:
    from sea_hil.runtime.bus import open_bus, parse_bus
    from sea_hil.runtime.controller import ControllerNode, RunOptions
    from sea_hil.sim import simulate

    cfg = child_config(p)
    if "cpu" in p:  # local experiment: pin the controller process
        os.sched_setaffinity(0, {p["cpu"]})
    bus = open_bus(parse_bus("udp_multicast"))
    try:
        node = ControllerNode(cfg, bus, RunOptions(lockstep=True))
        if p.get("gather") == "poll":  # local experiment, as in child_realtime
            node._gather = types.MethodType(polling_gather, node)  # type: ignore[method-assign]
        res = node.execute()
    finally:
        bus.shutdown()
    same = repr(res.records) == repr(simulate(cfg).records)
    return {"exit": res.exit_reason, "cycles": len(res.records), "loop_s": res.wall_s,
            "bit_identical": same}  # fmt: skip


def child_realtime(p: dict[str, Any]) -> dict[str, Any]:
    from sea_hil.runtime.bus import open_bus, parse_bus
    from sea_hil.runtime.clock import RealTimeClock
    from sea_hil.runtime.controller import ControllerNode, RunOptions

    cfg = child_config(p)
    period_ns = round(cfg.controller.period_s * 1e9)
    # wait for TPDOs: the stack's default at 1 kHz, the same fraction of other periods
    budget_ns = RunOptions().feedback_budget_ns * period_ns // 1_000_000
    pauses = GcPauses()
    gc.callbacks.append(pauses)
    bus = open_bus(parse_bus("udp_multicast"))
    try:
        node = ControllerNode(cfg, bus, RunOptions(lockstep=False, feedback_budget_ns=budget_ns))
        # per cycle, how late its work ended (µs after its deadline): wake-up error + SYNC to
        # feedback (the whole budget when the feedback did not come) + compute and RPDO
        late: list[float] = []
        add = node.result.timing.add

        def add_and_keep(error_us: float, compute_us: float, latency_us: float | None,
                         missed: bool) -> None:  # fmt: skip
            late.append(error_us + (budget_ns * 1e-3 if latency_us is None else latency_us)
                        + compute_us)  # fmt: skip
            add(error_us, compute_us, latency_us, missed)

        node.result.timing.add = add_and_keep  # type: ignore[method-assign,assignment]
        if "spin_ns" in p and isinstance(node.clock, RealTimeClock):  # local experiment
            node.clock.spin_ns = p["spin_ns"]
        if p.get("gather") == "poll":  # local experiment: wait for TPDOs without blocking
            node._gather = types.MethodType(polling_gather, node)  # type: ignore[method-assign]
        if p.get("gc") == "off":  # local experiment: no collector while the loop runs
            run = node.run

            def run_without_gc() -> Any:
                gc.collect()
                gc.freeze()
                gc.disable()
                try:
                    return run()
                finally:
                    gc.enable()

            node.run = run_without_gc  # type: ignore[method-assign]
        cpu0 = time.process_time()
        res = node.execute()
        cpu_s = time.process_time() - cpu0
    finally:
        bus.shutdown()
    t = res.timing
    expected = round(p["seconds"] * 1e9 / period_ns)
    skipped = expected - len(res.records) if res.exit_reason == "completed" else 0
    return {
        "exit": res.exit_reason, "fault": None if res.fault is None else res.fault.reason.value,
        "cycles": len(res.records), "expected": expected,
        "period_error_us": t.period_error_us, "compute_us": stats(t.compute_us),
        "latency_us": stats(t.feedback_latency_us), "late_us": stats(late),
        "missed": sum(x > period_ns * 1e-3 for x in late) + skipped,
        "missed_stack": t.missed_deadlines, "tolerance_us": t.tolerance_us,
        "stale": sum(not r.fresh for r in res.records),
        "scheduler": res.realtime.scheduler if res.realtime else "",
        "affinity": res.realtime.affinity if res.realtime else "",
        "cpu_s": cpu_s, "wall_s": res.wall_s, "gc": pauses.summary(),
    }  # fmt: skip


def child_floor(p: dict[str, Any]) -> dict[str, Any]:
    """The empty loop: the stack's RealTimeClock and scheduling, no work at all."""
    from sea_hil.runtime.clock import RealTimeClock, try_realtime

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


CHILDREN: dict[str, Callable[[dict[str, Any]], dict[str, Any]]] = {
    "lockstep": child_lockstep, "realtime": child_realtime, "floor": child_floor,
    "pingpong": child_pingpong, "pong": child_pong,
}  # fmt: skip


# --- 5.–7. two-process parts -----------------------------------------------------------------


def bench_lockstep_in_process(seconds: float, repeats: int) -> float:
    """Reference for the two-process figure: the same lockstep run in one thread on a python-can
    ``virtual`` bus (``run_in_process``, as ``sea-hil demo`` and the tests); cycles/s."""
    from sea_hil.config import load_config, override
    from sea_hil.runtime.session import run_in_process

    cfg = override(load_config(None), "bench", **{"scenario.duration_s": seconds})
    cps = []
    for i in range(repeats):
        res, _ = run_in_process(cfg, f"bench-{os.getpid()}-{i}")
        cps.append(len(res.records) / res.wall_s)
    return med(cps)


def bench_lockstep(seconds: float, repeats: int, profile_dir: Path | None) -> dict[str, Any]:
    runs = []
    with netns() as ns:
        for i in range(repeats):
            prof = profile_dir is not None and i == repeats - 1
            emu_prof = profile_dir / "lockstep-emulator.txt" if prof and profile_dir else None
            ctl_prof = profile_dir / "lockstep-controller.txt" if prof and profile_dir else None
            with emulator(ns, lockstep=True, profile=emu_prof):
                r = run_child(ns, {"kind": "lockstep", "seconds": seconds}, profile=ctl_prof)
            r["cps"] = r["cycles"] / r["loop_s"]
            r["profiled"] = prof
            runs.append(r)
    plain = [r["cps"] for r in runs if not r["profiled"]] or [r["cps"] for r in runs]
    return {"seconds": seconds, "runs": runs, "cps": med(plain),
            "in_process_cps": bench_lockstep_in_process(seconds, repeats),
            "bit_identical": all(r["bit_identical"] for r in runs),
            "completed": all(r["exit"] == "completed" for r in runs)}  # fmt: skip


def run_floor(seconds: float, period_s: float) -> dict[str, Any]:
    from sea_hil.config import load_config

    tolerance_us = load_config(None).safety.deadline_tolerance_us
    return run_child(None, {"kind": "floor", "seconds": seconds, "period_s": period_s,
                            "tolerance_us": tolerance_us})  # fmt: skip


def realtime_pair(ns: str, period_s: float, seconds: float, tmp: Path,
                  **experiment: Any) -> dict[str, Any]:  # fmt: skip
    """Emulator and controller in real time; ``experiment``: gc="off", spin_ns=... (local
    experiments on the controller process, see child_realtime)."""
    cfg = write_config(tmp, period_s)
    with emulator(ns, lockstep=False, config=cfg):
        return run_child(ns, {"kind": "realtime", "seconds": seconds, "period_s": period_s,
                              **experiment})  # fmt: skip


def summarise_rt(r: dict[str, Any]) -> dict[str, Any]:
    out = {k: v for k, v in r.items() if k != "period_error_us"}
    out["period_error_us"] = stats(r["period_error_us"])
    return out


def bench_realtime(seconds: float, tmp: Path, gc_experiment: bool) -> dict[str, Any]:
    half = seconds / 2
    with netns() as ns:
        before = run_floor(half, 1e-3)
        stack = realtime_pair(ns, 1e-3, seconds, tmp)
        after = run_floor(half, 1e-3)
        nogc = realtime_pair(ns, 1e-3, seconds, tmp, gc="off") if gc_experiment else None
    floor = {
        "period_error_us": stats(before["period_error_us"] + after["period_error_us"]),
        "before": stats(before["period_error_us"]), "after": stats(after["period_error_us"]),
        "missed": before["missed"] + after["missed"],
        "missed_stack": before["missed_stack"] + after["missed_stack"],
        "missed_before": before["missed"], "missed_after": after["missed"],
        "scheduler": before["scheduler"], "affinity": before["affinity"],
    }  # fmt: skip
    return {"seconds": seconds, "floor": floor, "stack": summarise_rt(stack),
            "stack_gc_off": summarise_rt(nogc) if nogc else None}  # fmt: skip


def bench_sweep(rates_hz: list[int], seconds: float, tmp: Path) -> list[dict[str, Any]]:
    rows = []
    with netns() as ns:
        for rate in rates_hz:
            period = 1.0 / rate
            floor = run_floor(seconds, period)
            stack = summarise_rt(realtime_pair(ns, period, seconds, tmp))
            row = {
                "rate_hz": rate,
                "floor_missed": floor["missed"],
                "floor_period_error_us": stats(floor["period_error_us"]),
                "stack": stack,
            }
            row["sustained"] = (stack["exit"] == "completed" and stack["stale"] == 0
                                and stack["missed"] <= floor["missed"])  # fmt: skip
            rows.append(row)
            log(
                f"  {rate} Hz: stack missed {stack['missed']} (stale {stack['stale']}, "
                f"{stack['exit']}), floor missed {floor['missed']}"
            )
    return rows


# --- profiles --------------------------------------------------------------------------------


def top_functions(raw: Path, root: str, n: int = 10) -> dict[str, Any]:
    """Where the samples under the frames matching ``root`` are, from py-spy raw output.

    ``self``: the innermost line (file:line, so that a wait in ``select`` shows as such);
    ``inclusive``: functions, with everything they call. Percentages of those samples.
    """
    self_t: collections.Counter[str] = collections.Counter()
    incl: collections.Counter[str] = collections.Counter()
    total = 0
    for line in raw.read_text(encoding="utf-8").splitlines():
        stack, _, count = line.rpartition(" ")
        frames = stack.split(";")
        start = next((i for i, f in enumerate(frames) if root in f), None)
        if start is None or not count.isdigit():
            continue
        c = int(count)
        total += c
        short = [re.sub(r" \((?:.*/)?([^/]+/[^/]+?:\d+)\)$", r" (\1)", f) for f in frames[start:]]
        self_t[short[-1]] += c
        for name in {re.sub(r":\d+\)$", ")", f) for f in short}:
            incl[name] += c
    pct = [(f, 100 * c / max(total, 1)) for f, c in self_t.most_common(n)]
    inc = [(f, 100 * c / max(total, 1)) for f, c in incl.most_common(n + 1)[1:]]  # not root
    return {"samples": total, "self": pct, "inclusive": inc}


def profile_sim(out: Path, seconds: float) -> Path:
    code = (
        "from sea_hil.config import load_config, override; from sea_hil.sim import simulate; "
        f"simulate(override(load_config(None), 'p', **{{'scenario.duration_s': {seconds}}}))"
    )
    cmd = [str(Path(PYTHON).with_name("py-spy")), "record", "-r", "997", "-f", "raw", "-o",
           str(out), "--", PYTHON, "-c", code]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True)
    return out


# --- machine ---------------------------------------------------------------------------------


BOOT_FLAG = re.compile(r"(nested_pvm|haltpoll|cpuidle|idle|isolcpus|nohz|sched_|mitigations)")


def machine() -> dict[str, str]:
    cpu = "unknown"
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break

    def read(path: str) -> str:
        try:
            return Path(path).read_text().strip()
        except OSError:
            return "n/a"

    versions = {}
    for mod in ("numpy", "scipy", "can", "canopen", "msgpack", "mcap"):
        with contextlib.suppress(Exception):
            versions[mod] = __import__(mod).__version__
    return {
        "cpu": cpu, "cores": str(os.cpu_count()), "kernel": platform.release(),
        "python": platform.python_version(),
        "packages": ", ".join(f"{k} {v}" for k, v in versions.items()),
        "cpuidle": read("/sys/devices/system/cpu/cpuidle/current_driver"),
        "clocksource": read("/sys/devices/system/clocksource/clocksource0/current_clocksource"),
        "load": read("/proc/loadavg"),
        "boot_flags": " ".join(f for f in read("/proc/cmdline").split() if BOOT_FLAG.match(f)),
        "rt_runtime_us": read("/proc/sys/kernel/sched_rt_runtime_us"),
        "git": subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"],
                              capture_output=True, text=True).stdout.strip(),
    }  # fmt: skip


# --- BENCHMARKS.md ---------------------------------------------------------------------------


def yes(ok: bool) -> str:
    return "**met**" if ok else "**missed**"


def report(r: dict[str, Any], command: str) -> str:
    m, c, s, lk, rt = r["machine"], r["controller"], r["sim"], r["lockstep"], r["realtime"]
    floor, stack = rt["floor"], rt["stack"]
    fe, se = floor["period_error_us"], stack["period_error_us"]
    added = se["p99"] - fe["p99"]
    sweep = r["sweep"]
    sustained = [row["rate_hz"] for row in sweep if row["sustained"]]
    best = 0
    for row in sweep:  # the highest rate up to which every rate held
        if not row["sustained"]:
            break
        best = row["rate_hz"]
    rates = f"{sweep[0]['rate_hz']}–{sweep[-1]['rate_hz']} Hz" if sweep else "no rate"
    best_text = f"{best} Hz" if best else f"none ({rates} all miss more)"
    l1s = c["L1-RRC + safety"]
    lines = [
        "# sea-hil benchmarks",
        "",
        f"Measured {r['date']} on commit `{m['git']}` by `{command}` "
        f"({r['elapsed_s'] / 60:.1f} min for the whole run). Regenerate with "
        "`sudo .venv/bin/python tools/bench.py --profile` (root: network namespaces, "
        "SCHED_FIFO; without `--profile` if py-spy is not installed).",
        "",
        "## Figures and targets",
        "",
        "| figure | measured | target | |",
        "|---|---|---|---|",
        f"| L1-RRC + safety step, p99 (median) | {fmt(l1s['p99'])} µs ({fmt(l1s['p50'])} µs) "
        f"| p99 ≤ 30 µs | {yes(l1s['p99'] <= 30)} |",
        f"| offline simulator, real-time factor (L1-RRC / RRC) | {fmt(s['l1rrc']['rtf'], 0)}× / "
        f"{fmt(s['rrc']['rtf'], 0)}× | ≥ 100× | {yes(s['l1rrc']['rtf'] >= 100)} |",
        f"| lockstep over CAN, two processes | {fmt(lk['cps'], 0)} cycles/s = "
        f"{fmt(lk['cps'] / 1000, 1)}× real time | ≥ 10× | {yes(lk['cps'] >= 10_000)} |",
        f"| real time 1 kHz, {rt['seconds']:g} s: period error p99, stack − empty loop | "
        f"{fmt(se['p99'])} − {fmt(fe['p99'])} = {fmt(added)} µs | ≤ 20 µs | {yes(added <= 20)} |",
        f"| real time 1 kHz: missed deadlines, stack / empty loop | {stack['missed']} / "
        f"{floor['missed']} | stack ≤ empty loop | {yes(stack['missed'] <= floor['missed'])} |",
        f"| highest loop rate without missed deadlines (beyond the empty loop's) | "
        f"{best_text} | ≥ 2000 Hz | {yes(best >= 2000)} |",
        f"| PDO encode + decode per cycle: canopen / ours | {fmt(r['pdo']['canopen_us'])} / "
        f"{fmt(r['pdo']['ours_us'])} µs = {fmt(r['pdo']['ratio'])}× | (a ratio) | |",
        f"| recorder: 7 puts per cycle, median (p99) | {fmt(r['recorder']['put_us']['p50'])} "
        f"({fmt(r['recorder']['put_us']['p99'])}) µs | (a cost) | |",
        "",
        "## Controller step time (µs)",
        "",
        f"{r['params']['controller_cycles']} recorded observations, {r['params']['repeats']} "
        "repeats, variants interleaved; figures are the median over the repeats (p99 range "
        'in brackets). "+ safety" is `Controller.step` then `Guard.apply` (watchdog, limiter).',
        "",
        "| variant | median | p99 |",
        "|---|---|---|",
    ]
    for name, v in c.items():
        lo, hi = v["p99_range"]
        lines.append(f"| {name} | {fmt(v['p50'])} | {fmt(v['p99'])} [{fmt(lo)}–{fmt(hi)}] |")
    lines += [
        "",
        f"## Offline simulator ({s['duration_s']:g} s scenario, median of "
        f"{r['params']['repeats']})",
        "",
        "| controller | real-time factor | µs per cycle | of which plant (RK4, 10 substeps) "
        "| control cycle (controller + guard + record) |",
        "|---|---|---|---|---|",
    ]
    for kind in ("rrc", "l1rrc"):
        k = s[kind]
        lines.append(
            f"| {kind} | {fmt(k['rtf'], 1)}× | {fmt(k['cycle_total_us'])} | "
            f"{fmt(k['plant_us'])} | {fmt(k['control_cycle_us'])} |"
        )
    me = r["machine_effects"]
    lines += [
        "",
        "## What this machine does to a 1 kHz Python loop",
        "",
        "| effect | measured |",
        "|---|---|",
        f"| `ControlCycle.step` (L1-RRC + safety + record), back to back | "
        f"{fmt(me['hot'])} µs median |",
        f"| the same, paced at 1 kHz by `RealTimeClock` (sleep, spin the last 150 µs) | "
        f"{fmt(me['paced'])} µs median |",
        f"| the same, paced by spinning through the whole period | "
        f"{fmt(me['paced_spinning'])} µs median |",
        f"| UDP round trip to a process on the same vCPU (no work) | {fmt(me['same_cpu'])} µs "
        f"median, p99 {fmt(me['same_cpu_p99'])} µs |",
        f"| UDP round trip to a process on the other vCPU (no work) | "
        f"{fmt(me.get('cross_cpu', math.nan))} µs median, p99 "
        f"{fmt(me.get('cross_cpu_p99', math.nan))} µs |",
        "",
        "## Lockstep over CAN, two processes",
        "",
        "`sea-hil emulate --lockstep` and the controller (`ControllerNode.execute`, lockstep) on "
        "python-can `udp_multicast` inside a private network namespace (only `lo`). Loop time "
        "only (bring-up and bring-down excluded).",
        "",
        "| run | cycles | loop s | cycles/s | bit-identical to `sim` |",
        "|---|---|---|---|---|",
    ]
    for i, run in enumerate(lk["runs"], 1):
        note = " (under py-spy)" if run["profiled"] else ""
        lines.append(
            f"| {i}{note} | {run['cycles']} | {fmt(run['loop_s'], 3)} | "
            f"{fmt(run['cps'], 0)} | {'yes' if run['bit_identical'] else 'NO'} |"
        )
    lines += [
        "",
        f"Reference, no second process: the same lockstep run in one thread on a python-can "
        f"`virtual` bus (`run_in_process`, as `sea-hil demo`): "
        f"{fmt(lk['in_process_cps'], 0)} cycles/s (median of {len(lk['runs']) - 1 or 1}).",
    ]
    lines += [
        "",
        f"## Real time, 1 kHz, {rt['seconds']:g} s, two processes",
        "",
        "The empty loop is `RealTimeClock.wait_cycle` and nothing else, with the same "
        f"scheduling ({floor['scheduler']}, {floor['affinity']}), "
        f"{rt['seconds'] / 2:g} s right before and {rt['seconds'] / 2:g} s right after the "
        "stack's run. Period error = wake-up lateness at each deadline (µs).",
        "",
        "| loop | p50 | p99 | max | missed deadlines | notes |",
        "|---|---|---|---|---|---|",
        f"| empty loop (before + after) | {fmt(fe['p50'])} | {fmt(fe['p99'])} | "
        f"{fmt(fe['max'], 0)} | {floor['missed']} | before p99 {fmt(floor['before']['p99'])}, "
        f"after p99 {fmt(floor['after']['p99'])}; missed at 10 ms tolerance "
        f"{floor['missed_stack']} |",
    ]
    for label, st in (("stack (L1-RRC)", stack), ("stack, GC off in the loop (experiment)",
                                                 rt.get("stack_gc_off"))):  # fmt: skip
        if not st:
            continue
        e = st["period_error_us"]
        g2 = st["gc"]["gen2"]
        lines.append(
            f"| {label} | {fmt(e['p50'])} | {fmt(e['p99'])} | {fmt(e['max'], 0)} | "
            f"{st['missed']} | {st['exit']}, {st['cycles']}/{st['expected']} cycles, stale "
            f"{st['stale']}, missed at the stack's {st['tolerance_us']:g} µs tolerance "
            f"{st['missed_stack']}; late p50/p99 {fmt(st['late_us']['p50'], 0)}/"
            f"{fmt(st['late_us']['p99'], 0)} µs; "
            f"compute p50/p99 {fmt(st['compute_us']['p50'])}/"
            f"{fmt(st['compute_us']['p99'])} µs, feedback latency p50/p99 "
            f"{fmt(st['latency_us']['p50'])}/{fmt(st['latency_us']['p99'])} µs; "
            f"full GCs {g2['count']} (longest {fmt(g2['max_us'] / 1000)} ms); "
            f"CPU {fmt(100 * st['cpu_s'] / max(st['wall_s'], 1e-9), 0)} % of the loop time; "
            f"{st['scheduler']}, {st['affinity']} |"
        )
    lines += [
        "",
        f"## Loop-rate sweep ({r['params']['sweep_seconds']:g} s per rate)",
        "",
        "Per rate, the empty loop and then the stack (emulator configured at the same "
        "`controller.period_s`; feedback budget scaled with the period). Sustained: completed, "
        "no stale "
        "cycle, and no more missed deadlines than the empty loop at that rate.",
        "",
        "| rate | stack p50 / p99 / max period error (µs) | stack missed (% of cycles) | stale | "
        "empty loop p99 (µs) | empty loop missed | compute + latency p50 / p99 (µs) | exit | "
        "sustained |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in sweep:
        st = row["stack"]
        e = st["period_error_us"]
        lines.append(
            f"| {row['rate_hz']} Hz | {fmt(e['p50'])} / {fmt(e['p99'])} / {fmt(e['max'], 0)} | "
            f"{st['missed']} ({fmt(100 * st['missed'] / max(st['expected'], 1))} %) | "
            f"{st['stale']} | {fmt(row['floor_period_error_us']['p99'])} | "
            f"{row['floor_missed']} | {fmt(st['compute_us']['p50'], 0)} + "
            f"{fmt(st['latency_us']['p50'], 0)} / {fmt(st['compute_us']['p99'], 0)} + "
            f"{fmt(st['latency_us']['p99'], 0)} | {st['exit']}"
            f"{' (' + st['fault'] + ')' if st['fault'] else ''} | "
            f"{'yes' if row['sustained'] else 'no'} |"
        )
    pdo, rec = r["pdo"], r["recorder"]
    lines += [
        "",
        f"Rates sustained: {', '.join(map(str, sustained)) or 'none'}.",
        "",
        "## PDO path per cycle",
        "",
        "Host side of one cycle: encode RPDO1 (controlword, torque), decode drive TPDO1 and "
        "TPDO2 and encoder TPDO1 and read the six values. Ours: `DriveHost.make_rpdo`, "
        "`HostNode.receive` (each frame to both hosts, as the loop does), `.feedback`. "
        "canopen: `RemoteNode` PDO maps read from the same EDS files, `.raw` writes and "
        "`transmit()`, `network.notify` and `.raw` reads. Both send to a null bus.",
        "",
        f"| path | µs per cycle |\n|---|---|\n| ours | {fmt(pdo['ours_us'], 2)} |\n"
        f"| canopen | {fmt(pdo['canopen_us'], 2)} |\n| ratio | {fmt(pdo['ratio'])}× |",
        "",
        "## Recorder",
        "",
        f"{rec['cycles']} paced 1 kHz cycles, {rec['records_per_cycle']} records per cycle "
        "(a CycleRecord on /sea/state, a TimingRecord, 5 CAN frames); µs per cycle.",
        "",
        "| | median | p99 | max |",
        "|---|---|---|---|",
    ]
    for label, key in (("put, NullRecorder", "put_null_us"), ("put, Recorder", "put_us"),
                       ("cycle busy, NullRecorder", "busy_null_us"),
                       ("cycle busy, Recorder", "busy_us")):  # fmt: skip
        v = rec[key]
        lines.append(f"| {label} | {fmt(v['p50'])} | {fmt(v['p99'])} | {fmt(v['max'])} |")
    lines += [
        "",
        f"Written {rec['written']} records, dropped {rec['dropped']}, "
        f"{rec['bytes_per_record']:.0f} B per record in the file.",
        "",
    ]
    if r.get("profiles"):
        lines += [
            "## Profiles (py-spy)",
            "",
            "Sampled at 997 Hz with `py-spy record --nonblocking` (a wait in `select` is "
            "sampled too: it shows as the `select` line of python-can's udp_multicast `recv`).",
            "",
        ]
        for title, prof in r["profiles"].items():
            lines += [f"{title} ({prof['samples']} samples):", "",
                      "| self % | innermost line | incl. % | function (and callees) |",
                      "|---|---|---|---|"]  # fmt: skip
            for (leaf, a), (fn, b) in itertools.zip_longest(
                prof["self"], prof["inclusive"], fillvalue=("", math.nan)
            ):
                lines.append(f"| {fmt(a)} | `{leaf}` | {fmt(b)} | `{fn}` |")
            lines.append("")
    lines += [
        "## Machine",
        "",
        f"- CPU: {m['cpu']}, {m['cores']} cores; kernel {m['kernel']}; cpuidle "
        f"{m['cpuidle']}; clocksource {m['clocksource']}",
        f"- kernel command line (scheduling, idle, virtualisation): `{m.get('boot_flags', '?')}`;"
        f" `kernel.sched_rt_runtime_us` = {m.get('rt_runtime_us', '?')}",
        f"- Python {m['python']}; {m['packages']}",
        f"- load average at the start: {m['load']}; at the end: {r['load_end']} "
        "(the machine is shared: figures are medians, side by side)",
        "",
    ]
    return "\n".join(lines)


def write_report(path: Path, text: str) -> None:
    kept = ""
    if path.exists():
        old = path.read_text(encoding="utf-8")
        if ANALYSIS_MARK in old:
            kept = old[old.index(ANALYSIS_MARK) :]
    path.write_text(text + ("\n" + kept if kept else ""), encoding="utf-8")


# --- main ------------------------------------------------------------------------------------


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short runs (smoke check)")
    ap.add_argument("--rt-seconds", type=float, help="real-time run length (default 60)")
    ap.add_argument("--rates", help="sweep rates in Hz, comma-separated (default "
                    "1000,1500,2000,2500,3000)")  # fmt: skip
    ap.add_argument("--profile", action="store_true", help="py-spy profiles (sim, lockstep)")
    ap.add_argument(
        "--gc-experiment",
        action="store_true",
        help="also run the 1 kHz stack with the collector off in the loop",
    )
    ap.add_argument(
        "--emulator-prefix",
        default="",
        metavar="CMD",
        help="run the emulator under CMD (experiments), e.g. 'chrt -f 40'",
    )
    ap.add_argument("--out", type=Path, default=ROOT / "BENCHMARKS.md")
    ap.add_argument("--json", type=Path, help="also write the raw figures as JSON")
    ap.add_argument("--from-json", type=Path, help="only rewrite --out from a --json of a run")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        p = json.loads(args.child)
        print(json.dumps(CHILDREN[p["kind"]](p)))
        return 0
    if args.from_json:
        saved = json.loads(args.from_json.read_text(encoding="utf-8"))
        write_report(args.out, report(saved, saved.get("command", "tools/bench.py")))
        log(f"wrote {args.out} from {args.from_json}")
        return 0
    if os.geteuid() != 0 or shutil.which("ip") is None:
        log("bench: needs root and iproute2 (network namespaces for udp_multicast)")
        return 2
    if args.profile and not Path(PYTHON).with_name("py-spy").exists():
        log("bench: --profile needs py-spy in the venv (.venv/bin/pip install py-spy)")
        return 2
    EMULATOR_PREFIX[:] = args.emulator_prefix.split()
    q = args.quick
    params: dict[str, Any] = {
        "controller_cycles": 2000 if q else 5000, "repeats": 3,
        "sim_seconds": 1.0 if q else 3.0, "pdo_cycles": 5000 if q else 20000,
        "recorder_seconds": 2.0 if q else 5.0, "lockstep_seconds": 1.0 if q else 3.0,
        "rt_seconds": args.rt_seconds or (6.0 if q else 60.0),
        "sweep_seconds": 2.0 if q else 4.0,
        "rates": [int(x) for x in (args.rates or "1000,1500,2000,2500,3000").split(",")],
    }  # fmt: skip
    t_start = time.perf_counter()
    r: dict[str, Any] = {"date": time.strftime("%Y-%m-%d %H:%M %Z"), "machine": machine(),
                         "params": params}  # fmt: skip
    prof_dir = Path(tempfile.mkdtemp(prefix="sea-hil-bench-")) if args.profile else None
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        log("1/7 controller step")
        r["controller"] = bench_controller(params["controller_cycles"], params["repeats"])
        log("2/7 offline simulator")
        r["sim"] = bench_sim(params["sim_seconds"], params["repeats"])
        log("3/7 PDO codecs")
        r["pdo"] = bench_pdo(params["pdo_cycles"], params["repeats"])
        log("4/7 recorder")
        r["recorder"] = bench_recorder(params["recorder_seconds"])
        log("   machine effects (hot vs paced cycle, wake-up across vCPUs)")
        r["machine_effects"] = {**bench_hot_vs_paced(1000 if q else 3000),
                                **bench_wakeup(1000 if q else 3000)}  # fmt: skip
        log("5/7 lockstep, two processes")
        r["lockstep"] = bench_lockstep(params["lockstep_seconds"], 3 + bool(prof_dir), prof_dir)
        log(f"6/7 real time 1 kHz, {params['rt_seconds']:g} s (+ empty loop)")
        r["realtime"] = bench_realtime(params["rt_seconds"], tmp, args.gc_experiment)
        log("7/7 loop-rate sweep")
        r["sweep"] = bench_sweep(params["rates"], params["sweep_seconds"], tmp)
    if prof_dir is not None:
        sim_raw = profile_sim(prof_dir / "sim.txt", 10.0)
        r["profiles"] = {
            "offline simulator (L1-RRC), under `simulate`": top_functions(sim_raw, "simulate"),
            "lockstep controller process, under `ControllerNode.run`": top_functions(
                prof_dir / "lockstep-controller.txt", "ControllerNode.run"),
            "lockstep emulator process, under `EmulatorNode.serve`": top_functions(
                prof_dir / "lockstep-emulator.txt", "EmulatorNode.serve"),
        }  # fmt: skip
        log(f"profiles (py-spy raw) in {prof_dir}")
    r["elapsed_s"] = time.perf_counter() - t_start
    r["load_end"] = Path("/proc/loadavg").read_text().strip()
    command = "tools/bench.py" + "".join(f" {a}" for a in sys.argv[1:])
    r["command"] = command
    write_report(args.out, report(r, command))
    if args.json:
        args.json.write_text(json.dumps(r, indent=1, default=str), encoding="utf-8")
    log(f"wrote {args.out} ({r['elapsed_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
