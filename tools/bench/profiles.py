"""py-spy profiles: where the samples of a run are."""

from __future__ import annotations

import collections
import re
import subprocess
from pathlib import Path
from typing import Any

from tools.bench.common import PYTHON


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
