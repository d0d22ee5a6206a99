"""Cost of the MCAP recorder on the control loop's thread, at 1 kHz.

Runs the same 1 kHz loop twice, side by side: with a ``NullRecorder`` (baseline) and with a
``Recorder`` writing a temporary file. Each cycle sleeps to its deadline, does a little
controller-like arithmetic, builds its payloads (1 state, 1 timing, 5 CAN frames) and puts
them. Reported per cycle, in µs:

- put: time spent in the 7 ``put`` calls (the recorder's direct cost on the loop),
- busy: the whole cycle's work (compute + payloads + puts; GIL sharing with the writer
  thread shows up here),
- wake: how late the loop woke after its deadline.

Usage: ``.venv/bin/python tools/bench_recorder.py [--seconds 5] [--keep FILE]``
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import tempfile
import time
from pathlib import Path
from typing import Any

from sea_hil.record import (
    STATE_FIELDS,
    TIMING_FIELDS,
    CanFrame,
    NullRecorder,
    Recorder,
    RecordSink,
    add_sea_channels,
)

PERIOD_NS = 1_000_000

State = dataclasses.make_dataclass(
    "State", [(f.name, Any) for f in STATE_FIELDS], frozen=True, slots=True
)
Timing = dataclasses.make_dataclass(
    "Timing", [(f.name, Any) for f in TIMING_FIELDS], frozen=True, slots=True
)


def run_loop(recorder: RecordSink, cycles: int) -> dict[str, list[float]]:
    """Run ``cycles`` paced cycles; returns per-cycle put/busy/wake times in µs."""
    channels = add_sea_channels(recorder)
    put = recorder.put
    samples: dict[str, list[float]] = {"put": [], "busy": [], "wake": []}
    x = [0.0, 0.0, 0.0, 0.0]
    clock = time.perf_counter_ns
    start = clock() + PERIOD_NS
    for k in range(cycles):
        deadline = start + k * PERIOD_NS
        delay = deadline - clock()
        if delay > 0:
            time.sleep(delay * 1e-9)
        woke = clock()
        # controller-like work: a 4-state mat-vec update and a few scalars
        q = math.sin(k * 1e-3)
        x = [0.99 * x[0] + 0.01 * x[1], x[1] + 1e-3 * x[2], x[2] + 1e-3 * x[3], q - x[0]]
        t_ns = k * PERIOD_NS
        state = State(
            t_s=t_ns * 1e-9, cycle=k, q_rad=q, dq_rad_s=x[1], theta_rad=q + 0.01,
            dtheta_rad_s=x[1], q_d_rad=1.0, current_cmd_permille=120.0,
            current_meas_permille=118.0, current_limit_permille=1000.0, spring_torque_nm=0.5,
            sigma1=0.1, sigma2=(0.1, 0.2, 0.3), x_hat=tuple(x), u1=-0.4, u2=0.05,
            limiter_clamped=False, limiter_slew_limited=False, limiter_derate=1.0,
            safety_status="OK", fault_reason=None, t_ns=t_ns, fresh=True,
            torque_request_nm=11.3, torque_cmd_nm=11.3,
        )  # fmt: skip
        timing = Timing(
            period_error_us=(woke - deadline) * 1e-3,
            compute_us=30.0,
            feedback_latency_us=300.0,
            overrun=False,
        )
        frames = (
            CanFrame(t_ns, 0x080, False, 0, b"", False),
            CanFrame(t_ns, 0x201, False, 4, b"\x0f\x00\x78\x00", False),
            CanFrame(t_ns, 0x181, False, 8, b"\x27\x06\x76\x00\x10\x27\x00\x00", True),
            CanFrame(t_ns, 0x281, False, 4, b"\x00\x00\x00\x00", True),
            CanFrame(t_ns, 0x182, False, 8, b"\x10\x27\x00\x00\x00\x00\x00\x00", True),
        )
        before = clock()
        put(channels.state, t_ns, state)
        put(channels.timing, t_ns, timing)
        for frame in frames:
            put(channels.frames, t_ns, frame)
        done = clock()
        samples["put"].append((done - before) * 1e-3)
        samples["busy"].append((done - woke) * 1e-3)
        samples["wake"].append((woke - deadline) * 1e-3)
    return samples


def percentile(values: list[float], p: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(p / 100 * (len(ordered) - 1)))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="per variant (default 5)")
    parser.add_argument("--keep", type=Path, help="keep the recorded MCAP file here")
    args = parser.parse_args()
    cycles = int(args.seconds * 1e9 / PERIOD_NS)

    run_loop(NullRecorder(), 200)  # warm up
    baseline = run_loop(NullRecorder(), cycles)
    with tempfile.TemporaryDirectory() as tmp:
        path = args.keep or Path(tmp) / "bench.mcap"
        with Recorder(path, overwrite=True) as recorder:
            recording = run_loop(recorder, cycles)
        stats = recorder.stats
        size = os.path.getsize(path)

    print(f"{cycles} cycles at 1 kHz per variant, 7 records per cycle; times in µs per cycle")
    columns = f"{'median':>9}{'p99':>9}{'max':>9}"
    print(f"{'':8}{'no-op recorder':^27}   {'recording':^27}")
    print(f"{'':8}{columns}   {columns}")
    for key in ("put", "busy", "wake"):
        row = [f(s[key]) for s in (baseline, recording) for f in (
            lambda v: percentile(v, 50), lambda v: percentile(v, 99), max)]  # fmt: skip
        print(f"{key:8}{row[0]:9.1f}{row[1]:9.1f}{row[2]:9.1f}   "
              f"{row[3]:9.1f}{row[4]:9.1f}{row[5]:9.1f}")  # fmt: skip
    print(
        f"recorded: written {stats.written}, dropped {stats.dropped}, failed {stats.failed}; "
        f"file {size / 1e6:.2f} MB ({size / stats.written:.0f} B/record)"
    )


if __name__ == "__main__":
    main()
