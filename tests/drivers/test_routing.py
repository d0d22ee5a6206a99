"""One routing rule for host and emulated nodes: every frame in exactly one bucket."""

from __future__ import annotations

import can
from drivers_harness import FakeEncoderPlant

from drivers.cia301.routing import Handler, route
from drivers.cia301.rx_stats import RxStats
from drivers.cia406 import EmulatedEncoder


def frame(ident: int, data: bytes = b"", *, extended: bool = False, **kw: bool) -> can.Message:
    return can.Message(arbitration_id=ident, data=data, is_extended_id=extended, **kw)


def test_route_sorts_each_frame_into_one_bucket() -> None:
    seen: list[tuple[bytes, int]] = []

    def take(data: bytes | bytearray, t_ns: int) -> bool:
        seen.append((bytes(data), t_ns))
        return len(data) == 2

    def explode(data: bytes | bytearray, t_ns: int) -> bool:
        raise KeyError("a decoder bug")

    routes: dict[int, Handler] = {0x185: take, 0x285: explode}
    stats = RxStats()
    for msg in (
        frame(0x185, b"\x01\x02"),  # accepted
        frame(0x185, b"\x01"),  # malformed (handler says no)
        frame(0x185, is_remote_frame=True),  # malformed (RTR)
        frame(0x385, b"\x00"),  # unknown: node 5's id, no handler
        frame(0x186, b"\x00"),  # foreign: another node
        frame(0x185, b"\x01\x02", extended=True),  # foreign: 29-bit
        frame(0x000, is_error_frame=True),  # bus error
        frame(0x285, b"\x00"),  # internal error, counted, not raised
    ):
        route(msg, 7, stats, 5, routes.get)
    assert seen == [(b"\x01\x02", 7), (b"\x01", 7)]
    assert (
        stats.accepted, stats.malformed, stats.unknown, stats.foreign, stats.bus_errors,
        stats.internal_errors,
    ) == (1, 2, 1, 2, 1, 1)  # fmt: skip
    assert stats.total == 8


def test_a_device_uses_the_same_rule() -> None:
    encoder = EmulatedEncoder(FakeEncoderPlant())
    encoder.receive(frame(0x602, bytes(8)), 0)  # powered off: hears nothing
    encoder.boot(0)
    encoder.receive(frame(0x382, bytes(8)), 0)  # our id, not a service it takes here
    encoder.receive(frame(0x602, bytes(7)), 0)  # SDO of the wrong length
    encoder.receive(frame(0x000, b"\x01\x02"), 0)  # NMT start node 2
    s = encoder.stats
    assert (s.foreign, s.unknown, s.malformed, s.accepted) == (1, 1, 1, 1)
