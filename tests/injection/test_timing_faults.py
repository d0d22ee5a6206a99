"""Timing faults: the spec items, the seeded sample schedule, and ``sim`` with them."""

from __future__ import annotations

import itertools
import json
from dataclasses import replace
from pathlib import Path

import pytest
from helpers import config, traced_sim

from sea_hil import build
from sea_hil.errors import UsageError
from sea_hil.injection import InjectionSpecError, Jitter, Side, parse_plan
from sea_hil.record.cyclelog import CycleLogger, TimingRecord
from sea_hil.record.recorder import Recorder
from sea_hil.record.timing_replay import read_replays
from sea_hil.sampling import SampleSchedule, Slot
from sea_hil.sim import simulate

MS = 1_000_000


def test_timing_items_parse_to_the_timing_side() -> None:
    plan = parse_plan("jitter=normal:50,stall=20@1,stall=5:0.001,syncloss=0.01,syncloss@2+0.01")
    assert [f.side for f in plan.items] == [Side.TIMING] * 5
    assert plan.items[0].value == Jitter("normal", 50.0)
    assert parse_plan("jitter=uniform:120").items[0].value == Jitter("uniform", 120.0)
    replay = parse_plan("jitter=replay:runs/a.mcap").items[0].value
    assert replay == Jitter("replay", 0, "runs/a.mcap")
    assert plan.items[1].value == (20.0, 0.0) and plan.items[1].start_s == 1.0
    assert plan.items[2].value == (5.0, 0.001)
    assert plan.items[4].value == 1.0 and plan.items[4].duration_s == 0.01
    # the other sides keep their seeds (TIMING is the last side)
    assert plan.seed_for(Side.PLANT, 1) == 3 and plan.seed_for(Side.TIMING, 1) == 6


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("jitter=gauss:3", "'jitter=gauss:3': jitter takes normal, uniform or replay"),
        ("jitter=normal", "'jitter=normal': jitter needs a value (jitter=normal:SIGMA_US"),
        ("jitter=normal:x", "'jitter=normal:x': 'x' is not a number"),
        ("jitter=normal:5@1", "'jitter=normal:5@1': jitter takes no time window"),
        ("jitter=replay:a.txt", "jitter=replay takes a recorded run's .mcap"),
        ("stall=20", "'stall=20': stall needs a time or a probability, stall=D_MS@T"),
        ("stall=20@1+2", "'stall=20@1+2': a single stall takes @T only"),
        ("stall=0@1", "'stall=0@1': a stall lasts 0..10000 ms"),
        ("stall=5:2", "'stall=5:2': stall is a probability in [0, 1]"),
        ("syncloss=2", "'syncloss=2': syncloss is a probability in [0, 1]"),
        ("syncloss", "'syncloss': syncloss needs a value (syncloss=PROBABILITY"),
    ],
)
def test_malformed_timing_items_are_named(spec: str, message: str) -> None:
    with pytest.raises(InjectionSpecError) as err:
        parse_plan(spec)
    assert message in str(err.value)


def _walk(spec: str, n: int, seed: int = 0) -> list[tuple[int, Slot]]:
    s = SampleSchedule(MS, parse_plan(spec), seed)
    return [s.cycle(k) for k in range(n)]


def test_schedule_is_seeded_clipped_and_in_order() -> None:
    a, b = _walk("jitter=normal:300", 2000), _walk("jitter=normal:300", 2000)
    assert a == b != _walk("jitter=normal:300", 2000, seed=1)
    assert a[0] == (0, Slot.NORMAL)
    errors = [t - k * MS for k, (t, _) in enumerate(a)]
    assert max(abs(e) for e in errors) <= 0.45 * MS  # clipped: samples stay in order
    assert all(t1 > t0 for (t0, _), (t1, _) in itertools.pairwise(a))
    assert _walk("", 5) == [(k * MS, Slot.NORMAL) for k in range(5)]


def test_stall_and_sync_loss_slots() -> None:
    slots = [s for _, s in _walk("stall=3@0.01,syncloss@0.02+0.002", 30)]
    assert [k for k, s in enumerate(slots) if s is Slot.STALLED] == [10, 11, 12]
    assert [k for k, s in enumerate(slots) if s is Slot.NO_SYNC] == [20, 21]


def test_replay_needs_the_recorded_errors() -> None:
    cfg = config(**{"faults.spec": "jitter=replay:runs/x.mcap"})
    with pytest.raises(UsageError, match="jitter=replay needs the errors"):
        build.make_schedule(cfg)
    s = build.make_schedule(cfg, [10_000, -20_000])
    assert [s.cycle(k)[0] for k in range(4)] == [0, MS + 10_000, 2 * MS - 20_000, 3 * MS + 10_000]


def test_jittered_sim_is_reproducible_and_seeded() -> None:
    keys = {"scenario.duration_s": 1.0, "faults.spec": "jitter=normal:100,syncloss=0.005"}
    runs = [json.dumps(simulate(config(**keys)).metrics(), sort_keys=True) for _ in range(2)]
    assert runs[0] == runs[1]
    other = simulate(config(**{**keys, "faults.seed": 9})).metrics()
    assert json.dumps(other, sort_keys=True) != runs[0]


def test_replay_reads_the_recorded_wake_up_errors(tmp_path: Path) -> None:
    log = tmp_path / "rt.mcap"
    rec = traced_sim(config(**{"scenario.duration_s": 0.01})).records[0]
    with Recorder(log) as sink:
        logger = CycleLogger(sink)
        for k, err_us in enumerate((0.0, 120.5, 900.0, 30.0)):
            logger.timing(replace(rec, cycle=k), TimingRecord(err_us, 10.0, 300.0, False))
    cfg = config(**{"faults.spec": f"jitter=replay:{log}"})
    read_replays(cfg.faults)
    s = build.make_schedule(cfg)
    # cyclic from the recording's first error; 900 µs is clipped to 0.45·T
    assert [s.cycle(k)[0] - k * MS for k in range(6)] == [0, 0, 120_500, 450_000, 30_000, 0]
    with pytest.raises(UsageError, match="cannot read its /sea/timing"):
        read_replays(config(**{"faults.spec": "jitter=replay:nowhere.mcap"}).faults)
