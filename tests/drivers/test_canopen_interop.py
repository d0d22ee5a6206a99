"""Interoperability with the ``canopen`` package, in both directions.

- canopen's ``import_od`` reads both shipped EDS files with every device object listed.
- canopen's master (``BaseNode402`` on a ``RemoteNode`` built from our shipped EDS) reads and
  writes our emulated drive over SDO and walks its state machine (statusword over SDO),
  also with the cycle-time, stop-reaction and torque-limit objects configured and SYNCs
  running (the quick stop ramps the torque per 0x605A).
- Our host bring-up configures a drive that is not ours: a canopen ``LocalNode`` set up here
  as a minimal CiA 402 drive, then starts and stops it with NMT.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import canopen
import pytest
from canopen.objectdictionary import ObjectDictionary, ODRecord, ODVariable, import_od
from canopen.objectdictionary.datatypes import (
    INTEGER8,
    INTEGER16,
    UNSIGNED8,
    UNSIGNED16,
    UNSIGNED32,
)
from canopen.profiles.p402 import BaseNode402
from drivers_harness import FakeDrivePlant, ThreadedPump

from drivers.cia301 import BusSdoClient, NmtCommand, NmtState, drain, send_nmt
from drivers.cia301.sdo_codec import AbortCode
from drivers.cia402 import EDS_PATH, DriveHost, DriveSetup, EmulatedDrive, configure_drive, load_od
from drivers.cia406 import EDS_PATH as ENCODER_EDS_PATH

#: (index, subindex) of the device objects each EDS must describe (issue 13).
DRIVE_OBJECTS = [
    (0x1005, 0), (0x1006, 0), (0x1014, 0), (0x1018, 1), (0x1018, 2), (0x1018, 3),
    (0x1029, 1), (0x605A, 0), (0x605B, 0), (0x605C, 0), (0x605D, 0), (0x605E, 0),
    (0x6072, 0), (0x6073, 0), (0x6075, 0), (0x6076, 0), (0x6087, 0), (0x608F, 1),
    (0x608F, 2), (0x60C2, 1), (0x60C2, 2), (0x6502, 0),
]  # fmt: skip
ENCODER_OBJECTS = [
    (0x1005, 0), (0x1014, 0), (0x1018, 1), (0x6000, 0), (0x6001, 0), (0x6002, 0),
    (0x6003, 0), (0x6004, 0), (0x6500, 0), (0x6501, 0),
]  # fmt: skip


def wait_for(condition: Callable[[], bool], timeout_s: float = 2.0) -> None:
    """Poll a condition that depends on other threads (canopen's notifier, the pump)."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "condition not reached in time"
        time.sleep(0.001)


@pytest.mark.parametrize(
    ("path", "objects"), [(EDS_PATH, DRIVE_OBJECTS), (ENCODER_EDS_PATH, ENCODER_OBJECTS)]
)
def test_canopen_import_od_finds_every_device_object(
    path: object, objects: list[tuple[int, int]]
) -> None:
    od = import_od(str(path), 5)
    for index, subindex in objects:
        obj = od[index]
        var = obj if isinstance(obj, ODVariable) else obj[subindex]
        assert (var.index, var.subindex) == (index, subindex)
        assert var.default is not None, f"0x{index:04X}:{subindex} has no default"
    assert od[0x1014].default == 0x85  # $NODEID resolved
    limited = od[0x6073] if path == EDS_PATH else od[0x6000]
    assert limited.max == (32767 if path == EDS_PATH else 5)  # value ranges reach canopen too


def test_canopen_master_drives_our_emulated_drive(open_bus) -> None:  # type: ignore[no-untyped-def]
    master_bus, device_bus = open_bus("master"), open_bus("device")
    plant = FakeDrivePlant()
    drive = EmulatedDrive(plant)
    network = canopen.Network(master_bus)
    network.NOTIFIER_CYCLE = 0.02  # so disconnect() does not wait a second for the notifier
    node = BaseNode402(1, str(EDS_PATH))
    network.add_node(node)
    with ThreadedPump(device_bus, [drive]) as pump:
        network.connect()
        try:
            assert node.sdo[0x1008].raw == "sea-hil SEA drive (CiA 402 CST)"  # segmented
            assert node.sdo[0x1000].raw == 0x00020192
            assert node.sdo["Identity object"]["Product code"].raw == 0x5EA1
            node.sdo["Max current"].raw = 600
            assert node.sdo[0x6073].raw == 600
            with pytest.raises(canopen.SdoAbortedError) as refused:
                node.sdo[0x6041].raw = 0
            assert refused.value.code == AbortCode.READ_ONLY

            node.op_mode = "CYCLIC SYNCHRONOUS TORQUE"
            assert node.op_mode == "CYCLIC SYNCHRONOUS TORQUE"
            node.nmt.state = "OPERATIONAL"
            wait_for(lambda: drive.nmt_state is NmtState.OPERATIONAL)

            node.state = "OPERATION ENABLED"
            assert node.state == "OPERATION ENABLED"
            node.sdo[0x6071].raw = 900  # target torque over SDO
            assert plant.torque_permille == 600.0  # clamped by 0x6073

            pump.call(lambda t_ns: drive.inject_fault(0x4310, t_ns))
            wait_for(lambda: node.state == "FAULT")
            assert plant.torque_permille == 0.0
            wait_for(lambda: len(node.emcy.active) == 1)
            assert node.emcy.active[0].code == 0x4310

            node.state = "SWITCH ON DISABLED"  # fault reset: rising edge of bit 7
            assert node.state == "SWITCH ON DISABLED"
            wait_for(lambda: node.emcy.active == [])
            node.state = "OPERATION ENABLED"
            assert node.state == "OPERATION ENABLED"
        finally:
            network.disconnect()


def test_canopen_master_configures_the_new_objects_and_quick_stops(open_bus) -> None:  # type: ignore[no-untyped-def]
    master_bus, device_bus = open_bus("master"), open_bus("device")
    plant = FakeDrivePlant()
    drive = EmulatedDrive(plant)
    network = canopen.Network(master_bus)
    network.NOTIFIER_CYCLE = 0.02
    node = BaseNode402(1, str(EDS_PATH))
    network.add_node(node)
    with ThreadedPump(device_bus, [drive]) as pump:
        network.connect()
        try:
            assert node.sdo["Quick stop option code"].raw == 2  # the default
            assert node.sdo["COB-ID EMCY"].raw == 0x81
            node.sdo["Communication cycle period"].raw = 5000  # µs
            node.sdo["Interpolation time period"]["Interpolation time period value"].raw = 5
            node.sdo["Interpolation time period"]["Interpolation time index"].raw = -3
            node.sdo["Max torque"].raw = 400
            node.sdo["Torque slope"].raw = 20_000  # ‰/s: 100 ‰ per 5 ms SYNC
            with pytest.raises(canopen.SdoAbortedError) as refused:
                node.sdo["Max current"].raw = 32768
            assert refused.value.code == AbortCode.VALUE_TOO_HIGH
            with pytest.raises(canopen.SdoAbortedError) as refused:
                node.sdo["Interpolation time period"]["Interpolation time index"].raw = -7
            assert refused.value.code == AbortCode.VALUE_TOO_LOW

            node.op_mode = "CYCLIC SYNCHRONOUS TORQUE"
            node.nmt.state = "OPERATIONAL"
            wait_for(lambda: drive.nmt_state is NmtState.OPERATIONAL)
            node.state = "OPERATION ENABLED"
            node.sdo[0x6071].raw = 900
            assert plant.torque_permille == 400.0  # clamped by 0x6072 (below 0x6073)
            assert node.statusword & 0x0800  # internal limit active

            network.sync.start(0.005)
            node.controlword = 0x0002  # quick stop: ramp per 0x605A = 2, then disabled
            wait_for(lambda: node.state == "SWITCH ON DISABLED")
            steps = [t for i, t in enumerate(plant.commands) if not i or plant.commands[i - 1] != t]
            assert steps[-5:] == [400.0, 300.0, 200.0, 100.0, 0.0]  # 100 ‰ per SYNC
            network.sync.stop()
            node.state = "OPERATION ENABLED"  # again, through the state machine
            assert node.state == "OPERATION ENABLED"
            pump.call(lambda t_ns: drive.inject_fault(0x4310, t_ns))
            wait_for(lambda: node.state == "FAULT")  # 0x605E = 0: torque off at once
            assert plant.torque_permille == 0.0
        finally:
            network.sync.stop()
            network.disconnect()


def _var(index: int, sub: int, data_type: int, access: str, default: int) -> ODVariable:
    var = ODVariable(f"0x{index:04X}:{sub}", index, sub)
    var.data_type, var.access_type, var.default = data_type, access, default
    return var


def _record(
    od: ObjectDictionary, index: int, *subs: tuple[int, str, int], count: str = "ro"
) -> None:
    record = ODRecord(f"0x{index:04X}", index)
    record.add_member(_var(index, 0, UNSIGNED8, count, len(subs)))
    for sub, (data_type, access, default) in enumerate(subs, start=1):
        record.add_member(_var(index, sub, data_type, access, default))
    od.add_object(record)


def minimal_402_od() -> ObjectDictionary:
    """A bare CiA 402 drive: no device name, no encoder resolution, no EMCY, little identity."""
    od = ObjectDictionary()
    for index, data_type, access, default in [
        (0x1000, UNSIGNED32, "ro", 0x00020192),
        (0x1001, UNSIGNED8, "ro", 0),
        (0x1017, UNSIGNED16, "rw", 0),
        (0x6007, INTEGER16, "rw", 1),
        (0x6060, INTEGER8, "rw", 0),
        (0x6061, INTEGER8, "ro", 0),
        (0x6073, UNSIGNED16, "rw", 1000),
    ]:
        od.add_object(_var(index, 0, data_type, access, default))
    rw32 = (UNSIGNED32, "rw", 0)
    _record(od, 0x1016, rw32)
    _record(od, 0x1018, (UNSIGNED32, "ro", 0x12345678))
    for comm, entries in ((0x1400, 2), (0x1800, 3), (0x1801, 1)):
        _record(od, comm, (UNSIGNED32, "rw", 0x80000000), (UNSIGNED8, "rw", 255))
        _record(od, comm + 0x200, *[rw32] * entries, count="rw")
    return od


def test_our_bring_up_configures_a_canopen_local_node(open_bus) -> None:  # type: ignore[no-untyped-def]
    device_bus, host_bus = open_bus("device"), open_bus("host")
    network = canopen.Network(device_bus)
    network.NOTIFIER_CYCLE = 0.02
    local = canopen.LocalNode(1, minimal_402_od())

    def mode_display(index: int, subindex: int, od: object, data: bytes) -> None:
        if index == 0x6060:
            local.data_store.setdefault(0x6061, {})[0] = bytes(data)

    local.add_write_callback(mode_display)
    network.create_node(local)
    network.connect()
    host = DriveHost()
    try:
        client = BusSdoClient(
            host_bus, 1, load_od(1), on_other=lambda m: host.receive(m, time.monotonic_ns())
        )
        identity = configure_drive(client, DriveSetup(producer_time_ms=5, consumer_time_ms=80))
        assert (identity.profile, identity.vendor_id) == (402, 0x12345678)
        assert identity.name is None and identity.product_code is None

        def stored(index: int, sub: int) -> int:
            return int.from_bytes(local.data_store[index][sub], "little", signed=False)

        assert [stored(0x1600, s) for s in (0, 1, 2)] == [2, 0x60400010, 0x60710010]
        assert [stored(0x1A00, s) for s in (0, 1, 2, 3)] == [3, 0x60410010, 0x60780010,
                                                              0x60640020]  # fmt: skip
        assert [stored(0x1A01, s) for s in (0, 1)] == [1, 0x606C0020]
        assert [stored(c, 1) for c in (0x1400, 0x1800, 0x1801)] == [0x201, 0x181, 0x281]
        assert [stored(c, 2) for c in (0x1400, 0x1800, 0x1801)] == [1, 1, 1]
        assert stored(0x6060, 0) == stored(0x6061, 0) == 10
        assert stored(0x1016, 1) == 0x7F << 16 | 80
        assert (stored(0x1017, 0), stored(0x6007, 0), stored(0x6073, 0)) == (5, 3, 1000)

        send_nmt(host_bus, NmtCommand.START, 1)
        wait_for(lambda: local.nmt.state == "OPERATIONAL")

        def heard(state: NmtState) -> bool:
            drain(host_bus, lambda m: host.receive(m, time.monotonic_ns()))
            return host.nmt_state is state

        wait_for(lambda: heard(NmtState.OPERATIONAL))  # its heartbeat, as configured
        send_nmt(host_bus, NmtCommand.STOP, 1)
        wait_for(lambda: heard(NmtState.STOPPED))
        assert local.nmt.state == "STOPPED"
    finally:
        network.disconnect()
