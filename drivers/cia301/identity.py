"""The identity a configuration expects of a node (0x1018), checked before it is enabled."""

from __future__ import annotations

from dataclasses import dataclass

from drivers.cia301.bringup import DeviceIdentity
from drivers.errors import NodeError


@dataclass(frozen=True, slots=True)
class ExpectedIdentity:
    """0x1018 sub 1..3 a node must report; None: any value."""

    vendor_id: int | None = None
    product_code: int | None = None
    revision: int | None = None


def check_identity(node_id: int, found: DeviceIdentity, expected: ExpectedIdentity | None) -> None:
    """Raise ``NodeError`` naming every field of 0x1018 that differs from ``expected``."""
    if expected is None:
        return
    pairs = (
        ("vendor-ID 0x1018:01", expected.vendor_id, found.vendor_id),
        ("product code 0x1018:02", expected.product_code, found.product_code),
        ("revision 0x1018:03", expected.revision, found.revision),
    )
    wrong = [
        f"{name} expected 0x{want:08X}, found " + ("none" if got is None else f"0x{got:08X}")
        for name, want, got in pairs
        if want is not None and got != want
    ]
    if wrong:
        raise NodeError(f"node {node_id}: not the configured device: " + "; ".join(wrong))
