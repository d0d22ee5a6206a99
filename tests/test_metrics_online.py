"""The online metrics equal the array computation they replaced, bit for bit.

``array_run_metrics`` is the whole-run numpy computation of ``sea_hil.metrics`` before the
metrics went online (kept here as the reference); ``CycleTally``/``RunMetrics`` must give the
same figures for real runs (step, sine, wall, a trip) and for random data.
"""

from __future__ import annotations

import math
import random
from typing import Any

import numpy as np
import pytest
from helpers import config, traced_sim
from numpy.typing import NDArray

from sea_hil.metrics import PairwiseSum, RunMetrics, StepSpec
from sea_hil.sim import faults_of, planned_cycles, step_spec
from sea_hil.summary.timing import Quantiles, percentile

Array = NDArray[np.float64]


def _first_crossing(t: Array, y: Array, level: float) -> float | None:
    idx = np.flatnonzero(y >= level)
    return float(t[idx[0]]) if idx.size else None


def array_step_metrics(t_s: Array, q: Array, q_d: Array, spec: StepSpec,
                       window_s: float = 0.2) -> dict[str, float | None]:  # fmt: skip
    out: dict[str, float | None] = {}
    last = t_s >= t_s[-1] - window_s + 1e-12
    ref = spec.target_rad if spec.is_step else q_d[last]
    out["static_error_deg"] = math.degrees(float(np.mean(q[last] - ref)))
    out["rms_tracking_error_deg"] = math.degrees(float(np.sqrt(np.mean((q - q_d) ** 2))))
    span = spec.target_rad - spec.start_rad
    if not spec.is_step or span == 0.0:
        out.update(overshoot_pct=None, rise_time_s=None, settling_time_s=None, t50_s=None)
        return out
    after = t_s >= spec.step_time_s
    t = t_s[after] - spec.step_time_s
    y = (q[after] - spec.start_rad) / span
    out["overshoot_pct"] = max(0.0, float(np.max(y)) - 1.0) * 100.0 if y.size else None
    t10, t50, t90 = (_first_crossing(t, y, lv) for lv in (0.1, 0.5, 0.9))
    out["rise_time_s"] = None if t10 is None or t90 is None else t90 - t10
    out["t50_s"] = t50
    outside = np.flatnonzero(np.abs(y - 1.0) > 0.02)
    if outside.size == 0:
        out["settling_time_s"] = 0.0
    elif outside[-1] == y.size - 1:
        out["settling_time_s"] = None
    else:
        out["settling_time_s"] = float(t[outside[-1] + 1])
    return out


def _peak(values: list[float]) -> float:
    arr = np.asarray(values, dtype=float)
    return float(np.max(np.abs(arr))) if arr.size else 0.0


@pytest.mark.parametrize("keys", [
    {},
    {"controller.kind": "rrc", "plant.load_kg": 2.25},
    {"scenario.trajectory": "sine"},
    {"plant.wall.position_deg": 45.0, "plant.wall.stiffness_nm_per_rad": 1000.0},
    {"safety.max_deflection_deg": 4.0, "scenario.duration_s": 0.8},  # trips
    {"scenario.step_time_s": 0.25, "scenario.duration_s": 1.3},
], ids=["step", "rrc", "sine", "wall", "trip", "late-step"])
def test_online_metrics_equal_the_array_computation(keys: dict[str, Any]) -> None:
    cfg = config(**{"scenario.duration_s": 2.0, **keys})
    trace = traced_sim(cfg)
    r = trace.records
    t = np.array([x.t_ns for x in r], dtype=float) * 1e-9
    expected: dict[str, Any] = dict(array_step_metrics(
        t, np.array([x.q_rad for x in r]), np.array([x.q_d_rad for x in r]), step_spec(cfg)))
    expected.update(
        peak_current_permille=_peak([x.safe.current_permille for x in r]),
        current_limit_permille=cfg.safety.current_limit_permille,
        peak_link_speed_dps=math.degrees(_peak([x.estimates.dq_rad_s for x in r])),
        peak_contact_torque_nm=_peak(trace.contact_torque_nm),
        cycles=len(r), faults=faults_of(r),
    )
    got = trace.metrics()
    assert list(got) == list(expected)
    for key, value in expected.items():
        assert repr(got[key]) == repr(value), key  # bit for bit (repr: exact floats)


def test_random_signals_and_an_early_end() -> None:
    rng = random.Random(5)
    spec = StepSpec(0.0, 1.2, 0.1)
    for n in (1, 7, 130, 1000, 4099):
        t = np.arange(n, dtype=float) * 1e-3
        q = np.array([rng.gauss(1.2, 0.3) for _ in range(n)])
        q_d = np.full(n, 1.2)
        acc = RunMetrics(spec, n, 1000.0)
        for k in range(n):
            acc.add(float(t[k]), float(q[k]), float(q_d[k]), 0.0, 0.0)
        want = array_step_metrics(t, q, q_d, spec)
        got = acc.result()
        for key, value in want.items():
            assert repr(got[key]) == repr(value), (n, key)
    cut = RunMetrics(spec, 1000, 1000.0)  # ends early: still defined (the tree cut short)
    for k in range(300):
        cut.add(k * 1e-3, 1.0, 1.2, 0.0, 0.0)
    assert math.isclose(cut.result()["rms_tracking_error_deg"], math.degrees(0.2), rel_tol=1e-12)


def test_pairwise_sum_is_numpys() -> None:
    rng = random.Random(1)
    for n in (1, 8, 9, 128, 129, 1000, 12345):
        values = [rng.random() * 10 ** rng.randint(-6, 6) for _ in range(n)]
        s = PairwiseSum(n)
        for v in values:
            s.add(v)
        assert s.total() == float(np.sum(np.array(values)))
    assert planned_cycles(config(**{"scenario.duration_s": 2.5})) == 2500


def test_histogram_percentiles_within_their_resolution() -> None:
    rng = random.Random(3)
    values = [rng.gauss(0.0, 80.0) for _ in range(20000)] + [12345.6, -2500.0, 0.0]
    q = Quantiles()
    for v in values:
        q.add(v)
    for p in (50, 99):
        exact = percentile(values, p)
        assert exact is not None
        got = q.percentile(p)
        assert got is not None and abs(got - exact) <= max(0.05, 1e-3 * abs(exact)) + 1e-9
    assert q.max == max(values) and q.percentile(100) == max(values)
    zeros = Quantiles()
    for _ in range(10):
        zeros.add(0.0)
    assert zeros.summary() == {"p50": 0.0, "p99": 0.0, "max": 0.0}
