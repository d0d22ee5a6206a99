"""Scripted SDO exchanges, byte-exact (expected frames written from CiA 301 §7.2.4.3)."""

from __future__ import annotations

import can
import pytest
from drivers_harness import FakeDrivePlant, Lockstep, written

from drivers.cia301.bus_sdo import BusSdoClient
from drivers.cia301.sdo_client import SdoDownload, SdoProtocolError, SdoUpload
from drivers.cia301.sdo_codec import AbortCode, SdoAborted
from drivers.cia301.sdo_server import SdoServer
from drivers.cia402 import DriveHost, DriveSetup, EmulatedDrive, configure_drive, load_od
from drivers.errors import NodeTimeout


def h(text: str) -> bytes:
    return bytes.fromhex(text)


def run_client(transfer: SdoUpload | SdoDownload, script: list[tuple[str, str]]) -> None:
    """Drive a client transfer through ``(request, response)`` pairs, checking each request."""
    request: bytes | None = transfer.request()
    for expected_request, response in script:
        assert request is not None and request.hex(" ") == expected_request
        request = transfer.on_response(h(response))
    assert request is None and transfer.done


# --- client transfers against scripted servers ---------------------------------------------


def test_expedited_upload() -> None:
    transfer = SdoUpload(0x1000, 0)
    run_client(transfer, [("40 00 10 00 00 00 00 00", "43 00 10 00 92 01 02 00")])
    assert transfer.data == h("92 01 02 00")
    transfer = SdoUpload(0x6061, 0)
    run_client(transfer, [("40 61 60 00 00 00 00 00", "4f 61 60 00 0a 00 00 00")])
    assert transfer.data == h("0a")


def test_segmented_upload() -> None:
    transfer = SdoUpload(0x1008, 0)
    run_client(
        transfer,
        [
            ("40 08 10 00 00 00 00 00", "41 08 10 00 0a 00 00 00"),
            ("60 00 00 00 00 00 00 00", "00 53 45 41 20 64 72 69"),
            ("70 00 00 00 00 00 00 00", "19 76 65 20 00 00 00 00"),
        ],
    )
    assert transfer.data == b"SEA drive "


def test_expedited_and_segmented_download() -> None:
    run_client(
        SdoDownload(0x1016, 1, h("32 00 7f 00")),
        [("23 16 10 01 32 00 7f 00", "60 16 10 01 00 00 00 00")],
    )
    run_client(
        SdoDownload(0x6007, 0, h("03 00")), [("2b 07 60 00 03 00 00 00", "60 07 60 00 00 00 00 00")]
    )
    run_client(
        SdoDownload(0x2000, 0, b"0123456789"),
        [
            ("21 00 20 00 0a 00 00 00", "60 00 20 00 00 00 00 00"),
            ("00 30 31 32 33 34 35 36", "20 00 00 00 00 00 00 00"),
            ("19 37 38 39 00 00 00 00", "30 00 00 00 00 00 00 00"),
        ],
    )


def test_client_reports_abort_and_protocol_errors() -> None:
    transfer = SdoUpload(0x1000, 0)
    transfer.request()
    with pytest.raises(SdoAborted) as aborted:
        transfer.on_response(h("80 00 10 00 00 00 02 06"))
    assert aborted.value.code == AbortCode.NO_OBJECT
    assert "object does not exist" in str(aborted.value)

    transfer = SdoUpload(0x1008, 0)
    transfer.request()
    transfer.on_response(h("41 08 10 00 0a 00 00 00"))
    with pytest.raises(SdoProtocolError) as bad_toggle:
        transfer.on_response(h("10 53 45 41 20 64 72 69"))  # toggle set on the first segment
    assert transfer.abort_request(bad_toggle.value.code).hex(" ") == "80 08 10 00 00 00 03 05"

    transfer = SdoUpload(0x1000, 0)
    transfer.request()
    with pytest.raises(SdoProtocolError):
        transfer.on_response(h("43 01 10 00 00 00 00 00"))  # answer for another object


# --- our server against scripted clients ---------------------------------------------------


class Blob:
    """Minimal object access for a server test: one DOMAIN at 0x2000:00."""

    def __init__(self) -> None:
        self.data = b""

    def read_raw(self, index: int, subindex: int) -> bytes:
        if (index, subindex) != (0x2000, 0):
            raise SdoAborted(AbortCode.NO_OBJECT, index, subindex)
        return self.data

    def write_raw(self, index: int, subindex: int, data: bytes) -> None:
        if (index, subindex) != (0x2000, 0):
            raise SdoAborted(AbortCode.NO_OBJECT, index, subindex)
        self.data = data


def serve(server: SdoServer, script: list[tuple[str, str | None]]) -> None:
    for request, response in script:
        answer = server.handle(h(request))
        assert (answer.hex(" ") if answer is not None else None) == response


def test_server_segmented_download_and_upload() -> None:
    blob = Blob()
    server = SdoServer(blob)
    serve(
        server,
        [
            ("21 00 20 00 0a 00 00 00", "60 00 20 00 00 00 00 00"),
            ("00 30 31 32 33 34 35 36", "20 00 00 00 00 00 00 00"),
            ("19 37 38 39 00 00 00 00", "30 00 00 00 00 00 00 00"),
        ],
    )
    assert blob.data == b"0123456789"
    serve(
        server,
        [
            ("40 00 20 00 00 00 00 00", "41 00 20 00 0a 00 00 00"),
            ("60 00 00 00 00 00 00 00", "00 30 31 32 33 34 35 36"),
            ("70 00 00 00 00 00 00 00", "19 37 38 39 00 00 00 00"),
        ],
    )


def test_server_protocol_errors() -> None:
    server = SdoServer(Blob())
    serve(
        server,
        [
            ("60 00 00 00 00 00 00 00", "80 00 00 00 01 00 04 05"),  # segment, no transfer
            ("c0 00 20 00 00 00 00 00", "80 00 20 00 01 00 04 05"),  # block download
            ("40 01 20 00 00 00 00 00", "80 01 20 00 00 00 02 06"),  # no such object
            ("21 00 20 00 0a 00 00 00", "60 00 20 00 00 00 00 00"),
            ("10 30 31 32 33 34 35 36", "80 00 20 00 00 00 03 05"),  # toggle not alternated
            ("80 00 20 00 00 00 04 05", None),  # abort from the client: no answer
            ("40 00 20", None),  # not 8 bytes: ignored
        ],
    )


def sdo(drive: EmulatedDrive, request: str) -> str:
    out = drive.receive(can.Message(arbitration_id=0x601, is_extended_id=False, data=h(request)), 0)
    answers = [m for m in out if m.arbitration_id == 0x581]
    assert len(answers) == 1
    return bytes(answers[0].data).hex(" ")


def test_drive_object_access_rules() -> None:
    drive = EmulatedDrive(FakeDrivePlant())
    drive.boot(0)
    cases = [
        ("23 00 10 00 00 00 00 00", "80 00 10 00 02 00 01 06"),  # 0x1000 is read-only
        ("40 00 30 00 00 00 00 00", "80 00 30 00 00 00 02 06"),  # no object 0x3000
        ("40 18 10 07 00 00 00 00", "80 18 10 07 11 00 09 06"),  # no sub-index 7
        ("23 73 60 00 e8 03 00 00", "80 73 60 00 12 00 07 06"),  # u16 written with 4 bytes
        ("2b 07 60 00 04 00 00 00", "80 07 60 00 31 00 09 06"),  # 0x6007 = 4 > high limit
        ("2f 60 60 00 04 00 00 00", "80 60 60 00 30 00 09 06"),  # mode 4 not supported
        ("2f 00 16 00 00 00 00 00", "80 00 16 00 22 00 00 08"),  # unmap a valid RPDO
        ("2f 00 18 02 fe 00 00 00", "80 00 18 02 31 00 09 06"),  # TPDO type 254 refused
        ("23 00 14 01 02 02 00 00", "80 00 14 01 30 00 09 06"),  # another COB-ID
        ("40 41 60 00 00 00 00 00", "4b 41 60 00 40 02 00 00"),  # statusword: SWITCH ON DIS.
        ("40 02 65 00 00 00 00 00", "43 02 65 00 00 02 00 00"),  # supported modes: CST
        ("40 8f 60 01 00 00 00 00", "43 8f 60 01 00 00 02 00"),  # 2^17 increments
    ]
    for request, response in cases:
        assert sdo(drive, request) == response, request
    # remapping with another object is refused when the mapping is re-enabled
    assert sdo(drive, "23 00 14 01 01 02 00 80") == "60 00 14 01 00 00 00 00"
    assert sdo(drive, "2f 00 16 00 00 00 00 00") == "60 00 16 00 00 00 00 00"
    assert sdo(drive, "23 00 16 01 10 00 41 60") == "60 00 16 01 00 00 00 00"
    assert sdo(drive, "2f 00 16 00 02 00 00 00") == "80 00 16 00 41 00 04 06"
    assert sdo(drive, "23 00 14 01 01 02 00 00") == "80 00 14 01 43 00 04 06"


# --- the whole drive bring-up, recorded on the bus ------------------------------------------

BRING_UP = [
    # identity: device type 0x00020192 (servo drive, CiA 402)
    ("40 00 10 00 00 00 00 00", "43 00 10 00 92 01 02 00"),
    # 0x1008, segmented: "sea-hil SEA drive (CiA 402 CST)" (31 bytes)
    ("40 08 10 00 00 00 00 00", "41 08 10 00 1f 00 00 00"),
    ("60 00 00 00 00 00 00 00", "00 73 65 61 2d 68 69 6c"),
    ("70 00 00 00 00 00 00 00", "10 20 53 45 41 20 64 72"),
    ("60 00 00 00 00 00 00 00", "00 69 76 65 20 28 43 69"),
    ("70 00 00 00 00 00 00 00", "10 41 20 34 30 32 20 43"),
    ("60 00 00 00 00 00 00 00", "09 53 54 29 00 00 00 00"),
    # 0x1018: vendor 0, product 0x5EA1, revision 0x00010000, serial 1
    ("40 18 10 01 00 00 00 00", "43 18 10 01 00 00 00 00"),
    ("40 18 10 02 00 00 00 00", "43 18 10 02 a1 5e 00 00"),
    ("40 18 10 03 00 00 00 00", "43 18 10 03 00 00 01 00"),
    ("40 18 10 04 00 00 00 00", "43 18 10 04 01 00 00 00"),
    # supported drive modes 0x6502: bit 9, cyclic synchronous torque
    ("40 02 65 00 00 00 00 00", "43 02 65 00 00 02 00 00"),
    # RPDO1: invalidate, unmap, map 0x6040 u16 + 0x6071 i16, count 2, type 1, validate
    *written("23 00 14 01 01 02 00 80"),
    *written("2f 00 16 00 00 00 00 00"),
    *written("23 00 16 01 10 00 40 60"),
    *written("23 00 16 02 10 00 71 60"),
    *written("2f 00 16 00 02 00 00 00"),
    *written("2f 00 14 02 01 00 00 00"),
    *written("23 00 14 01 01 02 00 00"),
    # TPDO1: 0x6041 u16 + 0x6078 i16 + 0x6064 i32
    *written("23 00 18 01 81 01 00 80"),
    *written("2f 00 1a 00 00 00 00 00"),
    *written("23 00 1a 01 10 00 41 60"),
    *written("23 00 1a 02 10 00 78 60"),
    *written("23 00 1a 03 20 00 64 60"),
    *written("2f 00 1a 00 03 00 00 00"),
    *written("2f 00 18 02 01 00 00 00"),
    *written("23 00 18 01 81 01 00 00"),
    # TPDO2: 0x606C i32
    *written("23 01 18 01 81 02 00 80"),
    *written("2f 01 1a 00 00 00 00 00"),
    *written("23 01 1a 01 20 00 6c 60"),
    *written("2f 01 1a 00 01 00 00 00"),
    *written("2f 01 18 02 01 00 00 00"),
    *written("23 01 18 01 81 02 00 00"),
    # mode of operation 10 (CST), read back 0x6061
    *written("2f 60 60 00 0a 00 00 00"),
    ("40 61 60 00 00 00 00 00", "4f 61 60 00 0a 00 00 00"),
    # max current 1000 ‰
    *written("2b 73 60 00 e8 03 00 00"),
    # producer heartbeat 10 ms; consumer: node 0x7F, 50 ms
    *written("2b 17 10 00 0a 00 00 00"),
    *written("23 16 10 01 32 00 7f 00"),
    # abort connection option: quick stop
    *written("2b 07 60 00 03 00 00 00"),
    # SYNC consumer 0x080; cycle period 1000 µs; interpolation period 1·10^-3 s
    ("40 05 10 00 00 00 00 00", "43 05 10 00 80 00 00 00"),
    *written("23 06 10 00 e8 03 00 00"),
    *written("2f c2 60 01 01 00 00 00"),
    *written("2f c2 60 02 fd 00 00 00"),
    # quick stop option 2 (torque ramp, then SWITCH ON DISABLED); max torque 1000 ‰
    *written("2b 5a 60 00 02 00 00 00"),
    *written("2b 72 60 00 e8 03 00 00"),
    # rated current 10 A, rated torque 94 N·m: 1000 ‰ × K_t 0.094 N·m/‰
    ("40 75 60 00 00 00 00 00", "43 75 60 00 10 27 00 00"),
    ("40 76 60 00 00 00 00 00", "43 76 60 00 30 6f 01 00"),
    # encoder resolution 2^17 increments per 1 revolution
    ("40 8f 60 01 00 00 00 00", "43 8f 60 01 00 00 02 00"),
    ("40 8f 60 02 00 00 00 00", "43 8f 60 02 01 00 00 00"),
]


def test_drive_bring_up_exchange(open_bus) -> None:  # type: ignore[no-untyped-def]
    host_bus, device_bus, sniffer = open_bus("host"), open_bus("device"), open_bus("sniffer")
    drive = EmulatedDrive(FakeDrivePlant())
    host = DriveHost()
    loop = Lockstep(host_bus, device_bus, [drive], [host])
    loop.boot()
    client = BusSdoClient(
        host_bus,
        1,
        load_od(1),
        on_idle=loop.idle,
        on_other=lambda m: host.receive(m, loop.t_ns),
        clock_ns=loop.clock_ns,
    )
    identity = configure_drive(client, DriveSetup(torque_constant_nm_per_permille=0.094))
    assert identity.name == "sea-hil SEA drive (CiA 402 CST)"
    assert (identity.profile, identity.product_code) == (402, 0x5EA1)

    frames = []
    while (msg := sniffer.recv(timeout=0)) is not None:
        if msg.arbitration_id in (0x601, 0x581):
            frames.append((msg.arbitration_id, bytes(msg.data).hex(" ")))
    expected = []
    for request, response in BRING_UP:
        expected += [(0x601, request), (0x581, response)]
    assert frames == expected
    assert host.boot_ups == 1  # the boot-up message, seen through on_other


def test_bring_up_timeout_aborts_the_transfer(open_bus) -> None:  # type: ignore[no-untyped-def]
    host_bus, sniffer = open_bus("host"), open_bus("sniffer")
    now = [0]

    def idle() -> None:
        now[0] += 100_000_000  # 100 ms per poll: nobody answers

    client = BusSdoClient(
        host_bus, 1, load_od(1), timeout_s=0.5, poll_s=0.0, on_idle=idle, clock_ns=lambda: now[0]
    )
    with pytest.raises(NodeTimeout):
        client.read(0x1000)
    sent = [bytes(m.data).hex(" ") for m in iter(lambda: sniffer.recv(timeout=0), None)]
    assert sent == ["40 00 10 00 00 00 00 00", "80 00 10 00 00 00 04 05"]
