"""Bounded memory (issue 14): a run's peak RSS does not grow with its duration.

The acceptance runs (``sim --duration 600``, 120 s of lockstep over CAN) take minutes here,
so they are a benchmark (``python -m tools.bench.memory``); this test checks the same bound
on runs long enough that the old per-cycle retention (about 1.6 KB per cycle: 29 MB over the
18 000 extra cycles of each) would break it. Nothing
is kept per cycle, so the bound holds for any duration.
"""

from __future__ import annotations

from tools.bench.memory import BUDGET_MB, can_args, peak_rss_mb, sim_args


def test_sim_peak_rss_does_not_grow_with_the_duration() -> None:
    short, _ = peak_rss_mb(sim_args(2.0))
    long, _ = peak_rss_mb(sim_args(20.0))
    assert long - short < BUDGET_MB, (short, long)


def test_lockstep_can_peak_rss_does_not_grow_with_the_duration() -> None:
    short, _ = peak_rss_mb(can_args(2.0))
    long, _ = peak_rss_mb(can_args(20.0))
    assert long - short < BUDGET_MB, (short, long)
