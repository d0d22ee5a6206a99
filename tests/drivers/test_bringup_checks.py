"""Bring-up checks of the device objects: identity 0x1018, rated torque, cycle-time objects."""

from __future__ import annotations

import pytest
from drivers_harness import FakeDrivePlant, FakeEncoderPlant, Lockstep

from drivers.cia301 import BusSdoClient
from drivers.cia301.identity import ExpectedIdentity
from drivers.cia402 import DriveSetup, EmulatedDrive, Obj, configure_drive, load_od
from drivers.cia402.bringup import interpolation_period
from drivers.cia406 import EmulatedEncoder, EncoderSetup, configure_encoder
from drivers.cia406 import load_od as encoder_od
from drivers.errors import NodeError


def drive_client(open_bus, drive: EmulatedDrive) -> BusSdoClient:  # type: ignore[no-untyped-def]
    loop = Lockstep(open_bus("host"), open_bus("device"), [drive], [])
    loop.boot()
    return BusSdoClient(loop.host_bus, 1, load_od(1), on_idle=loop.idle, clock_ns=loop.clock_ns)


@pytest.mark.parametrize(
    ("period_us", "expected"),
    [
        (1000, (1, -3)),
        (500, (5, -4)),
        (2500, (25, -4)),
        (100, (1, -4)),
        (10_000, (1, -2)),
        (125, (125, -6)),
        (255_000_000, (255, 0)),
    ],
)
def test_interpolation_period(period_us: int, expected: tuple[int, int]) -> None:
    assert interpolation_period(period_us) == expected


def test_interpolation_period_refuses_what_0x60c2_cannot_say() -> None:
    with pytest.raises(ValueError, match="0x60C2"):
        interpolation_period(256_000_000)


def test_bring_up_writes_the_cycle_objects_and_reads_them_back(open_bus) -> None:  # type: ignore[no-untyped-def]
    drive = EmulatedDrive(FakeDrivePlant())
    setup = DriveSetup(cycle_period_us=2000, max_current_permille=1500, quick_stop_option=6)
    configure_drive(drive_client(open_bus, drive), setup)
    store = drive.store
    assert store.get_int(Obj.CYCLE_PERIOD) == 2000
    assert (
        store.get_int(Obj.INTERPOLATION_PERIOD, 1),
        store.get_int(Obj.INTERPOLATION_PERIOD, 2),
    ) == (2, -3)
    assert store.get_int(Obj.QUICK_STOP_OPTION) == 6
    assert store.get_int(Obj.MAX_TORQUE) == 1500  # = max current unless given


def test_identity_mismatch_names_expected_and_found(open_bus) -> None:  # type: ignore[no-untyped-def]
    drive = EmulatedDrive(FakeDrivePlant())
    expected = ExpectedIdentity(vendor_id=0x000001A2, product_code=0x5EA1, revision=0x00020000)
    with pytest.raises(NodeError) as refused:
        configure_drive(drive_client(open_bus, drive), DriveSetup(expected_identity=expected))
    message = str(refused.value)
    assert "vendor-ID 0x1018:01 expected 0x000001A2, found 0x00000000" in message
    assert "revision 0x1018:03 expected 0x00020000, found 0x00010000" in message
    assert "product code" not in message  # that one matches
    assert drive.store.get_int(Obj.MODES_OF_OPERATION) == 0  # refused before any write


def test_identity_match_passes(open_bus) -> None:  # type: ignore[no-untyped-def]
    drive = EmulatedDrive(FakeDrivePlant())
    expected = ExpectedIdentity(vendor_id=0, product_code=0x5EA1)
    identity = configure_drive(
        drive_client(open_bus, drive), DriveSetup(expected_identity=expected)
    )
    assert identity.revision == 0x00010000


def test_rated_torque_against_the_torque_constant(open_bus) -> None:  # type: ignore[no-untyped-def]
    drive = EmulatedDrive(FakeDrivePlant(), rated_torque_mnm=50_000)  # 0.05 N·m/‰
    client = drive_client(open_bus, drive)
    configure_drive(client, DriveSetup(torque_constant_nm_per_permille=0.0502))  # within 1 %
    with pytest.raises(NodeError, match=r"0x6076 = 50000 mN·m .* 0x6075 = 10000 mA.*mis-scaled"):
        configure_drive(client, DriveSetup(torque_constant_nm_per_permille=0.094))


def test_encoder_identity_is_checked_too(open_bus) -> None:  # type: ignore[no-untyped-def]
    encoder = EmulatedEncoder(FakeEncoderPlant())
    loop = Lockstep(open_bus("host"), open_bus("device"), [encoder], [])
    loop.boot()
    client = BusSdoClient(
        loop.host_bus, 2, encoder_od(2), on_idle=loop.idle, clock_ns=loop.clock_ns
    )
    setup = EncoderSetup(expected_identity=ExpectedIdentity(product_code=0x5EA1))
    with pytest.raises(
        NodeError, match="product code 0x1018:02 expected 0x00005EA1, found 0x00005EA2"
    ):
        configure_encoder(client, setup)
