"""Wall contact: the collision reaction keeps RRC and L1-RRC stable with bounded torque and
current, in ``sim`` and over CAN alike, and never fires in free motion."""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import pytest
from helpers import Trace, config, traced_sim

from sea_hil.cycle import collision_events
from sea_hil.safety.collision import ContactState
from tools.fault_matrix import MatrixCase, case_config, run_case

from .conftest import (
    STIFFNESSES,
    WALL_DEG,
    assert_current_within_limit,
    first_contact,
    sustained_contact_nm,
    wall_config,
)

CONTACT_CURRENT = 300.0  # collision.contact_current_permille (default)


@cache
def wall_run(kind: str, stiffness: float, reaction: bool = True) -> Trace:
    return traced_sim(wall_config(kind, stiffness, **{"collision.enabled": reaction}))


def impact_bound_nm(res: Trace, stiffness: float) -> float:
    """Peak wall torque an impact can reach, N·m, from energy: ½K_e·x² ≤ ½J_a·v² + F·x.

    v is the link's fastest speed up to the first contact, F bounds the other link torques
    pushing it in (the run's largest spring torque K_f(θ − q) plus the true load's gravity
    G0·m/m0), J_a the true load's link inertia; so K_e·x ≤ F + √(F² + K_e·J_a·v²).
    """
    p = res.config.plant
    ratio = p.load_kg / p.nominal_load_kg
    k0 = first_contact(res.contact_torque_nm)
    v = max(abs(dq) for dq in res.true_dq_rad_s[: k0 + 1])
    push = max(abs(r.spring_torque_nm) for r in res.records) + p.gravity_torque_nm * ratio
    return push + math.sqrt(push**2 + stiffness * p.link_inertia_kg_m2 * ratio * v**2)


@pytest.mark.parametrize("stiffness", STIFFNESSES)
@pytest.mark.parametrize("kind", ["rrc", "l1rrc", "l1rrc-gc"])
def test_wall_contact_is_stable_and_bounded_in_sim(kind: str, stiffness: float) -> None:
    res = wall_run(kind, stiffness)
    cfg = res.config
    m = res.metrics()
    assert m["faults"] == []  # no watchdog trip: the reaction handled it
    assert m["current_limit_permille"] == cfg.safety.current_limit_permille
    assert_current_within_limit(res.records, cfg.safety.current_limit_permille)
    # in contact, the reaction's own, lower limit holds
    for r in res.records:
        c = r.safe.status.collision
        assert c is not None
        if c.state is ContactState.CONTACT:
            assert abs(r.safe.current_permille) <= CONTACT_CURRENT
    # the contact is named in the event log, early
    events = collision_events(res.records)
    assert events and events[0]["state"] == "contact" and "collision" in events[0]["event"]
    k0 = first_contact(res.contact_torque_nm)
    assert 0 <= events[0]["cycle"] - k0 <= 70  # K_e = 100 pushes slowly: ≤ 70 ms
    # bounded: the impact is physics, no more than the link's kinetic energy at impact and the
    # push of the spring and gravity put into K_e; after it the contact torque stays below the
    # level at which a static push is detected, 2·threshold (the reaction backs off there)
    assert m["peak_contact_torque_nm"] <= impact_bound_nm(res, stiffness)
    co = cfg.collision
    assert sustained_contact_nm(res.contact_torque_nm) < 2.0 * co.threshold_nm
    # stable: the link never goes far into the wall, and at the end it is nearly at rest
    q_max = max(r.q_rad for r in res.records)
    assert math.degrees(q_max) < WALL_DEG + 20.0
    assert all(abs(v) < 0.5 for v in res.true_dq_rad_s[-200:])


@pytest.mark.parametrize("stiffness", [1000.0, 5000.0])
def test_bare_l1rrc_against_a_stiff_wall_is_lost_to_a_fault(stiffness: float) -> None:
    """Without the reaction, L1-RRC winds up against the wall until the deflection watchdog
    latches (the paper's claim does not hold for the bare algorithm)."""
    m = wall_run("l1rrc", stiffness, reaction=False).metrics()
    assert m["faults"] and m["faults"][0]["reason"] == "deflection_limit"
    assert wall_run("l1rrc", stiffness).metrics()["faults"] == []


def test_bare_l1rrc_without_limits_goes_unstable_against_a_stiff_wall() -> None:
    """With integral action and no limits the contact torque keeps growing (ARCHITECTURE.md,
    "Walls")."""
    loose = {
        "collision.enabled": False,
        "safety.max_deflection_deg": 170.0,
        "safety.max_link_speed_dps": 1e6,
        "safety.drive_rated_max_permille": 1e6,
        "safety.current_limit_permille": 1e6,
        "safety.i2t_continuous_permille": 1e6,
        "safety.i2t_derated_permille": 1e6,
    }
    res = traced_sim(wall_config("l1rrc", 5000.0, duration_s=2.0, **loose))
    assert max(res.contact_torque_nm) > 5 * max(wall_run("l1rrc", 5000.0).contact_torque_nm)


@pytest.mark.parametrize("stiffness", STIFFNESSES)
def test_wall_over_can_equals_sim_and_logs_the_collision(
    stiffness: float, tmp_path: Path
) -> None:
    """In-process lockstep over the CAN stack: the reaction lives in the cycle, so the run
    is the sim bit for bit; the collision is in the MCAP event log."""
    case = MatrixCase(
        f"wall {stiffness:g}", f"wall={WALL_DEG:g}:{stiffness:g}", "completed", "",
        overrides=(("scenario.duration_s", 1.5),),
    )
    path = tmp_path / "wall.mcap"
    r = run_case(case, f"safety-wall-{stiffness:g}", str(path))
    assert r.ok and r.exit_reason == "completed" and r.collisions >= 1
    expected = traced_sim(case_config(case))
    assert r.digest is not None and r.digest == expected.result.digest
    n = r.cycles
    assert r.contact_torque_nm[:n] == pytest.approx(expected.contact_torque_nm, abs=0.0)
    assert r.log_cycles_continuous
    assert r.log_events is not None and any(e.startswith("collision at") for e in r.log_events)
    assert any(e["kind"] == "collision" and e["text"].startswith("collision at")
               for e in r.events)
    assert r.peak_current_permille <= r.current_limit_permille


def test_reaction_stop_latches_a_collision_fault() -> None:
    res = traced_sim(wall_config("l1rrc", 5000.0, duration_s=1.0, **{"collision.reaction": "stop"}))
    f = res.metrics()["faults"]
    assert f and f[0]["reason"] == "collision" and "payload estimate" in f[0]["detail"]
    k = f[0]["cycle"]
    assert k - first_contact(res.contact_torque_nm) <= 10
    assert all(r.safe.current_permille == 0.0 for r in res.records[k:])


@pytest.mark.parametrize("kind", ["rrc", "l1rrc"])
def test_every_controller_has_the_one_detector_and_is_frozen(kind: str) -> None:
    ev = collision_events(wall_run(kind, 1000.0).records)
    assert "payload estimate 1.5" in ev[0]["event"] and "controller frozen" in ev[0]["event"]


def test_a_static_push_is_detected_before_it_is_large() -> None:
    """q_d just beyond a stiff wall: the L1 integral would press ever harder, slowly (its
    mean delay 1/K_a = 0.1 s), yet faster than the payload estimate learns (threshold/τ_ρ =
    3 N·m/s): the monitor catches the push before it reaches twice the threshold."""
    res = traced_sim(config(**{
        "plant.wall.position_deg": 45.0, "plant.wall.stiffness_nm_per_rad": 5000.0,
        "scenario.target_deg": 46.0, "scenario.duration_s": 3.0,
    }))
    ev = collision_events(res.records)
    assert ev, "the push was never detected"
    k = ev[0]["cycle"]
    # a contact is τ̂ more than the threshold beyond the payload band: never below the
    # threshold; a slow push, with the lag negligible, by 2·threshold (README, "Collision")
    co = res.config.collision
    static_nm = 2.0 * co.threshold_nm
    assert co.threshold_nm < res.contact_torque_nm[k] <= static_nm
    assert sustained_contact_nm(res.contact_torque_nm, after_s=0.5) <= static_nm
    assert res.metrics()["faults"] == []


@pytest.mark.parametrize("kind", ["rrc", "l1rrc", "l1rrc-gc"])
@pytest.mark.parametrize("load_kg", [0.75, 2.25])
@pytest.mark.parametrize(
    "scenario",
    [
        {"scenario.target_deg": 180.0},  # the largest step: fastest accelerations
        {"scenario.trajectory": "sine", "scenario.target_deg": 45.0,
         "scenario.sine_frequency_hz": 2.0},
    ],
    ids=["step180", "sine2Hz"],
)
def test_free_motion_is_never_a_collision(
    kind: str, load_kg: float, scenario: dict[str, object]
) -> None:
    """Load mismatch, hard steps and fast sines: no contact is ever declared."""
    res = traced_sim(config(**{
        "controller.kind": kind, "plant.load_kg": load_kg, "scenario.duration_s": 1.5,
        **scenario,
    }))
    assert collision_events(res.records) == []


def test_disabled_monitor_changes_nothing_in_free_motion() -> None:
    on = traced_sim(config(**{"scenario.duration_s": 1.0}))
    off = traced_sim(config(**{"scenario.duration_s": 1.0, "collision.enabled": False}))
    assert [r.safe.current_permille for r in on.records] == [
        r.safe.current_permille for r in off.records
    ]
    assert off.records[0].safe.status.collision is None
