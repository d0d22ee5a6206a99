"""Figure 4: the MCAP recorder's cost per cycle on a paced 1 kHz loop."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

from sea_hil.config import load_config, override
from sea_hil.record import CanFrame, NullRecorder, Recorder, RecordSink, add_sea_channels
from sea_hil.record.cyclelog import TimingRecord
from tools.bench.common import stats
from tools.bench.cycle import records_of


def bench_recorder(seconds: float) -> dict[str, Any]:
    """Paced 1 kHz loop, 7 records per cycle (state, timing, 5 CAN frames), with a NullRecorder
    and with a Recorder writing a temporary MCAP file; cost of the puts and of the whole cycle."""

    period_ns = 1_000_000
    cycles = int(seconds * 1000)
    trace = records_of(override(load_config(None), "bench", **{"scenario.duration_s": 3.0}))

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
