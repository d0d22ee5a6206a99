"""Helpers of the safety tests: configurations and wall scenarios."""

from __future__ import annotations

import math
from typing import Any

from helpers import config

from sea_hil.config import Config
from sea_hil.cycle import CycleRecord

WALL_DEG = 45.0
STIFFNESSES = (100.0, 1000.0, 5000.0)  # K_e, N·m/rad


def wall_config(kind: str, stiffness: float, duration_s: float = 3.0, **keys: Any) -> Config:
    """A 0 → 90° step into a wall at 45° (the acceptance scenario)."""
    return config(**{
        "controller.kind": kind,
        "plant.wall.position_deg": WALL_DEG,
        "plant.wall.stiffness_nm_per_rad": stiffness,
        "scenario.duration_s": duration_s,
        **keys,
    })


def first_contact(contact_torque_nm: list[float]) -> int:
    return next(k for k, c in enumerate(contact_torque_nm) if c > 0.0)


def sustained_contact_nm(contact_torque_nm: list[float], after_s: float = 0.3) -> float:
    """Peak contact torque from ``after_s`` after the first contact on (the impact excluded)."""
    k0 = first_contact(contact_torque_nm) + round(after_s / 1e-3)
    return max(contact_torque_nm[k0:], default=0.0)


def assert_current_within_limit(records: list[CycleRecord], limit: float) -> None:
    for r in records:
        i = r.safe.current_permille
        assert math.isfinite(i) and abs(i) <= limit, f"cycle {r.cycle}: {i} ‰"
