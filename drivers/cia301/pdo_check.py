"""Check, at import time, that a PDO layout read from the EDS is the one a codec expects."""

from __future__ import annotations

from canopen.objectdictionary import ObjectDictionary

from drivers.cia301.pdo_map import PdoLayout, pdo_layout
from drivers.errors import EdsError


def expect_layout(
    od: ObjectDictionary, comm_index: int, objects: tuple[tuple[int, int], ...], source: str
) -> PdoLayout:
    """The layout of PDO ``comm_index``; ``EdsError`` unless it maps exactly ``objects``."""
    layout = pdo_layout(od, comm_index, source)
    if layout.indices != objects:
        found = ", ".join(f"0x{i:04X}:{s:02X}" for i, s in layout.indices)
        raise EdsError(f"{source}: PDO 0x{comm_index:04X} maps [{found}], codec expects "
                          + ", ".join(f"0x{i:04X}:{s:02X}" for i, s in objects))
    return layout
