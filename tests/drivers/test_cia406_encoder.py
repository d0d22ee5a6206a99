"""The CiA 406 link encoder: emulated device frames, host decoding, bring-up exchange."""

from __future__ import annotations

import math

import can
import pytest
from drivers_harness import FakeEncoderPlant, Lockstep, written

from drivers.cia301 import BusSdoClient, NmtCommand, make_nmt, make_sync, send_nmt
from drivers.cia406 import EmulatedEncoder, EncoderHost, EncoderSetup, configure_encoder, load_od
from drivers.errors import NodeError


def hexes(frames: list[can.Message]) -> list[tuple[int, str]]:
    return [(m.arbitration_id, bytes(m.data).hex(" ")) for m in frames]


def test_encoder_samples_at_sync_with_its_resolution() -> None:
    plant = FakeEncoderPlant(q_rad=math.pi, q_dot_rad_s=-math.pi / 2)
    encoder = EmulatedEncoder(plant)
    assert hexes(encoder.boot(0)) == [(0x702, "00")]
    assert encoder.receive(make_sync(), 0) == []  # pre-operational: no PDO
    encoder.receive(make_nmt(NmtCommand.START, 2), 0)
    # 2^19 per rev: half a turn = 0x00040000, -quarter turn/s = -0x00020000
    assert hexes(encoder.receive(make_sync(), 1)) == [(0x182, "00 00 04 00 00 00 fe ff")]
    request = can.Message(arbitration_id=0x602, is_extended_id=False,
                          data=bytes.fromhex("23 01 60 00 00 10 00 00"))  # fmt: skip
    assert hexes(encoder.receive(request, 2)) == [(0x582, "60 01 60 00 00 00 00 00")]
    assert hexes(encoder.receive(make_sync(), 3)) == [(0x182, "00 08 00 00 00 fc ff ff")]


def test_encoder_fault_reaches_the_host_by_name() -> None:
    encoder, host = EmulatedEncoder(FakeEncoderPlant()), EncoderHost()
    encoder.boot(0)
    (emcy,) = encoder.inject_fault(0x7300, 5)
    assert (emcy.arbitration_id, bytes(emcy.data).hex(" ")) == (0x082, "00 73 21 00 00 00 00 00")
    host.receive(emcy, 5)
    assert host.last_fault is not None and host.last_fault.name == "sensor"
    assert host.last_fault.t_ns == 5


ENCODER_BRING_UP = [
    ("40 00 10 00 00 00 00 00", "43 00 10 00 96 01 02 00"),  # CiA 406, multi-turn absolute
    ("40 08 10 00 00 00 00 00", "41 08 10 00 22 00 00 00"),  # 34-byte name, segmented
    ("60 00 00 00 00 00 00 00", "00 73 65 61 2d 68 69 6c"),
    ("70 00 00 00 00 00 00 00", "10 20 53 45 41 20 6c 69"),
    ("60 00 00 00 00 00 00 00", "00 6e 6b 20 65 6e 63 6f"),
    ("70 00 00 00 00 00 00 00", "10 64 65 72 20 28 43 69"),
    ("60 00 00 00 00 00 00 00", "03 41 20 34 30 36 29 00"),
    ("40 18 10 01 00 00 00 00", "43 18 10 01 00 00 00 00"),
    ("40 18 10 02 00 00 00 00", "43 18 10 02 a2 5e 00 00"),
    ("40 18 10 03 00 00 00 00", "43 18 10 03 00 00 01 00"),
    ("40 18 10 04 00 00 00 00", "43 18 10 04 01 00 00 00"),
    ("40 01 65 00 00 00 00 00", "43 01 65 00 00 00 08 00"),  # physical resolution 2^19
    *written("23 00 18 01 82 01 00 80"),  # TPDO1 invalid
    *written("2f 00 1a 00 00 00 00 00"),
    *written("23 00 1a 01 20 00 04 60"),  # 0x6004 i32
    *written("23 00 1a 02 20 01 30 60"),  # 0x6030:01 i32
    *written("2f 00 1a 00 02 00 00 00"),
    *written("2f 00 18 02 01 00 00 00"),
    *written("23 00 18 01 82 01 00 00"),  # TPDO1 valid
    *written("2b 00 60 00 04 00 00 00"),  # operating parameters: scaling on
    *written("23 01 60 00 00 00 08 00"),  # 2^19 increments per rev
    *written("2b 17 10 00 0a 00 00 00"),  # heartbeat 10 ms
    ("40 00 65 00 00 00 00 00", "4b 00 65 00 04 00 00 00"),  # operating status: scaling
    ("40 02 60 00 00 00 00 00", "43 02 60 00 00 00 00 80"),  # 2^19 × 4096 revolutions
]


def test_encoder_bring_up_exchange_and_start(open_bus) -> None:  # type: ignore[no-untyped-def]
    host_bus, device_bus, sniffer = open_bus("host"), open_bus("device"), open_bus("sniffer")
    encoder = EmulatedEncoder(FakeEncoderPlant(), increments_per_rev=1000)
    loop = Lockstep(host_bus, device_bus, [encoder], [])
    loop.boot()
    client = BusSdoClient(host_bus, 2, load_od(2), on_idle=loop.idle, clock_ns=loop.clock_ns)
    identity = configure_encoder(client, EncoderSetup())
    assert identity.profile == 406 and identity.name == "sea-hil SEA link encoder (CiA 406)"
    send_nmt(host_bus, NmtCommand.START, 2)
    frames = [(m.arbitration_id, bytes(m.data).hex(" ")) for m in
              iter(lambda: sniffer.recv(timeout=0), None)]  # fmt: skip
    expected = [(0x702, "00")]
    for request, response in ENCODER_BRING_UP:
        expected += [(0x602, request), (0x582, response)]
    assert [f for f in frames if f[0] != 0x702 or f == (0x702, "00")][: len(expected)] == expected
    assert frames[-1] == (0x000, "01 02")


def started_encoder(q_rad: float = math.pi / 2, **kwargs: int | bool) -> EmulatedEncoder:
    encoder = EmulatedEncoder(FakeEncoderPlant(q_rad=q_rad, q_dot_rad_s=math.pi), **kwargs)  # type: ignore[arg-type]
    encoder.boot(0)
    encoder.receive(make_nmt(NmtCommand.START, 2), 0)
    return encoder


def sample(encoder: EmulatedEncoder) -> tuple[int, int]:
    (tpdo,) = encoder.receive(make_sync(), 1)
    data = bytes(tpdo.data)
    return int.from_bytes(data[:4], "little", signed=True), int.from_bytes(
        data[4:], "little", signed=True
    )


def write(encoder: EmulatedEncoder, index: int, value: int) -> None:
    size = 2 if index == 0x6000 else 4
    encoder.store.write_raw(index, 0, value.to_bytes(size, "little", signed=index == 0x6003))


def test_operating_parameters_direction_and_scaling() -> None:
    encoder = started_encoder(resolution=1 << 20)
    assert sample(encoder) == (1 << 17, 1 << 18)  # factory: scaling on, 0x6001 = 2^19
    assert encoder.store.get_int(0x6500) == 0x0004
    assert encoder.store.get_int(0x6002) == (1 << 19) * 4096
    write(encoder, 0x6000, 0x0005)  # code sequence inverted
    assert sample(encoder) == (-(1 << 17), -(1 << 18))
    assert encoder.store.get_int(0x6500) == 0x0005
    write(encoder, 0x6000, 0x0000)  # scaling off: the physical resolution 0x6501 = 2^20
    assert sample(encoder) == (1 << 18, 1 << 19)
    write(encoder, 0x6001, 1000)  # no effect without the scaling bit
    assert sample(encoder) == (1 << 18, 1 << 19)
    write(encoder, 0x6000, 0x0004)
    assert sample(encoder) == (250, 500)
    assert encoder.store.get_int(0x6002) == 1000 * 4096


def test_encoder_refuses_unsupported_parameters_and_resolutions() -> None:
    encoder = started_encoder()
    for index, value, code in [
        (0x6000, 0x0002, 0x06090030),  # commissioning diagnostics: not supported
        (0x6000, 0x0008, 0x06090031),  # beyond the EDS range
        (0x6001, (1 << 19) + 1, 0x06090031),  # above 0x6501
        (0x6001, 0, 0x06090032),
    ]:
        request = bytes((0x2B if index == 0x6000 else 0x23, index & 0xFF, index >> 8, 0))
        request += value.to_bytes(4, "little")
        msg = can.Message(arbitration_id=0x602, is_extended_id=False, data=request)
        (response,) = encoder.receive(msg, 1)
        assert response.data[0] == 0x80 and int.from_bytes(response.data[4:], "little") == code
    assert sample(encoder)[0] == 1 << 17  # unchanged


def test_preset_sets_the_present_position() -> None:
    encoder = started_encoder(q_rad=math.pi / 2)
    write(encoder, 0x6003, -1000)
    assert sample(encoder)[0] == -1000
    encoder.plant.q_rad = math.pi  # type: ignore[attr-defined]
    assert sample(encoder)[0] == -1000 + (1 << 18) - (1 << 17)
    write(encoder, 0x6000, 0x0004)  # new operating parameters clear the preset
    assert sample(encoder)[0] == 1 << 18


def test_reversed_mounting_is_undone_by_the_direction_bit_at_bring_up(open_bus) -> None:  # type: ignore[no-untyped-def]
    host_bus, device_bus = open_bus("host"), open_bus("device")
    encoder = EmulatedEncoder(FakeEncoderPlant(q_rad=0.5), mounted_inverted=True)
    loop = Lockstep(host_bus, device_bus, [encoder], [])
    loop.boot()
    client = BusSdoClient(host_bus, 2, load_od(2), on_idle=loop.idle, clock_ns=loop.clock_ns)
    assert encoder.inverted
    configure_encoder(client, EncoderSetup(invert_direction=True, preset_increments=123))
    assert not encoder.inverted and encoder.store.get_int(0x6003) == 123
    encoder.receive(make_nmt(NmtCommand.START, 2), 0)
    assert sample(encoder)[0] == 123  # the link zero set by the preset


def test_encoder_bring_up_refuses_a_coarser_encoder(open_bus) -> None:  # type: ignore[no-untyped-def]
    host_bus, device_bus = open_bus("host"), open_bus("device")
    encoder = EmulatedEncoder(FakeEncoderPlant(), increments_per_rev=1 << 12, resolution=1 << 12)
    loop = Lockstep(host_bus, device_bus, [encoder], [])
    loop.boot()
    client = BusSdoClient(host_bus, 2, load_od(2), on_idle=loop.idle, clock_ns=loop.clock_ns)
    with pytest.raises(NodeError, match=r"resolves 4096 increments .*0x6501.* 524288"):
        configure_encoder(client, EncoderSetup())
