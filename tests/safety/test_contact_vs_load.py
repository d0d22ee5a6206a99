"""Issue 14, "tell contact from load": the default monitor never takes a payload in
0.375…6 kg for a contact, on any trajectory and controller, and detects true walls fast.

Over CAN the in-process lockstep run is ``sim`` bit for bit (the cycle, the monitor and the
plant are the same objects; tests/runtime check the equality in general), so a false contact
over CAN would be one in ``sim``: the whole grid runs in ``sim`` and a representative subset
(the heaviest loads, every controller, the hardest step and the fastest sine) runs over CAN
and is compared with ``sim`` record for record.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import pytest
from helpers import Trace, config, traced_sim

from sea_hil.config import Config
from sea_hil.cycle import collision_events
from sea_hil.runtime.session import run_in_process
from sea_hil.safety.collision import ContactState

KINDS = ("rrc", "l1rrc", "l1rrc-gc")
LOADS = (0.375, 0.75, 1.5, 3.0, 4.5, 6.0)
STEPS: dict[str, dict[str, Any]] = {
    "0to90": {"scenario.target_deg": 90.0},
    "90to0": {"scenario.start_deg": 90.0, "scenario.target_deg": 0.0,
              "plant.initial_position_deg": 90.0},
    "0to-60": {"scenario.target_deg": -60.0},
}  # fmt: skip
MOTIONS: dict[str, dict[str, Any]] = {
    "ramp": {"scenario.trajectory": "ramp", "scenario.target_deg": 90.0},
    "sine0.5Hz": {"scenario.trajectory": "sine", "scenario.target_deg": 45.0,
                  "scenario.sine_frequency_hz": 0.5},
    "sine2Hz": {"scenario.trajectory": "sine", "scenario.target_deg": 45.0,
                "scenario.sine_frequency_hz": 2.0},
}  # fmt: skip
RIPPLE_BUDGET_PERMILLE = 25.0  # steady-state current ripple, p-p (tests/control, issue 14)
CSV_POINTS = ((0.0, 0.0), (0.3, 60.0), (0.8, 60.0), (1.1, -30.0), (1.6, 45.0), (2.0, 45.0))


def _run(kind: str, load: float, duration_s: float, keys: dict[str, Any]) -> Trace:
    return traced_sim(config(**{
        "controller.kind": kind, "plant.load_kg": load, "scenario.duration_s": duration_s,
        **keys,
    }))  # fmt: skip


def _no_contact(res: Trace) -> None:
    assert collision_events(res.records) == [], collision_events(res.records)[0]["event"]
    assert all(r.collision_state == "free" for r in res.records)


@pytest.mark.parametrize("load", LOADS)
@pytest.mark.parametrize("kind", KINDS)
def test_steps_are_no_contact_and_l1_ends_on_target(kind: str, load: float) -> None:
    """6 s steps: no contact; L1-RRC(-GC) within 0.05° up to 3 kg, 1° at 4.5 kg (RRC keeps
    its static gravity error by design); the payload estimate is the true load."""
    for name, keys in STEPS.items():
        res = _run(kind, load, 6.0, keys)
        _no_contact(res)
        last = res.records[-1]
        if name != "90to0":  # hanging (q = 0) the payload is unobservable: the prior stays
            assert last.payload_kg_estimate == pytest.approx(load, rel=0.1), name
        err = abs(math.degrees(last.q_rad - last.q_d_rad))
        if kind != "rrc" and load <= 3.0:
            assert err <= 0.05, (name, err)
        elif kind != "rrc" and load <= 4.5:
            assert err <= 1.0, (name, err)


@pytest.fixture(scope="module")
def csv_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("traj") / "traj.csv"
    path.write_text("t_s,q_d_deg\n" + "".join(f"{t},{q}\n" for t, q in CSV_POINTS))
    return path


@pytest.mark.parametrize("load", LOADS)
@pytest.mark.parametrize("kind", KINDS)
def test_ramp_sine_and_csv_are_no_contact(kind: str, load: float, csv_file: Path) -> None:
    for keys in MOTIONS.values():
        _no_contact(_run(kind, load, 2.0, keys))
    csv = {"scenario.trajectory": "file", "scenario.file": str(csv_file)}
    _no_contact(_run(kind, load, 2.0, csv))


_channels = itertools.count()


@pytest.mark.parametrize(("load", "motion"), [(6.0, "0to90"), (4.5, "sine2Hz"), (0.375, "0to90")])
@pytest.mark.parametrize("kind", KINDS)
def test_heavy_loads_over_can_lockstep_equal_sim(kind: str, load: float, motion: str) -> None:
    keys = {**STEPS, **MOTIONS}[motion]
    cfg: Config = config(**{
        "controller.kind": kind, "plant.load_kg": load, "scenario.duration_s": 1.0, **keys,
    })  # fmt: skip
    res, _ = run_in_process(cfg, f"contact-load-{next(_channels)}")
    expected = traced_sim(cfg)
    assert res.exit_reason == "completed"
    assert res.tally.digest is not None and res.tally.digest == expected.result.digest
    _no_contact(expected)


# --- true contacts ---------------------------------------------------------------------------


def detection_bound_nm(res: Trace, k_contact: int, k_detect: int) -> float:
    """Contact torque the detector has confirmed a soft wall by (README, "Collision"):
    T_h + w·|φ_f| + D_e·v_c + K_e·v_c·(1/K_o + n_c·T_s): the threshold, the payload's
    remaining uncertainty band at detection, the wall damping's jump at impact, and how far
    the contact torque rises (at K_e·v_c) during the residual's lag 1/K_o and the n_c
    confirming samples."""
    cfg = res.config
    co, period, wall = cfg.collision, cfg.controller.period_s, cfg.plant.wall
    c = res.records[k_detect].safe.status.collision
    assert c is not None
    band = abs(c.torque_nm) - c.excess_nm
    v_c = abs(res.true_dq_rad_s[k_contact])
    lag_s = 1.0 / co.residual_gain_rad_s + co.confirm_cycles * period
    rise_nm_s_per_rad = wall.damping_nm_s_per_rad + wall.stiffness_nm_per_rad * lag_s
    return co.threshold_nm + band + rise_nm_s_per_rad * v_c


def soft_wall_bound_nm(damping: float) -> float:
    """The same a priori for the acceptance step: v_c ≤ 6.5 rad/s, band ≤ 3 N·m (README)."""
    return 6.0 + 3.0 + (damping + 100.0 * 0.013) * 6.5


@pytest.mark.parametrize("damping", [0.0, 5.0])
@pytest.mark.parametrize("kind", KINDS)
def test_walls_are_detected_fast_within_the_current_limit(kind: str, damping: float) -> None:
    for wall_deg, stiffness in itertools.product((30.0, 45.0, 60.0), (100.0, 1000.0, 5000.0)):
        res = traced_sim(config(**{
            "controller.kind": kind, "scenario.duration_s": 0.8,
            "plant.wall.position_deg": wall_deg, "plant.wall.stiffness_nm_per_rad": stiffness,
            "plant.wall.damping_nm_s_per_rad": damping,
        }))  # fmt: skip
        case = (wall_deg, stiffness)
        k0 = next(k for k, c in enumerate(res.contact_torque_nm) if c > 0.0)
        events = collision_events(res.records)
        assert events and events[0]["state"] == "contact", case
        k = events[0]["cycle"]
        if stiffness >= 1000.0:
            assert 0 <= k - k0 <= 20, case  # within 20 ms
        else:
            assert res.contact_torque_nm[k] <= detection_bound_nm(res, k0, k), case
            assert res.contact_torque_nm[k] <= soft_wall_bound_nm(damping), case
        limit = res.config.safety.current_limit_permille
        contact = res.config.collision.contact_current_permille
        for r in res.records:
            in_force = contact if r.collision_state == "contact" else limit
            assert abs(r.safe.current_permille) <= in_force, (case, r.cycle)
        assert res.metrics()["faults"] == []


@pytest.mark.parametrize("stiffness", [100.0, 5000.0])
@pytest.mark.parametrize("kind", ["l1rrc", "l1rrc-gc"])
def test_l1_resumes_after_the_wall_goes_and_reaches_the_target(kind: str, stiffness: float) -> None:
    """``wall=45:K@0+1.5``: contact, the controller frozen, resumed once the contact is over
    (no jump in the command), and the link ends on its 90° target."""
    res = traced_sim(config(**{
        "controller.kind": kind, "scenario.duration_s": 7.5,
        "faults.spec": f"wall=45:{stiffness:g}@0+1.5",
    }))  # fmt: skip
    states = [e["state"] for e in collision_events(res.records)]
    assert states[0] == "contact" and "recover" in states and states[-1] == "free"
    assert res.metrics()["faults"] == []
    assert max(res.contact_torque_nm[1600:]) == 0.0  # the wall is gone from 1.5 s on
    k_resume = next(e["cycle"] for e in collision_events(res.records) if e["state"] == "recover")
    i = [r.safe.current_permille for r in res.records]
    ripple = max(abs(b - a) for a, b in itertools.pairwise(i[k_resume + 50: k_resume + 300]))
    jump = max(abs(b - a) for a, b in itertools.pairwise(i[k_resume - 2: k_resume + 5]))
    # resumes without a jump: no more than the encoder chatter, or than issue 14's ripple
    # budget (25 ‰ p-p) where the observer leaves less chatter than that (merged with it, a
    # stiff wall's resume steps by ≤ 8.2 ‰ against a 4.2 ‰ chatter)
    assert jump <= max(1.5 * ripple, RIPPLE_BUDGET_PERMILLE)
    last = res.records[-1]
    assert last.collision_state == "free"
    assert abs(math.degrees(last.q_rad) - 90.0) <= 0.05


def test_the_contact_state_freezes_and_resumes_the_controller() -> None:
    res = traced_sim(config(**{"scenario.duration_s": 1.5, "faults.spec": "wall=45:1000@0+0.5"}))
    contact = [r.safe.status.collision.state is ContactState.CONTACT  # type: ignore[union-attr]
               for r in res.records]  # fmt: skip
    # frozen: the adaptive part u2 stops moving (RRC drives; u2 is 0 in the estimates)
    k = contact.index(True)
    assert all(r.u2 == 0.0 for r in res.records[k + 1: k + 100])
    assert res.records[-1].u2 != 0.0  # resumed


@pytest.mark.parametrize("kind", ["rrc", "l1rrc"])
def test_a_load_hung_on_the_resting_link_is_a_load_change(kind: str) -> None:
    """``load=3.0@0.7``: the link yields to the new torque (it sags), so no contact; the
    payload estimate learns the new load."""
    res = traced_sim(config(**{
        "controller.kind": kind, "scenario.duration_s": 3.0, "faults.spec": "load=3.0@0.7",
    }))  # fmt: skip
    events = collision_events(res.records)
    assert [e["state"] for e in events] == ["free"] and "load change" in events[0]["event"]
    assert res.records[-1].payload_kg_estimate == pytest.approx(3.0, rel=0.05)
