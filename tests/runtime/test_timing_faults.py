"""Timing faults (jitter, stalls, lost SYNCs) over the full CAN stack in lockstep: the same
sample schedule as ``sim``, so the run equals ``sim`` bit for bit."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from helpers import config

from sea_hil.runtime.session import InProcessPair
from sea_hil.safety.watchdog import TripReason
from sea_hil.sim import simulate


@pytest.mark.parametrize(
    "spec", ["jitter=normal:80,seed=4", "jitter=uniform:200,syncloss=0.01", "stall=2@0.5"]
)
def test_timing_faults_in_lockstep_equal_sim_bit_for_bit(
    make_pair: Callable[..., InProcessPair], spec: str
) -> None:
    cfg = config(**{"scenario.duration_s": 1.0, "faults.spec": spec})
    res = make_pair(cfg).node.execute()
    expected = simulate(cfg).records
    assert res.exit_reason == "completed" and len(res.records) == len(expected) == 1000
    assert repr(res.records) == repr(expected)
    if "jitter" in spec:  # the samples really are off k·T
        assert sum(r.t_ns != r.cycle * 1_000_000 for r in res.records) > 900


def test_lost_sync_is_a_stale_cycle(make_pair: Callable[..., InProcessPair]) -> None:
    cfg = config(**{"scenario.duration_s": 1.0, "faults.spec": "syncloss@0.5+0.0015"})
    res = make_pair(cfg).node.execute()
    stale = [r.cycle for r in res.records if not r.fresh]
    assert stale == [500, 501]  # two SYNCs not sent: two stale cycles, below the limit of 3
    assert res.exit_reason == "completed"


def test_stall_is_missing_samples_judged_as_stale_feedback(
    make_pair: Callable[..., InProcessPair],
) -> None:
    cfg = config(**{"scenario.duration_s": 1.0, "faults.spec": "stall=10@0.5"})
    res = make_pair(cfg).node.execute()
    stale = [r.cycle for r in res.records if not r.fresh]
    # the stall's first cycles are missing samples; the third stale cycle trips (the config)
    assert stale[:3] == [500, 501, 502]
    assert res.fault is not None and res.fault.reason is TripReason.STALE_FEEDBACK
    assert repr(res.records) == repr(simulate(cfg).records[: len(res.records)])
