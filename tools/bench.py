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

The parts live in ``tools/bench/``: ``cycle`` (1, 2, hot vs paced), ``pdo`` (3), ``recorder``
(4), ``twoproc`` (5–7 and the wake-up cost, in a network namespace from ``netns``),
``children`` (what runs in a child process), ``profiles``, ``machine``, ``report``.

Peak memory of long runs is measured apart: ``python -m tools.bench.memory``.

Not part of the tests. The hand-written analysis at the end of BENCHMARKS.md (from the line
``<!-- analysis -->``) is kept when the file is rewritten.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tools.bench.children import CHILDREN  # noqa: E402  (the parts import sea_hil)
from tools.bench.common import EMULATOR_PREFIX, PYTHON, log  # noqa: E402
from tools.bench.cycle import bench_controller, bench_hot_vs_paced, bench_sim  # noqa: E402
from tools.bench.machine import machine  # noqa: E402
from tools.bench.pdo import bench_pdo  # noqa: E402
from tools.bench.profiles import profile_sim, top_functions  # noqa: E402
from tools.bench.recorder import bench_recorder  # noqa: E402
from tools.bench.report import report, write_report  # noqa: E402
from tools.bench.twoproc import (  # noqa: E402
    bench_lockstep,
    bench_realtime,
    bench_sweep,
    bench_wakeup,
)


def parse_args() -> argparse.Namespace:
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
    return ap.parse_args()


def run_params(args: argparse.Namespace) -> dict[str, Any]:
    q = args.quick
    return {
        "controller_cycles": 2000 if q else 5000, "repeats": 3,
        "sim_seconds": 1.0 if q else 3.0, "pdo_cycles": 5000 if q else 20000,
        "recorder_seconds": 2.0 if q else 5.0, "lockstep_seconds": 1.0 if q else 3.0,
        "rt_seconds": args.rt_seconds or (6.0 if q else 60.0),
        "sweep_seconds": 2.0 if q else 4.0,
        "rates": [int(x) for x in (args.rates or "1000,1500,2000,2500,3000").split(",")],
    }  # fmt: skip


def measure(r: dict[str, Any], args: argparse.Namespace, prof_dir: Path | None) -> None:
    """Every part, in the order of the module docstring, into ``r``."""
    params, q = r["params"], args.quick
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
            "lockstep emulator process, under `PlantEmulator.serve`": top_functions(
                prof_dir / "lockstep-emulator.txt", "PlantEmulator.serve"),
        }  # fmt: skip
        log(f"profiles (py-spy raw) in {prof_dir}")


def main() -> int:
    args = parse_args()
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
    t_start = time.perf_counter()
    r: dict[str, Any] = {"date": time.strftime("%Y-%m-%d %H:%M %Z"), "machine": machine(),
                         "params": run_params(args)}  # fmt: skip
    prof_dir = Path(tempfile.mkdtemp(prefix="sea-hil-bench-")) if args.profile else None
    measure(r, args, prof_dir)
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
