"""The fault spec: one format for plant, emulator and host; strict parsing; plant faults are
the same in ``sim`` and over CAN."""

from __future__ import annotations

import math

import pytest
from helpers import config, traced_sim

from sea_hil import build
from sea_hil.config import to_dict
from sea_hil.errors import ConfigError, UsageError
from sea_hil.injection import InjectionSpecError, Side, parse_plan
from sea_hil.model.schedule import ScheduledSeaModel
from sea_hil.sim import simulate
from tools.fault_matrix import MatrixCase, case_config, run_case


def test_a_spec_parses_into_sides_windows_and_values() -> None:
    plan = parse_plan(
        " wall=45:5000, load=2.25@1, drop=0.05, drop=1@0.5+0.02, delay=2@1+0.1, "
        "freeze=link@1.5, noise=3, emcy=0x2310@2, hbstop=encoder@2.5+0.2, enobufs=0.01, "
        "rxerror@3, seed=42"
    )
    assert plan.seed == 42
    assert [f.name for f in plan.of(Side.PLANT)] == ["wall", "load"]
    assert [f.name for f in plan.of(Side.HOST)] == ["enobufs", "rxerror"]
    assert plan.wall == (45.0, 5000.0)
    burst = plan.named("drop")[1]
    assert burst.value == 1.0 and burst.start_s == 0.5 and burst.duration_s == 0.02
    assert not burst.active(499_999_999) and burst.active(500_000_000)
    assert burst.active(519_999_999) and not burst.active(520_000_000)
    assert plan.named("emcy")[0].value == 0x2310
    assert plan.named("hbstop")[0].value == "encoder"
    assert plan.named("drop")[0].active(0) and plan.named("drop")[0].active(10**12)


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ("bogus=1", "unknown fault 'bogus'"),
        ("drop=2", "probability"),
        ("drop", "needs a value"),
        ("delay=0", "1..1000"),
        ("freeze=knee", "link or motor"),
        ("emcy=0x2310", "needs a time"),
        ("emcy=nope@1", "error code"),
        ("load=2@1+0.5", "takes @T only"),
        ("wall=45", "DEG:STIFFNESS"),
        ("wall=45:1000@-1", "must be ≥ 0"),
        ("drop=0.1@-1", "≥ 0"),
        ("drop=0.1@1+0", "> 0"),
        ("rxerror=1@1", "takes no value"),
        ("seed=x", "whole number"),
        ("noise=nan", "finite"),
    ],
)
def test_bad_specs_are_refused_with_the_item_named(spec: str, words: str) -> None:
    with pytest.raises(InjectionSpecError, match=None) as exc:
        parse_plan(spec)
    assert words in str(exc.value) and spec.split("@")[0].split("=")[0] in str(exc.value)


def test_config_validates_the_spec_and_names_the_key() -> None:
    with pytest.raises(ConfigError, match=r"faults\.spec: 'drop=7': drop is a probability"):
        config(**{"faults.spec": "drop=7"})
    assert config(**{"faults.spec": "drop=0.1"}).faults.spec == "drop=0.1"


def test_each_command_refuses_the_faults_of_another_side() -> None:
    plan = parse_plan("wall=45:100,drop=0.1,enobufs=0.1")
    with pytest.raises(UsageError, match=r"'drop=0.1' belongs to emulate.*'enobufs=0.1' belongs"):
        plan.check_sides((Side.PLANT,), "sea-hil sim")
    plan.check_sides(tuple(Side), "in process")  # demo and tests apply all of them


def test_a_spec_wall_replaces_the_plant_wall() -> None:
    cfg = config(**{"faults.spec": "wall=30:2500", "plant.wall.position_deg": 60.0})
    p = build.sea_params(cfg)
    assert p.wall_position_rad == pytest.approx(math.radians(30.0))
    assert p.wall_stiffness_nm_per_rad == 2500.0


def test_a_load_change_is_a_jump_in_gravity_and_inertia() -> None:
    base = config(**{"scenario.duration_s": 2.5})
    sudden = config(**{"scenario.duration_s": 2.5, "faults.spec": "load=3@1"})
    assert isinstance(build.make_model(sudden), ScheduledSeaModel)
    a, b = traced_sim(base), traced_sim(sudden)
    assert [r.q_rad for r in a.records[:1000]] == [r.q_rad for r in b.records[:1000]]
    # at 1 s the link holds 90°: double the load sags it, the L1 loop pulls it back
    sag = min(r.q_rad for r in b.records[1000:]) - math.pi / 2
    assert math.radians(-15.0) < sag < math.radians(-0.5)
    assert abs(b.metrics()["static_error_deg"]) < 1.0
    assert b.metrics()["faults"] == [] and not any(
        r.safe.status.collision and r.safe.status.collision.contacts for r in b.records
    )


def test_a_load_change_over_can_is_the_sims_bit_for_bit() -> None:
    case = MatrixCase("load", "load=0.75@0.4", "completed", "",
                      overrides=(("scenario.duration_s", 0.8),))
    r = run_case(case, "safety-load-can")
    assert r.ok
    assert r.digest == simulate(case_config(case)).digest


def test_the_config_carries_the_plan_parsed_once() -> None:
    cfg = config(**{"faults.spec": "drop=0.1,seed=3"})
    plan = cfg.faults.plan
    assert plan is cfg.faults.plan and plan.seed == 3 and plan.named("drop")[0].number == 0.1
    assert "plan" not in to_dict(cfg)["faults"]  # not a key of the file, nor of `config check`
