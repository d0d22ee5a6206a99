"""The CiA 406 link encoder: emulated device frames, host decoding, bring-up exchange."""

from __future__ import annotations

import math

import can
from drivers_harness import FakeEncoderPlant, Lockstep, written

from drivers.cia301 import BusSdoClient, NmtCommand, make_nmt, make_sync, send_nmt
from drivers.cia406 import EmulatedEncoder, EncoderHost, EncoderSetup, configure_encoder, load_od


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
