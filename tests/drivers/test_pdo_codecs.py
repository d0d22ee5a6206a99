"""Byte-exact PDO codecs of the drive and the encoder (little-endian, CiA 301 §7.4.7)."""

from __future__ import annotations

import math

import pytest

from drivers.cia301.pdo_map import pdo_layout
from drivers.cia402 import DriveCommand, DriveHost, DriveStatus, DriveVelocity, load_od
from drivers.cia402.pdo import RPDO1, TPDO1, TPDO2
from drivers.cia406 import EncoderSample
from drivers.cia406.pdo import TPDO1 as ENCODER_TPDO1
from drivers.errors import EdsError


def test_layouts_come_from_the_eds() -> None:
    assert (RPDO1.cob_id, RPDO1.size, RPDO1.entries) == (0x201, 4, (0x60400010, 0x60710010))
    assert (TPDO1.cob_id, TPDO1.size) == (0x181, 8)
    assert TPDO1.entries == (0x60410010, 0x60780010, 0x60640020)
    assert (TPDO2.cob_id, TPDO2.size, TPDO2.entries) == (0x281, 4, (0x606C0020,))
    assert (ENCODER_TPDO1.cob_id, ENCODER_TPDO1.size) == (0x182, 8)
    assert ENCODER_TPDO1.entries == (0x60040020, 0x60300120)
    assert {RPDO1.transmission_type, TPDO1.transmission_type, TPDO2.transmission_type} == {1}
    assert pdo_layout(load_od(5), 0x1800).cob_id == 0x185


def test_drive_rpdo1() -> None:
    assert DriveCommand(0x000F, 500).encode().hex(" ") == "0f 00 f4 01"
    assert DriveCommand(0x0006, -1).encode().hex(" ") == "06 00 ff ff"
    assert DriveCommand(0x0080, -32768).encode().hex(" ") == "80 00 00 80"
    assert DriveCommand.decode(bytes.fromhex("07 00 18 fc")) == DriveCommand(0x0007, -1000)
    with pytest.raises(ValueError):
        DriveCommand(0, 40000).encode()
    with pytest.raises(ValueError):
        DriveCommand.decode(bytes(3))


def test_drive_tpdos() -> None:
    status = DriveStatus.decode(bytes.fromhex("37 02 f4 01 00 00 02 00"))
    assert status == DriveStatus(0x0237, 500, 131072)
    assert DriveStatus(0x0008, -1, -2).encode().hex(" ") == "08 00 ff ff fe ff ff ff"
    assert DriveVelocity.decode(bytes.fromhex("00 00 fe ff")) == DriveVelocity(-131072)
    assert DriveVelocity(0x12345678).encode().hex(" ") == "78 56 34 12"
    with pytest.raises(ValueError):
        DriveStatus.decode(bytes(4))


def test_encoder_tpdo1() -> None:
    sample = EncoderSample.decode(bytes.fromhex("00 00 08 00 00 00 f8 ff"))
    assert sample == EncoderSample(524288, -524288)
    assert EncoderSample(1, -1).encode().hex(" ") == "01 00 00 00 ff ff ff ff"
    with pytest.raises(ValueError):
        EncoderSample(1 << 31, 0).encode()


def test_host_rpdo_clamps_to_i16() -> None:
    host = DriveHost(3)
    msg = host.make_rpdo(40000.0)
    assert msg.arbitration_id == 0x203 and bytes(msg.data).hex(" ") == "00 00 ff 7f"
    assert bytes(host.make_rpdo(-1e9).data).hex(" ") == "00 00 00 80"
    assert bytes(host.make_rpdo(math.nan).data).hex(" ") == "00 00 00 00"
    assert bytes(host.make_rpdo(12.6).data).hex(" ") == "00 00 0d 00"


def test_inconsistent_eds_is_a_config_error(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from drivers.cia402.objects import EDS_PATH

    text = EDS_PATH.read_text().replace("DefaultValue=0x60710010", "DefaultValue=0x60710020")
    broken = tmp_path / "broken.eds"
    broken.write_text(text)
    from canopen.objectdictionary import import_od

    with pytest.raises(EdsError, match="0x1600:02 maps 0x6071:00"):
        pdo_layout(import_od(str(broken), 1), 0x1400, "broken.eds")
