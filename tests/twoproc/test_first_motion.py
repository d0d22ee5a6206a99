"""Safe first motion as an operator meets it: ``sea-hil emulate`` with the link resting at 40°
(its brake holds it until enabled), ``sea-hil run`` of the 0 → 90° step; the MCAP log shows
the hold, the limited approach and then ``sim``'s step from 0°. A reference beyond a soft
limit is clamped. (In-process twins: tests/runtime/test_first_motion.py.)"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sea_hil.approach import hold_bound_rad
from sea_hil.config import load_config, override
from sea_hil.report.log import load_run
from sea_hil.sim import simulate

from .conftest import IN_VM, Backend, write_config

# The host tiers run these on udp_multicast; under TCG their multi-second runs (and, for
# --no-rt, real time) would take minutes each and add nothing to the VM core set.
pytestmark = pytest.mark.vm_heavy

DURATION_S = 0.5 if IN_VM else 1.0
SPEED_DPS, ACCEL_DPS2, DWELL_S = 45.0, 90.0, 0.3
APPROACH = (f"approach:\n  speed_dps: {SPEED_DPS}\n  accel_dps2: {ACCEL_DPS2}\n"
            f"  dwell_s: {DWELL_S}\n")  # fmt: skip
T = 1e-3


def test_link_at_40_holds_approaches_and_steps_like_sim(backend: Backend, tmp_path: Path) -> None:
    emu_cfg = write_config(tmp_path, "plant:\n  initial_position_deg: 40.0\n")
    emu = backend.emulate("--lockstep", "--config", emu_cfg)
    run_cfg = tmp_path / "run.yaml"
    run_cfg.write_text(APPROACH)
    log = tmp_path / "run.mcap"
    done = backend.sea_hil("run", "--bus", backend.bus, "--lockstep", "--controller", "rrc",
                           "--duration", str(DURATION_S), "--config", str(run_cfg),
                           "--out", str(log), "--json")  # fmt: skip
    emu.stop()
    assert done.returncode == 0, done.stdout + done.stderr
    states = load_run(log).states
    phases = [s["phase"] for s in states]
    assert [p for i, p in enumerate(phases) if i == 0 or phases[i - 1] != p] == [
        "hold", "approach", "settle", "scenario"]
    q0 = math.radians(40.0)
    cfg = load_config(None)
    bound = hold_bound_rad(cfg.plant.gravity_torque_nm, cfg.plant.spring_stiffness_nm_per_rad, q0)
    hold = [s for s in states if s["phase"] == "hold"]
    assert len(hold) == round(DWELL_S / T)
    assert max(abs(s["q_rad"] - q0) for s in hold) < bound  # 0.26°: the link holds at enable
    qd = np.array([s["q_d_rad"] for s in states if s["phase"] != "scenario"])
    v = np.diff(qd) / T
    assert np.abs(v).max() <= math.radians(SPEED_DPS) * (1 + 1e-6)
    assert np.abs(np.diff(v) / T).max() <= math.radians(ACCEL_DPS2) * (1 + 1e-6)
    run = json.loads(done.stdout)
    sim = simulate(override(cfg, "t", **{"controller.kind": "rrc",
                                         "scenario.duration_s": DURATION_S})).metrics()
    assert run["cycles"] == sim["cycles"]
    assert abs(run["static_error_deg"] - sim["static_error_deg"]) < 0.05
    assert abs(run["t50_s"] - sim["t50_s"]) < 0.005
    assert run["approach_s"] == phases.index("scenario") * T


def test_reference_beyond_a_soft_limit_is_clamped(backend: Backend, tmp_path: Path) -> None:
    emu = backend.emulate("--lockstep")
    log = tmp_path / "clamp.mcap"
    done = backend.sea_hil("run", "--bus", backend.bus, "--lockstep", "--controller", "rrc",
                           "--trajectory", "step:150", "--duration", "0.3", "--out", str(log),
                           "--json")  # fmt: skip
    emu.stop()
    assert done.returncode == 0, done.stdout + done.stderr
    run = load_run(log)
    assert max(s["q_d_rad"] for s in run.states) == math.radians(130.0)
    texts = [e.text for e in run.events if "soft limit" in e.text]
    assert texts == ["reference beyond a soft limit: q_d clamped to 130.00°"]
