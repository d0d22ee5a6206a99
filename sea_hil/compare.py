"""The paper's comparison: every controller at each of the paper's loads.

``compare_sim`` runs the grid offline (``sim --compare``), ``compare_can`` over the CAN stack
in one process (``demo``). Each row is ``{"controller", "load_kg", "metrics"}`` (``demo``'s
also ``"log"``), in the order of ``grid``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, get_args

from sea_hil.config import Config, ControllerKind, override
from sea_hil.runtime.controller import RunResult
from sea_hil.runtime.session import open_recorder, run_in_process, run_sim, run_summary, sim_summary

#: Every control law, in the comparison's order.
CONTROLLERS: tuple[str, ...] = get_args(ControllerKind)
#: The paper's true link loads, kg (the controllers assume the nominal 1.5 kg).
COMPARE_LOADS_KG = (0.75, 1.5, 2.25)

Row = dict[str, Any]


def grid(cfg: Config, source: str) -> Iterator[tuple[str, float, Config]]:
    """(controller, load in kg, configuration) for every cell, controllers outermost."""
    for kind in CONTROLLERS:
        for load in COMPARE_LOADS_KG:
            yield kind, load, override(cfg, source, **{"controller.kind": kind,
                                                       "plant.load_kg": load})


def compare_sim(cfg: Config) -> list[Row]:
    """The comparison offline (controller + model, no CAN)."""
    return [{"controller": kind, "load_kg": load, "metrics": sim_summary(*run_sim(c))}
            for kind, load, c in grid(cfg, "--compare")]


def compare_can(
    cfg: Config,
    base: Path | None,
    argv: Sequence[str],
    config_files: Sequence[str] = (),
    progress: Callable[[str, float, RunResult], None] | None = None,
) -> list[Row]:
    """The comparison over the CAN stack (virtual bus, lockstep), one log per cell.

    With ``base`` each run is logged to ``<base>-<controller>-<load>kg.mcap``; ``progress``
    is called after each run with its controller, load and ``RunResult``.
    """
    rows: list[Row] = []
    for kind, load, c in grid(cfg, "demo"):
        path = None if base is None else base.with_name(f"{base.stem}-{kind}-{load:g}kg.mcap")
        sink = open_recorder(path, c, argv, None, config_files, block=True)
        try:
            res, _ = run_in_process(c, f"sea-demo-{kind}-{load}",
                                    recorder=sink if path else None)
        finally:
            sink.close()
        rows.append({"controller": kind, "load_kg": load, "metrics": run_summary(res),
                     "log": None if path is None else str(path)})
        if progress is not None:
            progress(kind, load, res)
    return rows


def any_fault(rows: Sequence[Row]) -> bool:
    """Whether any run of the comparison ended in a latched trip."""
    return any(r["metrics"]["faults"] for r in rows)
