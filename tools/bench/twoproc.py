"""Figures 5–7 and the wake-up cost: two processes (emulator and controller) in a network
namespace."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from sea_hil.config import load_config, override
from sea_hil.runtime.session import run_in_process
from tools.bench.common import EMULATOR_PREFIX, PYTHON, SEA_HIL, log, med, run_child, stats
from tools.bench.netns import netns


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


def bench_lockstep_in_process(seconds: float, repeats: int) -> float:
    """Reference for the two-process figure: the same lockstep run in one thread on a python-can
    ``virtual`` bus (``run_in_process``, as ``sea-hil demo`` and the tests); cycles/s."""

    cfg = override(load_config(None), "bench", **{"scenario.duration_s": seconds})
    cps = []
    for i in range(repeats):
        res, _ = run_in_process(cfg, f"bench-{os.getpid()}-{i}")
        cps.append(res.cycles / res.wall_s)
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
