"""Timing faults (jitter, stalls, lost SYNCs) over the full CAN stack in lockstep: the same
sample schedule as ``sim``, so the run equals ``sim`` bit for bit."""

from __future__ import annotations

import json
from collections.abc import Callable

import pytest
from helpers import config, keep_records, traced_sim

from sea_hil.config import Config
from sea_hil.cycle import collision_events
from sea_hil.runtime.session import InProcessPair, run_summary


@pytest.mark.parametrize(
    "spec", ["jitter=normal:80,seed=4", "jitter=uniform:200,syncloss=0.01", "stall=2@0.5"]
)
def test_timing_faults_in_lockstep_equal_sim_bit_for_bit(
    make_pair: Callable[..., InProcessPair], spec: str
) -> None:
    cfg = config(**{"scenario.duration_s": 1.0, "faults.spec": spec})
    node = make_pair(cfg).node
    records = keep_records(node)
    res = node.execute()
    expected = traced_sim(cfg)
    assert res.exit_reason == "completed" and len(records) == len(expected.records) == 1000
    assert res.tally.digest is not None and res.tally.digest == expected.result.digest
    assert repr(records) == repr(expected.records)
    if "jitter" in spec:  # the samples really are off k·T
        assert sum(r.t_ns != r.cycle * 1_000_000 for r in records) > 900


def test_lost_sync_is_a_stale_cycle(make_pair: Callable[..., InProcessPair]) -> None:
    cfg = config(**{"scenario.duration_s": 1.0, "faults.spec": "syncloss@0.5+0.0015"})
    node = make_pair(cfg).node
    records = keep_records(node)
    res = node.execute()
    stale = [r.cycle for r in records if not r.fresh]
    assert stale == [500, 501]  # two SYNCs not sent: two stale cycles, below the limit of 3
    assert res.exit_reason == "completed"


def test_stall_is_missing_samples_the_controller_skipped_itself(
    make_pair: Callable[..., InProcessPair],
) -> None:
    cfg = config(**{"scenario.duration_s": 1.0, "faults.spec": "stall=10@0.5"})
    pair = make_pair(cfg)
    records = keep_records(pair.node)
    res = pair.node.execute()
    # 10 ms of missing samples; nothing was sent, so none was owed: not stale feedback
    assert [r.cycle for r in records if not r.fresh] == list(range(500, 510))
    assert res.exit_reason == "completed"
    assert repr(records) == repr(traced_sim(cfg).records)


# The timing this machine showed in a real-time two-process run (udp_multicast, 15 s, loaded
# host; CHANGELOG): wake-up error p50 0, p90 314 µs, p99 1.6 ms, max 4.9 ms; 2.1 % of the
# cycles skipped after stalls. As timing faults: jitter σ 300 µs (clipped to ±450 µs), 2 ms
# stalls at 1 % of the cycles and 5 ms ones at 0.03 %.
MEASURED = "jitter=normal:300,stall=2:0.01,stall=5:0.0003"


def _sine(seconds: float) -> Config:
    return config(**{"scenario.trajectory": "sine", "scenario.target_deg": 45.0,
                     "scenario.sine_frequency_hz": 1.0, "scenario.duration_s": seconds,
                     "faults.spec": MEASURED})  # fmt: skip


def test_measured_timing_gives_no_false_trip_over_60_s_of_sine(
    make_pair: Callable[..., InProcessPair],
) -> None:
    """The acceptance run: 60 s in process, lockstep, default configuration (~20 s)."""
    cfg = _sine(60.0)
    node = make_pair(cfg).node
    records = keep_records(node)
    res = node.execute()
    assert res.exit_reason == "completed" and res.fault is None
    assert not collision_events(records)
    assert sum(not r.fresh for r in records) > 1000  # the stalls did happen


def test_two_runs_give_identical_json_and_log_messages(
    make_pair: Callable[..., InProcessPair],
) -> None:
    cfg = _sine(2.0)
    runs = [make_pair(cfg).node.execute() for _ in range(2)]
    texts = [json.dumps(run_summary(r), sort_keys=True, default=str) for r in runs]
    drop = ("wall_s",)  # the run's wall-clock duration is the only figure allowed to differ
    a, b = (json.loads(t) for t in texts)
    assert {k: v for k, v in a.items() if k not in drop} == {
        k: v for k, v in b.items() if k not in drop
    }
    assert runs[0].events == runs[1].events
