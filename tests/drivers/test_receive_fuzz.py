"""Arbitrary frames never raise out of a receive path; each lands in one stats bucket."""

from __future__ import annotations

import can
from drivers_harness import FakeDrivePlant, FakeEncoderPlant
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.cia301.nmt import NmtCommand, make_nmt
from drivers.cia402 import DriveHost, EmulatedDrive
from drivers.cia406 import EmulatedEncoder, EncoderHost

# ids concentrated on our nodes' COB-IDs, plus anything 11- or 29-bit
NODE_IDS = st.sampled_from(
    [0x000, 0x080, 0x081, 0x082, 0x181, 0x182, 0x201, 0x281, 0x581, 0x601, 0x602, 0x701, 0x702,
     0x77F, 0x381, 0x7FF]
)  # fmt: skip
FRAMES = st.builds(
    lambda ident, extended, data, remote, error: can.Message(
        arbitration_id=ident if not extended else ident | 0x800,
        is_extended_id=extended,
        data=data,
        is_remote_frame=remote,
        is_error_frame=error,
        check=False,
    ),
    st.one_of(NODE_IDS, st.integers(0, 0x7FF)),
    st.booleans(),
    st.binary(min_size=0, max_size=8),
    st.booleans(),
    st.booleans(),
)


@settings(max_examples=400, deadline=None)
@given(st.lists(FRAMES, min_size=1, max_size=20))
def test_host_receive_never_raises(frames: list[can.Message]) -> None:
    drive, encoder = DriveHost(), EncoderHost()
    for k, msg in enumerate(frames):
        drive.receive(msg, k)
        encoder.receive(msg, k)
        drive.step(k)
        drive.make_rpdo(float(k))
    for host in (drive, encoder):
        assert host.stats.total == len(frames)
        assert host.stats.internal_errors == 0


@settings(max_examples=300, deadline=None)
@given(st.lists(FRAMES, min_size=1, max_size=20), st.booleans())
def test_device_receive_never_raises(frames: list[can.Message], operational: bool) -> None:
    drive = EmulatedDrive(FakeDrivePlant(theta_rad=1e12, omega_rad_s=-1e30))
    encoder = EmulatedEncoder(FakeEncoderPlant(q_rad=float("nan")))
    for device in (drive, encoder):
        device.boot(0)
        if operational:
            device.receive(make_nmt(NmtCommand.START, 0), 0)
        device.stats.accepted = 0
    for k, msg in enumerate(frames):
        for device in (drive, encoder):
            out = device.receive(msg, k)
            out += device.tick(k * 1_000_000)
            assert all(0 <= len(m.data) <= 8 for m in out)
    for device in (drive, encoder):
        assert device.stats.total == len(frames)
        assert device.stats.internal_errors == 0


def test_buckets() -> None:
    host = DriveHost()

    def msg(ident: int, data: bytes = b"", **kw: bool) -> can.Message:
        return can.Message(arbitration_id=ident, data=data, is_extended_id=False, **kw)

    host.receive(msg(0x181, bytes(8)), 0)  # TPDO1
    host.receive(msg(0x181, bytes(7)), 0)  # wrong length
    host.receive(msg(0x181, is_remote_frame=True), 0)  # RTR
    host.receive(msg(0x381, bytes(8)), 0)  # our node, TPDO3 not used
    host.receive(msg(0x182, bytes(8)), 0)  # the encoder's TPDO
    host.receive(can.Message(arbitration_id=0x181, data=bytes(8), is_extended_id=True), 0)
    host.receive(msg(0x000, is_error_frame=True), 0)
    host.receive(msg(0x701, b"\x33"), 0)  # no such NMT state
    stats = host.stats
    assert (stats.accepted, stats.malformed, stats.unknown, stats.foreign, stats.bus_errors) == (
        1, 3, 1, 2, 1,
    )  # fmt: skip
