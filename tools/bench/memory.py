"""Peak memory of long runs: bounded memory means the peak RSS does not grow with the duration.

``python -m tools.bench.memory`` (from the repository root; not CI, about 4 minutes) runs
``sea-hil sim --duration 600`` and a 120 s lockstep run over the CAN stack in process, each
beside a 10 s run, in child processes, and prints each child's peak RSS (``wait4``'s
``ru_maxrss``). A run keeps nothing per cycle (no record list, online metrics, histogram
percentiles), so the long runs must stay within 20 MB of the short ones (issue 14);
``tests/tools/test_memory.py`` checks the same bound on shorter runs in CI.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PYTHON = sys.executable
#: A lockstep run over the CAN stack in one process (virtual bus), ``argv[1]`` seconds long.
CAN_RUN = (
    "import sys; from sea_hil.config import load_config, override; "
    "from sea_hil.runtime.session import run_in_process; "
    "cfg = override(load_config(None), 'memory', **{'scenario.duration_s': float(sys.argv[1])}); "
    "res, _ = run_in_process(cfg, 'memory-bench'); print(res.cycles, res.exit_reason)"
)
BUDGET_MB = 20.0  # issue 14: a long run's peak RSS within this of a 10 s run's


def peak_rss_mb(args: list[str]) -> tuple[float, float]:
    """Run ``python args`` from the repository root; (peak RSS in MB, wall s).

    Raises RuntimeError when the child fails."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    t0 = time.perf_counter()
    quiet = [(os.POSIX_SPAWN_OPEN, 1, os.devnull, os.O_WRONLY, 0)]  # the run's JSON
    pid = os.posix_spawn(PYTHON, [PYTHON, *args], env, file_actions=quiet)
    _, status, usage = os.wait4(pid, 0)
    wall = time.perf_counter() - t0
    code = os.waitstatus_to_exitcode(status)
    if code != 0:
        raise RuntimeError(f"{args}: exit status {code}")
    return usage.ru_maxrss / 1024.0, wall  # Linux: ru_maxrss in KiB


def sim_args(seconds: float) -> list[str]:
    return ["-m", "sea_hil.cli", "sim", "--duration", f"{seconds:g}", "--json"]


def can_args(seconds: float) -> list[str]:
    return ["-c", CAN_RUN, f"{seconds:g}"]


def bench_memory(short_s: float = 10.0, sim_s: float = 600.0, can_s: float = 120.0) -> dict[
        str, dict[str, float]]:  # fmt: skip
    """Peak RSS (MB) and wall time (s) of a short and a long sim and CAN lockstep run."""
    out: dict[str, dict[str, float]] = {}
    for name, args in (("sim_short", sim_args(short_s)), ("sim_long", sim_args(sim_s)),
                       ("can_short", can_args(short_s)), ("can_long", can_args(can_s))):
        rss, wall = peak_rss_mb(args)
        out[name] = {"peak_rss_mb": rss, "wall_s": wall}
    return out


def main() -> int:
    out = bench_memory()
    print(json.dumps(out, indent=2))
    growth = max(out["sim_long"]["peak_rss_mb"] - out["sim_short"]["peak_rss_mb"],
                 out["can_long"]["peak_rss_mb"] - out["can_short"]["peak_rss_mb"])
    print(f"largest growth of the peak RSS: {growth:.1f} MB (budget {BUDGET_MB:g} MB)")
    return 0 if growth <= BUDGET_MB else 1


if __name__ == "__main__":
    raise SystemExit(main())
