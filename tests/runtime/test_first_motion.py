"""Safe first motion over CAN in one process (lockstep): hold at enable, a limited approach,
then the scenario as written; soft-limit clamp; ``start_deg: measured``."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from helpers import config, keep_records, traced_sim

from sea_hil.approach import hold_bound_rad
from sea_hil.config import Config
from sea_hil.report.log import load_run
from sea_hil.report.replay import replay
from sea_hil.runtime.controller import RunOptions
from sea_hil.runtime.session import InProcessPair, open_recorder, run_summary
from sea_hil.sim import simulate

# the approach's defaults: 0.5 s hold, 30 °/s, 60 °/s², 0.5 s settle (2.83 s from 40°)
AT_40 = {"plant.initial_position_deg": 40.0, "scenario.duration_s": 1.0}
T = 1e-3
REL = 1e-6


def hold_bound(cfg: Config, q0_rad: float) -> float:
    p = cfg.plant
    return hold_bound_rad(p.gravity_torque_nm, p.spring_stiffness_nm_per_rad, q0_rad)


def sim_from_zero(kind: str) -> dict:  # type: ignore[type-arg]
    return simulate(config(**{"controller.kind": kind, "scenario.duration_s": 1.0})).metrics()


@pytest.mark.parametrize("kind", ["rrc", "l1rrc", "l1rrc-gc"])
def test_link_at_40_holds_approaches_then_steps_like_sim(
    make_pair: Callable[..., InProcessPair], kind: str
) -> None:
    cfg = config(**{"controller.kind": kind, **AT_40})
    node = make_pair(cfg).node
    records = keep_records(node)
    res = node.execute()
    assert res.exit_reason == "completed" and res.fault is None
    phases = [r.phase for r in records]
    assert phases[0] == "hold" and phases[-1] == "scenario"
    assert [p for i, p in enumerate(phases) if i == 0 or phases[i - 1] != p] == [
        "hold", "approach", "settle", "scenario"]
    q0 = math.radians(40.0)
    hold = [r for r in records if r.phase == "hold"]
    q_measured = hold[0].q_rad  # the encoder's 40°, to its resolution
    assert len(hold) == 500 and all(r.q_d_rad == q_measured for r in hold)
    assert max(abs(r.q_rad - q0) for r in hold) < hold_bound(cfg, q0)
    qd = np.array([r.q_d_rad for r in records if r.phase in ("hold", "approach", "settle")])
    v = np.diff(qd) / T
    assert np.abs(v).max() <= math.radians(30.0) * (1 + REL)
    assert np.abs(np.diff(v) / T).max() <= math.radians(60.0) * (1 + REL)
    summary, sim = run_summary(res), sim_from_zero(kind)
    assert summary["cycles"] == sim["cycles"] == 1000
    assert summary["approach_s"] == pytest.approx(res.first_motion.approach_s, abs=T)  # type: ignore[union-attr]
    assert abs(summary["static_error_deg"] - sim["static_error_deg"]) < 0.05
    assert abs(summary["t50_s"] - sim["t50_s"]) < 0.005
    assert [e.text for e in res.events if e.text.startswith("phase ")] == [
        "phase hold from t = 0.000 s", "phase approach from t = 0.500 s",
        f"phase settle from t = {phases.index('settle') * T:.3f} s",
        f"phase scenario from t = {phases.index('scenario') * T:.3f} s"]


def test_at_the_start_there_is_no_first_motion(make_pair: Callable[..., InProcessPair]) -> None:
    """Within approach.tolerance_deg of the start: the scenario at once, sim's exact loop."""
    cfg = config(**{"plant.initial_position_deg": 0.3, "scenario.duration_s": 0.3})
    node = make_pair(cfg).node
    records = keep_records(node)
    res = node.execute()
    assert res.first_motion is None and {r.phase for r in records} == {"scenario"}
    assert not [e.text for e in res.events if e.text.startswith(("phase", "first motion"))]
    assert repr(records) == repr(traced_sim(cfg).records)


def test_start_measured_steps_from_where_the_link_is(
    make_pair: Callable[..., InProcessPair],
) -> None:
    cfg = config(**{**AT_40, "scenario.start_deg": "measured", "scenario.step_time_s": 0.1,
                    "scenario.duration_s": 0.3})  # fmt: skip
    node = make_pair(cfg).node
    records = keep_records(node)
    res = node.execute()
    assert res.first_motion is None and {r.phase for r in records} == {"scenario"}
    before = [r for r in records if r.t_ns < 100_000_000]
    assert all(r.q_d_rad == pytest.approx(math.radians(40.0), abs=1e-5) for r in before)
    assert max(abs(r.q_rad - math.radians(40.0)) for r in before) < hold_bound(
        cfg, math.radians(40.0))
    assert records[-1].q_d_rad == math.radians(90.0)


def test_reference_beyond_a_soft_limit_is_clamped(
    make_pair: Callable[..., InProcessPair],
) -> None:
    cfg = config(**{"scenario.target_deg": 150.0, "scenario.duration_s": 0.3,
                    "scenario.step_time_s": 0.1, "controller.kind": "rrc"})  # fmt: skip
    node = make_pair(cfg).node
    records = keep_records(node)
    res = node.execute()
    limit = math.radians(135.0 - 5.0)
    assert max(r.q_d_rad for r in records) == limit
    assert records[-1].reference_clamped and not records[0].reference_clamped
    clamped = [e.text for e in res.events if "soft limit" in e.text]
    assert clamped == ["reference beyond a soft limit: q_d clamped to 130.00°"]
    assert res.fault is None  # the reference stays inside the trip limits


def test_log_has_the_phases_and_report_counts_from_the_scenario(
    make_pair: Callable[..., InProcessPair], tmp_path: object
) -> None:
    path = f"{tmp_path}/run.mcap"
    cfg = config(**{**AT_40, "scenario.duration_s": 0.3, "controller.kind": "rrc"})
    rec = open_recorder(Path(path), cfg, ["test"], None)
    node = make_pair(cfg, options=RunOptions(recorder=rec)).node
    records = keep_records(node)
    res = node.execute()
    rec.close()
    log = load_run(path)
    assert [s["phase"] for s in log.states] == [r.phase for r in records]
    m = log.metrics()  # counted from the scenario's t = 0
    assert m["cycles"] == 300
    assert m["approach_s"] == pytest.approx(res.first_motion.approach_s, abs=T)  # type: ignore[union-attr]
    again = replay(log)  # the first motion is rebuilt from the log's first sample, bit for bit
    assert again.ok and again.matched == len(records), again.first_mismatch
