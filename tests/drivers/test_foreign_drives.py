"""Drives we did not describe (issue 13): dictionaries from EDS files given in the config.

The two EDS files in ``tests/drivers/eds/`` are written for these tests with the traits of
third-party slave EDS files (ros_canopen's ``cia402_slave.eds``): 4 RPDOs and 4 TPDOs with
few mapping entries, shipped disabled (COB-ID bit 31), objects without default values,
vendor-specific objects, and a 0x6502 without cyclic synchronous torque (position drive) or
with it and torque actual 0x6077 instead of current actual 0x6078 (torque drive). canopen's
``LocalNode`` serves them (``local_drive.LocalDrive``); our emulated encoder is node 2.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import can
import canopen
import pytest
from drivers_harness import FakeEncoderPlant, ThreadedPump
from local_drive import LocalDrive

from drivers.cia301.bringup import read_identity, read_optional
from drivers.cia301.dictionary import load_eds
from drivers.cia301.object_store import Value
from drivers.cia301.pdo_map import pdo_layouts
from drivers.cia301.sdo_codec import AbortCode, SdoAborted
from drivers.cia402 import DriveHost, load_od
from drivers.cia402.bringup import torque_per_current
from drivers.cia402.pdo import drive_pdos
from drivers.cia406 import EDS_PATH as ENCODER_EDS
from drivers.cia406 import EmulatedEncoder
from drivers.cia406.pdo import OUR_PDOS as ENCODER_PDOS
from drivers.cia406.pdo import encoder_pdos
from drivers.errors import EdsError
from sea_hil.cli import main
from sea_hil.cli.common import EXIT_BUS, EXIT_OK, EXIT_USAGE
from sea_hil.config import CanConfig, Config
from sea_hil.runtime.controller import device_dictionaries

EDS = Path(__file__).with_name("eds")
TORQUE_DRIVE, POSITION_DRIVE = EDS / "torque_drive.eds", EDS / "position_drive.eds"
BusFactory = Callable[[str], can.BusABC]  # the ``open_bus`` fixture


# --- the plan and the decode, without a bus ---------------------------------------------------


def test_our_drive_plan_is_our_eds_default_mapping() -> None:
    pdos = drive_pdos(load_od(1))
    assert pdos.layouts == pdo_layouts(load_od(1))
    assert (pdos.unused, pdos.torque_feedback) == ((), False)


def test_torque_drive_plan_packs_the_wanted_objects_into_its_slots() -> None:
    pdos = drive_pdos(load_eds(TORQUE_DRIVE, 1))
    assert (pdos.rpdo.cob_id, pdos.rpdo.entries) == (0x201, (0x60400010, 0x60710010))
    assert [(t.cob_id, t.entries) for t in pdos.tpdos] == [
        (0x181, (0x60410010, 0x60770010)),  # 2-entry records: status and torque
        (0x281, (0x60640020, 0x606C0020)),  # position and velocity
    ]
    assert [s.comm_index for s in pdos.unused] == [0x1401, 0x1402, 0x1403, 0x1802, 0x1803]
    assert pdos.torque_feedback


def test_position_drive_cannot_carry_the_torque_objects() -> None:
    with pytest.raises(EdsError, match="neither current actual 0x6078 nor torque actual"):
        drive_pdos(load_eds(POSITION_DRIVE, 1), "position_drive.eds")


def test_missing_eds_file_is_an_eds_error(tmp_path: Path) -> None:
    with pytest.raises(EdsError, match="no such EDS/DCF file"):
        load_eds(tmp_path / "absent.eds", 1)


def test_host_decodes_a_split_layout_and_converts_torque() -> None:
    host = DriveHost(pdos=drive_pdos(load_eds(TORQUE_DRIVE, 1)), torque_per_current=2.0)
    host.receive(_msg(0x181, (0x0227).to_bytes(2, "little") + (300).to_bytes(2, "little")), 5)
    assert host.feedback.samples == 0  # position and velocity travel in TPDO2
    host.receive(_msg(0x281, (4096).to_bytes(4, "little") + (-8).to_bytes(4, "little",
                                                                          signed=True)), 6)
    fb = host.feedback
    assert (fb.samples, fb.t_ns, fb.velocity_t_ns, fb.state.name) == (1, 6, 6, "OPERATION_ENABLED")
    assert (fb.current_actual_permille, fb.position_actual_inc, fb.velocity_actual_inc_s) == (
        150, 4096, -8)  # fmt: skip
    cmd = host.make_rpdo(100.0)  # 100 ‰ of rated current = 200 ‰ of rated torque
    assert int.from_bytes(cmd.data[2:4], "little", signed=True) == 200


def _msg(cob: int, data: bytes) -> can.Message:
    return can.Message(arbitration_id=cob, is_extended_id=False, data=data)


class FakeSdo:
    """An SDO server as a dict; a missing object answers ``code``."""

    node_id = 1

    def __init__(self, values: dict[tuple[int, int], Value], code: int) -> None:
        self.values, self.code = values, code

    def read(self, index: int, subindex: int = 0) -> Value:
        if (index, subindex) not in self.values:
            raise SdoAborted(self.code, index, subindex)
        return self.values[index, subindex]

    def write(self, index: int, subindex: int, value: Value) -> None:
        self.values[index, subindex] = value


@pytest.mark.parametrize("code", [AbortCode.NO_OBJECT, AbortCode.NO_SUBINDEX,
                                  AbortCode.RESOURCE_NOT_AVAILABLE, AbortCode.NO_DATA])  # fmt: skip
def test_optional_objects_are_absent_under_the_codes_stacks_use(code: int) -> None:
    sdo = FakeSdo({(0x1000, 0): 0xFFFF0192, (0x1018, 1): 0x0E1A}, code)
    identity = read_identity(sdo, 402)
    assert (identity.name, identity.vendor_id, identity.serial) == (None, 0x0E1A, None)


def test_general_error_is_not_taken_as_absent() -> None:
    with pytest.raises(SdoAborted) as refused:
        read_optional(FakeSdo({}, AbortCode.GENERAL), 0x1008)
    assert refused.value.code == AbortCode.GENERAL


def test_torque_per_current_from_rated_torque() -> None:
    od = load_od(1)  # has 0x6076
    sdo = FakeSdo({(0x6076, 0): 47_000}, AbortCode.NO_OBJECT)  # 47 N·m rated
    assert torque_per_current(sdo, od, 0.094) == pytest.approx(2.0)  # 1 ‰ I = 0.094 N·m = 2 ‰ T
    sdo.values[0x6076, 0] = 94_000
    assert torque_per_current(sdo, od, 0.094) == 1.0
    assert torque_per_current(FakeSdo({}, AbortCode.NO_OBJECT), od, 0.094) == 1.0


# --- served by canopen's LocalNode, run through the CLI --------------------------------------


@contextmanager
def served(open_bus: BusFactory, eds: Path) -> Iterator[LocalDrive]:
    """``eds`` as drive node 1 (a LocalNode) and our emulated encoder as node 2."""
    network = canopen.Network(open_bus("drive"))
    network.NOTIFIER_CYCLE = 0.02  # so disconnect() does not wait a second for the notifier
    drive = LocalDrive(network, 1, str(eds))
    network.connect()
    try:
        with ThreadedPump(open_bus("encoder"), [EmulatedEncoder(FakeEncoderPlant(), 2)]):
            yield drive
    finally:
        network.disconnect()


def run_cli(tmp_path: Path, channel: str, eds: Path, *extra: str) -> int:
    config = tmp_path / "foreign.yaml"
    config.write_text(f"can:\n  drive_eds: {eds}\n")
    return main(["run", "--config", str(config), "--bus", f"virtual:{channel}", "--lockstep",
                 "--no-log", *extra])  # fmt: skip


def test_position_only_drive_is_refused_naming_the_torque_mode(  # type: ignore[no-untyped-def]
    open_bus, channel, tmp_path, capsys
) -> None:
    with served(open_bus, POSITION_DRIVE) as drive:
        code = run_cli(tmp_path, channel, POSITION_DRIVE, "--duration", "0.01")
    err = capsys.readouterr().err
    assert code == EXIT_BUS, err
    assert ("drive node 1 does not support cyclic synchronous torque (0x6502 = 0x000000A5): "
            "a position-only drive cannot run torque control") in err  # fmt: skip
    assert drive.states_seen == ["SWITCH ON DISABLED"]  # refused before any mapping or enable


def test_torque_drive_with_another_layout_runs_pdo_cycles(  # type: ignore[no-untyped-def]
    open_bus, channel, tmp_path, capsys
) -> None:
    with served(open_bus, TORQUE_DRIVE) as drive:
        code = run_cli(tmp_path, channel, TORQUE_DRIVE, "--duration", "0.01", "--json")
    out, err = capsys.readouterr()
    assert code == EXIT_OK, err
    summary = json.loads(out)
    assert (summary["cycles"], summary["exit"]) == (10, "completed"), summary
    assert drive.states_seen == ["SWITCH ON DISABLED", "READY TO SWITCH ON", "SWITCHED ON",
                                 "OPERATION ENABLED", "SWITCH ON DISABLED"]  # fmt: skip
    assert drive.syncs_answered >= 10 and drive.rpdos_received >= 10
    store = drive.node.data_store
    assert store[0x1A01][1] == (0x60640020).to_bytes(4, "little")  # the plan, as written
    assert store[0x1802][1] == (0x80000381).to_bytes(4, "little")  # unused: disabled


def test_an_eds_that_cannot_be_read_is_a_config_error(  # type: ignore[no-untyped-def]
    channel, tmp_path, capsys
) -> None:
    assert run_cli(tmp_path, channel, tmp_path / "absent.eds") == EXIT_USAGE
    assert "no such EDS/DCF file" in capsys.readouterr().err


def test_config_names_the_encoder_dictionary_too() -> None:
    cfg = dataclasses.replace(
        Config(), can=dataclasses.replace(CanConfig(), encoder_eds=str(ENCODER_EDS), encoder_node=5)
    )
    drive_od, encoder_od = device_dictionaries(cfg)
    assert drive_od is load_od(1)
    pdos = encoder_pdos(encoder_od)
    assert [t.cob_id for t in pdos.tpdos] == [0x185]  # $NODEID of the configured node
    assert [t.entries for t in pdos.tpdos] == [t.entries for t in ENCODER_PDOS.tpdos]
