"""Byte-exact CiA 301 frames: NMT, SYNC, heartbeat, EMCY (expected bytes from CiA 301)."""

from __future__ import annotations

import pytest

from drivers.cia301.cob_id import FunctionCode, check_node_id, cob_id
from drivers.cia301.emcy import EmcyFrame, make_emcy
from drivers.cia301.error_codes import ErrorRegister, error_name, error_register_bits
from drivers.cia301.nmt import (
    NmtCommand,
    NmtState,
    decode_heartbeat,
    decode_nmt,
    make_heartbeat,
    make_nmt,
)
from drivers.cia301.sync import is_sync_payload, make_sync


def frame(msg: object) -> tuple[int, str]:
    return msg.arbitration_id, bytes(msg.data).hex(" ")  # type: ignore[attr-defined]


def test_predefined_connection_set() -> None:
    assert [
        cob_id(f, 1)
        for f in (
            FunctionCode.EMCY,
            FunctionCode.TPDO1,
            FunctionCode.RPDO1,
            FunctionCode.TPDO2,
            FunctionCode.SDO_TX,
            FunctionCode.SDO_RX,
            FunctionCode.HEARTBEAT,
        )
    ] == [
        0x081,
        0x181,
        0x201,
        0x281,
        0x581,
        0x601,
        0x701,
    ]
    with pytest.raises(ValueError):
        check_node_id(0)
    with pytest.raises(ValueError):
        check_node_id(128)


def test_nmt_frames() -> None:
    assert frame(make_nmt(NmtCommand.START, 1)) == (0x000, "01 01")
    assert frame(make_nmt(NmtCommand.STOP, 2)) == (0x000, "02 02")
    assert frame(make_nmt(NmtCommand.ENTER_PRE_OPERATIONAL, 0)) == (0x000, "80 00")
    assert frame(make_nmt(NmtCommand.RESET_NODE, 1)) == (0x000, "81 01")
    assert frame(make_nmt(NmtCommand.RESET_COMMUNICATION, 0x7F)) == (0x000, "82 7f")
    request = decode_nmt(bytes.fromhex("01 00"))
    assert request is not None and request.addresses(5) and request.command is NmtCommand.START
    assert decode_nmt(bytes.fromhex("01")) is None
    assert decode_nmt(bytes.fromhex("03 01")) is None


def test_sync_and_heartbeat_frames() -> None:
    assert frame(make_sync()) == (0x080, "")
    assert frame(make_sync(7)) == (0x080, "07")
    assert is_sync_payload(b"") and is_sync_payload(b"\x01") and not is_sync_payload(b"\x00")
    assert frame(make_heartbeat(1, NmtState.BOOT_UP)) == (0x701, "00")
    assert frame(make_heartbeat(1, NmtState.PRE_OPERATIONAL)) == (0x701, "7f")
    assert frame(make_heartbeat(0x7F, NmtState.OPERATIONAL)) == (0x77F, "05")
    assert decode_heartbeat(b"\x04") is NmtState.STOPPED
    assert decode_heartbeat(b"\x85") is NmtState.OPERATIONAL  # bit 7 reserved
    assert decode_heartbeat(b"\x06") is None
    assert decode_heartbeat(b"\x05\x00") is None


def test_emcy_frames() -> None:
    # continuous over current, error register generic + current, manufacturer bytes zero
    over_current = EmcyFrame(0x2310, 0x03)
    assert frame(make_emcy(1, over_current)) == (0x081, "10 23 03 00 00 00 00 00")
    decoded = EmcyFrame.decode(bytes.fromhex("30 81 11 01 02 03 04 05"))
    assert decoded == EmcyFrame(0x8130, 0x11, bytes.fromhex("01 02 03 04 05"))
    assert decoded.name == "heartbeat/life guard error"
    assert EmcyFrame.decode(bytes(8)).is_reset
    with pytest.raises(ValueError):
        EmcyFrame.decode(bytes(7))
    with pytest.raises(ValueError):
        EmcyFrame(0x10000, 0).encode()


@pytest.mark.parametrize(
    ("code", "name"),
    [
        (0x8130, "heartbeat/life guard error"),
        (0x2310, "continuous over current"),
        (0x5530, "data storage error (non-volatile memory)"),
        (0x7300, "sensor"),
        (0x8611, "following error"),
        (0x4310, "excess temperature drive"),
        (0x3210, "DC link over-voltage"),
        (0xFF00, "manufacturer specific"),
        (0xFF42, "manufacturer specific (0xFF42)"),
        (0x2399, "current, device output side (0x2399)"),
        (0xE123, "unknown error 0xE123"),
    ],
)
def test_error_names(code: int, name: str) -> None:
    assert error_name(code) == name


def test_error_register_bits() -> None:
    assert error_register_bits(0x2310) == ErrorRegister.GENERIC | ErrorRegister.CURRENT
    assert error_register_bits(0x3210) == ErrorRegister.GENERIC | ErrorRegister.VOLTAGE
    assert error_register_bits(0x4310) == ErrorRegister.GENERIC | ErrorRegister.TEMPERATURE
    assert error_register_bits(0x8130) == ErrorRegister.GENERIC | ErrorRegister.COMMUNICATION
    assert error_register_bits(0xFF01) == ErrorRegister.GENERIC | ErrorRegister.MANUFACTURER
    assert error_register_bits(0) == ErrorRegister(0)
