"""Payload factories for the record tests, and a child process that records at ~1 kHz.

``python record_child.py PATH kill``: record until killed (the test sends SIGKILL).
``python record_child.py PATH sigint``: record until SIGINT, then close the file and print
the recorder's stats as JSON on stdout (what the runtime does on Ctrl-C).
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import signal
import sys
import time
from typing import Any

from mcap.records import Chunk
from mcap.stream_reader import StreamReader

from sea_hil.record import CanFrame, Recorder, add_sea_channels
from sea_hil.record.schemas import STATE_FIELDS, TIMING_FIELDS

State = dataclasses.make_dataclass(
    "State", [(f.name, Any) for f in STATE_FIELDS], frozen=True, slots=True
)
Timing = dataclasses.make_dataclass(
    "Timing", [(f.name, Any) for f in TIMING_FIELDS], frozen=True, slots=True
)
PERIOD_NS = 1_000_000


def make_state(k: int) -> Any:
    """A plausible cycle record for cycle k (sample time k ms)."""
    t = k * 1e-3
    return State(
        t_s=t,
        cycle=k,
        q_rad=math.sin(t),
        dq_rad_s=math.cos(t),
        theta_rad=math.sin(t) + 0.01,
        dtheta_rad_s=math.cos(t),
        q_d_rad=1.0,
        current_cmd_permille=120.0 + k % 7,
        current_meas_permille=118,
        current_limit_permille=1000.0,
        spring_torque_nm=0.5,
        sigma1=math.nan if k % 50 == 0 else 0.1,
        sigma2=(0.1, 0.2, math.inf if k % 77 == 0 else 0.3),
        x_hat=(0.0, 1.0, 2.0, 3.0),
        u1=-0.4,
        u2=0.05,
        limiter_clamped=k % 10 == 0,
        limiter_slew_limited=False,
        limiter_derate=1.0,
        safety_status="OK" if k % 500 else "TRIPPED",
        fault_reason=None if k % 500 else "wall contact",
        t_ns=k * PERIOD_NS,
        fresh=k % 100 != 99,
        torque_request_nm=11.5 + k % 7,
        torque_cmd_nm=11.28 + k % 7,
        phase="scenario",
        reference_clamped=False,
        collision_state="free",
        contact_torque_estimate_nm=0.25,
        payload_kg_estimate=1.5,
    )


def make_timing(k: int) -> Any:
    return Timing(
        period_error_us=float(k % 13) - 6.0,
        compute_us=85.0,
        feedback_latency_us=310.0,
        overrun=k % 1000 == 999,
    )


def make_frames(k: int) -> tuple[CanFrame, ...]:
    t = k * PERIOD_NS
    return (
        CanFrame(t, 0x080, False, 0, b"", False),
        CanFrame(t + 20_000, 0x201, False, 4, bytes([0x0F, 0, k & 0xFF, 0]), False),
        CanFrame(t + 150_000, 0x181, False, 8, k.to_bytes(8, "little"), True),
        CanFrame(t + 160_000, 0x281, False, 4, bytes(4), True),
        CanFrame(t + 170_000, 0x182, False, 8, bytes(range(8)), True),
    )


def complete_chunks(data: bytes) -> int:
    """Chunk records mcap's StreamReader can read from a (possibly cut) file image."""
    count = 0
    try:
        for record in StreamReader(io.BytesIO(data), emit_chunks=True).records:
            count += isinstance(record, Chunk)
    except Exception:
        pass
    return count


def main(path: str, mode: str) -> None:
    stop = False

    def on_sigint(signum: int, frame: object) -> None:
        nonlocal stop
        stop = True

    signal.signal(signal.SIGINT, on_sigint)
    recorder = Recorder(
        path,
        metadata={"sea_hil.run": {"command_line": " ".join(sys.argv)}},
        attachments=[("config.yaml", "application/yaml", b"period_s: 0.001\n")],
    )
    channels = add_sea_channels(recorder)
    start = time.monotonic_ns()
    k = 0
    while not stop:
        t_ns = k * PERIOD_NS
        recorder.put(channels.state, t_ns, make_state(k))
        recorder.put(channels.timing, t_ns, make_timing(k))
        for frame in make_frames(k):
            recorder.put(channels.frames, t_ns, frame)
        k += 1
        delay_ns = start + k * PERIOD_NS - time.monotonic_ns()
        if delay_ns > 0:
            time.sleep(delay_ns * 1e-9)
    recorder.close()
    stats = recorder.stats
    print(json.dumps({"cycles": k, "written": stats.written, "dropped": stats.dropped}))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
