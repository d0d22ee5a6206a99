"""Check, at import time, that a planned PDO layout is the mapping our own EDS ships.

The emulated devices serve their EDS's default mapping (``pdo_layouts``); the hosts plan
theirs from the objects they want (``plan_pdos``). For our EDS files the two must agree.
"""

from __future__ import annotations

from canopen.objectdictionary import ObjectDictionary

from drivers.cia301.pdo_map import PdoLayout, pdo_layout
from drivers.errors import EdsError


def expect_default(od: ObjectDictionary, planned: PdoLayout, source: str) -> PdoLayout:
    """``planned``; ``EdsError`` unless the EDS's default mapping of its slot is the same."""
    default = pdo_layout(od, planned.comm_index, source)
    if default != planned:
        found = ", ".join(f"0x{i:04X}:{s:02X}" for i, s in default.indices)
        wanted = ", ".join(f"0x{i:04X}:{s:02X}" for i, s in planned.indices)
        raise EdsError(f"{source}: PDO 0x{planned.comm_index:04X} maps [{found}] "
                       f"(type {default.transmission_type}), the host plans [{wanted}] "
                       f"(type {planned.transmission_type})")  # fmt: skip
    return planned
