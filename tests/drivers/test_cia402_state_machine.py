"""CiA 402 state machine on the emulated drive (frames in/out, no bus) and on the host side."""

from __future__ import annotations

import can
import pytest
from drivers_harness import FakeDrivePlant

from drivers.cia301.heartbeat import HeartbeatState
from drivers.cia301.nmt import NmtCommand, NmtState, make_heartbeat, make_nmt
from drivers.cia301.sync import make_sync
from drivers.cia402 import (
    Controlword,
    DriveHost,
    DriveState,
    DriveStatus,
    DriveTarget,
    EmulatedDrive,
    Obj,
    state_of,
)
from drivers.cia402.state_machine import TRANSITIONS, Command, command_of

MS = 1_000_000
S = DriveState


def hexes(frames: list[can.Message]) -> list[tuple[int, str]]:
    return [(m.arbitration_id, bytes(m.data).hex(" ")) for m in frames]


class Bench:
    """The emulated drive driven directly with frames, 1 ms per SYNC."""

    def __init__(self, plant: FakeDrivePlant | None = None) -> None:
        self.plant = plant or FakeDrivePlant()
        self.drive = EmulatedDrive(self.plant)
        self.t_ns = 0
        self.out = self.drive.boot(0)

    def send(self, msg: can.Message) -> list[can.Message]:
        return self.drive.receive(msg, self.t_ns)

    def start(self, mode: int = 10) -> None:
        self.drive.store.write_raw(Obj.MODES_OF_OPERATION, 0, bytes((mode,)))
        self.send(make_nmt(NmtCommand.START, 1))

    def cycle(self, controlword: int, torque: int = 0) -> DriveStatus:
        """RPDO, then SYNC: returns the TPDO1 sampled at that SYNC."""
        data = controlword.to_bytes(2, "little") + torque.to_bytes(2, "little", signed=True)
        assert self.send(can.Message(arbitration_id=0x201, is_extended_id=False, data=data)) == []
        self.t_ns += MS
        frames = self.send(make_sync())
        (tpdo1,) = [m for m in frames if m.arbitration_id == 0x181]
        return DriveStatus.decode(tpdo1.data)

    def state(self, controlword: int, torque: int = 0) -> DriveState:
        return state_of(self.cycle(controlword, torque).statusword)


def test_statusword_and_controlword_tables() -> None:
    words = {
        0x0250: S.SWITCH_ON_DISABLED,
        0x0231: S.READY_TO_SWITCH_ON,
        0x0233: S.SWITCHED_ON,
        0x1237: S.OPERATION_ENABLED,
        0x0217: S.QUICK_STOP_ACTIVE,
        0x021F: S.FAULT_REACTION_ACTIVE,
        0x0218: S.FAULT,
        0x0000: S.NOT_READY_TO_SWITCH_ON,
        0x0001: S.UNKNOWN,
    }
    assert {word: state_of(word) for word in words} == words
    assert [command_of(cw) for cw in (0x00, 0x02, 0x06, 0x07, 0x0F, 0x0D, 0x0B)] == [
        Command.DISABLE_VOLTAGE,
        Command.QUICK_STOP,
        Command.SHUTDOWN,
        Command.SWITCH_ON,
        Command.ENABLE_OPERATION,
        Command.DISABLE_VOLTAGE,
        Command.QUICK_STOP,
    ]
    numbers = sorted({number for _, number in TRANSITIONS.values()})
    assert numbers == [2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 16]


def test_boot_up_and_pdos_only_in_operational() -> None:
    bench = Bench()
    assert hexes(bench.out) == [(0x701, "00")]
    assert bench.drive.nmt_state is NmtState.PRE_OPERATIONAL
    assert bench.send(make_sync()) == []  # no TPDO in pre-operational
    rpdo = can.Message(arbitration_id=0x201, is_extended_id=False, data=bytes(4))
    assert bench.send(rpdo) == [] and bench.drive.stats.malformed == 1
    bench.start()
    frames = bench.send(make_sync())
    assert hexes(frames) == [(0x181, "40 02 00 00 00 00 00 00"), (0x281, "00 00 00 00")]
    bench.send(make_nmt(NmtCommand.STOP, 0))
    assert bench.send(make_sync()) == []
    assert (
        bench.drive.receive(
            can.Message(
                arbitration_id=0x601,
                is_extended_id=False,
                data=bytes.fromhex("40 00 10 00 00 00 00 00"),
            ),
            0,
        )
        == []
    )


def test_power_state_walk_through_every_commanded_transition() -> None:
    bench = Bench()
    bench.drive.store.write_raw(Obj.QUICK_STOP_OPTION, 0, bytes.fromhex("06 00"))
    bench.start()
    walk = [
        (0x06, S.READY_TO_SWITCH_ON),  # 2
        (0x07, S.SWITCHED_ON),  # 3
        (0x0F, S.OPERATION_ENABLED),  # 4
        (0x07, S.SWITCHED_ON),  # 5
        (0x06, S.READY_TO_SWITCH_ON),  # 6
        (0x0F, S.OPERATION_ENABLED),  # 3 + 4
        (0x06, S.READY_TO_SWITCH_ON),  # 8
        (0x00, S.SWITCH_ON_DISABLED),  # 7
        (0x06, S.READY_TO_SWITCH_ON),
        (0x07, S.SWITCHED_ON),
        (0x02, S.SWITCH_ON_DISABLED),  # 10 (quick stop)
        (0x06, S.READY_TO_SWITCH_ON),
        (0x0F, S.OPERATION_ENABLED),
        (0x02, S.QUICK_STOP_ACTIVE),  # 11
        (0x0F, S.OPERATION_ENABLED),  # 16 (0x605A = 6)
        (0x02, S.QUICK_STOP_ACTIVE),
        (0x00, S.SWITCH_ON_DISABLED),  # 12
        (0x0F, S.SWITCH_ON_DISABLED),  # enable operation from SWITCH ON DISABLED: nothing
        (0x06, S.READY_TO_SWITCH_ON),
        (0x0F, S.OPERATION_ENABLED),
        (0x00, S.SWITCH_ON_DISABLED),  # 9
    ]
    for controlword, expected in walk:
        assert bench.state(controlword) is expected, hex(controlword)


def test_rpdo_is_applied_at_the_next_sync() -> None:
    bench = Bench()
    bench.start()
    rpdo = can.Message(
        arbitration_id=0x201, is_extended_id=False, data=bytes.fromhex("06 00 00 00")
    )
    bench.send(rpdo)
    assert state_of(bench.drive.store.get_int(Obj.STATUSWORD)) is S.SWITCH_ON_DISABLED
    bench.send(make_sync())
    assert state_of(bench.drive.store.get_int(Obj.STATUSWORD)) is S.READY_TO_SWITCH_ON


def test_quick_stop_option_ending_in_switch_on_disabled() -> None:
    bench = Bench()
    bench.drive.store.write_raw(Obj.QUICK_STOP_OPTION, 0, bytes.fromhex("02 00"))
    bench.start()
    for controlword in (0x06, 0x07, 0x0F):
        bench.cycle(controlword)
    assert bench.state(0x02) is S.QUICK_STOP_ACTIVE
    assert bench.state(0x02) is S.SWITCH_ON_DISABLED  # quick stop done, transition 12


def test_torque_limit_and_zero_torque_outside_operation_enabled() -> None:
    bench = Bench()
    bench.start()
    bench.drive.store.write_raw(Obj.MAX_CURRENT, 0, (300).to_bytes(2, "little"))
    bench.cycle(0x06, 500)
    bench.cycle(0x07, 500)
    assert bench.plant.torque_permille == 0.0  # SWITCHED ON: no torque
    status = bench.cycle(0x0F, 200)
    assert bench.plant.torque_permille == 200.0
    assert status.statusword == 0x1237  # remote, drive follows the command
    status = bench.cycle(0x0F, -2000)
    assert bench.plant.torque_permille == -300.0  # clamped by 0x6073
    assert status.statusword & 0x0800  # internal limit active
    assert status.current_actual_permille == -300  # echo plant: 1 ‰ torque = 1 ‰ current
    bench.cycle(0x02, 500)
    assert bench.plant.torque_permille == -200.0  # quick stop 0x605A = 2: torque ramp


def test_no_torque_without_cyclic_synchronous_torque_mode() -> None:
    bench = Bench()
    bench.start(mode=0)
    for controlword in (0x06, 0x07, 0x0F):
        bench.cycle(controlword, 100)
    assert bench.drive.state is S.OPERATION_ENABLED and bench.plant.torque_permille == 0.0


def test_feedback_sampled_at_sync() -> None:
    plant = FakeDrivePlant(theta_rad=-3.141592653589793, omega_rad_s=6.283185307179586)
    bench = Bench(plant)
    bench.start()
    status = bench.cycle(0x00)
    assert status.position_actual_inc == -(1 << 16)
    assert bench.drive.store.get_int(Obj.VELOCITY_ACTUAL) == 1 << 17


def test_fault_emcy_and_fault_reset() -> None:
    bench = Bench()
    bench.start()
    for controlword in (0x06, 0x07, 0x0F):
        bench.cycle(controlword, 100)
    assert hexes(bench.drive.inject_fault(0x2310)) == [(0x081, "10 23 03 00 00 00 00 00")]
    assert bench.plant.torque_permille == 0.0
    assert bench.drive.state is S.FAULT_REACTION_ACTIVE
    assert bench.state(0x0F, 100) is S.FAULT  # reaction done at the next SYNC (14)
    assert bench.drive.store.get_int(Obj.ERROR_CODE) == 0x2310
    assert bench.drive.store.get_int(Obj.ERROR_REGISTER) == 0x03
    assert bench.state(0x06) is S.FAULT  # only a fault reset leaves FAULT
    bench.send(
        can.Message(arbitration_id=0x201, is_extended_id=False, data=bytes.fromhex("80 00 00 00"))
    )
    bench.t_ns += MS
    frames = bench.send(make_sync())
    assert (0x081, "00 00 00 00 00 00 00 00") in hexes(frames)  # error reset EMCY
    assert state_of(DriveStatus.decode(frames[-2].data).statusword) is S.SWITCH_ON_DISABLED
    assert bench.drive.store.get_int(Obj.ERROR_REGISTER) == 0
    assert bench.drive.store.get_int(Obj.ERROR_HISTORY, 1) == 0x2310


def test_heartbeat_consumer_timeout_quick_stops_the_drive() -> None:
    bench = Bench()
    bench.drive.store.write_raw(Obj.CONSUMER_HEARTBEAT, 1, (0x7F << 16 | 50).to_bytes(4, "little"))
    bench.drive.store.write_raw(Obj.ABORT_CONNECTION_OPTION, 0, (3).to_bytes(2, "little"))
    bench.drive.store.write_raw(Obj.QUICK_STOP_OPTION, 0, bytes.fromhex("06 00"))
    bench.start()
    assert bench.drive.tick(10 * MS) == []  # not watching before the first heartbeat
    for controlword in (0x06, 0x07, 0x0F):
        bench.cycle(controlword, 100)
    bench.t_ns = 10 * MS
    bench.send(make_heartbeat(0x7F, NmtState.OPERATIONAL))
    assert bench.drive.tick(60 * MS) == []  # exactly 50 ms: still alive
    assert hexes(bench.drive.tick(60 * MS + 1)) == [(0x081, "30 81 11 00 00 00 00 00")]
    assert bench.drive.state is S.QUICK_STOP_ACTIVE and bench.plant.torque_permille == 0.0
    bench.t_ns = 70 * MS
    assert hexes(bench.send(make_heartbeat(0x7F, NmtState.OPERATIONAL))) == [
        (0x081, "00 00 00 00 00 00 00 00")
    ]
    assert bench.state(0x0F) is S.QUICK_STOP_ACTIVE  # unchanged controlword: no transition


def test_heartbeat_loss_with_fault_reaction_needs_the_heartbeat_back_to_reset() -> None:
    bench = Bench()
    bench.drive.store.write_raw(Obj.CONSUMER_HEARTBEAT, 1, (0x7F << 16 | 20).to_bytes(4, "little"))
    bench.start()  # 0x6007 default 1: fault
    bench.send(make_heartbeat(0x7F, NmtState.OPERATIONAL))
    bench.drive.tick(21 * MS)
    assert bench.state(0x00) is S.FAULT
    assert bench.state(0x80) is S.FAULT  # cause still there
    bench.send(make_heartbeat(0x7F, NmtState.OPERATIONAL))
    assert bench.state(0x00) is S.FAULT
    assert bench.state(0x80) is S.SWITCH_ON_DISABLED


def test_rpdo_length_error() -> None:
    bench = Bench()
    bench.start()
    short = can.Message(arbitration_id=0x201, is_extended_id=False, data=bytes(3))
    assert hexes(bench.send(short)) == [(0x081, "10 82 11 00 00 00 00 00")]
    assert bench.send(short) == []  # already active: one EMCY
    good = can.Message(
        arbitration_id=0x201, is_extended_id=False, data=bytes.fromhex("06 00 00 00")
    )
    assert hexes(bench.send(good)) == [(0x081, "00 00 00 00 00 00 00 00")]
    assert bench.drive.active_errors == ()
    assert state_of(DriveStatus.decode(bench.send(make_sync())[0].data).statusword) is (
        S.READY_TO_SWITCH_ON
    )


def test_nmt_reset_node_restores_defaults() -> None:
    bench = Bench()
    bench.start()
    bench.cycle(0x06)
    frames = bench.send(make_nmt(NmtCommand.RESET_NODE, 1))
    assert hexes(frames) == [(0x701, "00")]
    assert bench.drive.store.get_int(Obj.MODES_OF_OPERATION) == 0
    assert bench.drive.state is S.SWITCH_ON_DISABLED
    assert bench.drive.nmt_state is NmtState.PRE_OPERATIONAL


# --- host side --------------------------------------------------------------------------------


def feed(host: DriveHost, statusword: int, t_ns: int) -> None:
    data = DriveStatus(statusword, 0, 0).encode()
    host.receive(can.Message(arbitration_id=0x181, is_extended_id=False, data=data), t_ns)


@pytest.mark.parametrize(
    ("target", "statusword", "controlword"),
    [
        (DriveTarget.ENABLED, 0x0250, 0x06),
        (DriveTarget.ENABLED, 0x0231, 0x07),
        (DriveTarget.ENABLED, 0x0233, 0x0F),
        (DriveTarget.ENABLED, 0x1237, 0x0F),
        (DriveTarget.ENABLED, 0x0217, 0x00),  # re-enable from quick stop via SWITCH ON DISABLED
        (DriveTarget.ENABLED, 0x0218, 0x00),  # never resets a fault by itself
        (DriveTarget.ENABLED, 0x0000, 0x00),
        (DriveTarget.DISABLED, 0x1237, 0x00),
        (DriveTarget.QUICK_STOP, 0x1237, 0x02),
        (DriveTarget.QUICK_STOP, 0x0217, 0x02),
        (DriveTarget.FAULT_RESET, 0x0250, 0x00),
    ],
)
def test_host_chooses_one_transition(
    target: DriveTarget, statusword: int, controlword: int
) -> None:
    host = DriveHost()
    host.request(target)
    feed(host, statusword, 0)
    assert host.step(0).controlword == controlword


def test_host_fault_reset_makes_one_rising_edge() -> None:
    host = DriveHost()
    host.request(DriveTarget.ENABLED)
    feed(host, 0x0233, 0)
    host.step(0)
    feed(host, 0x0218, MS)
    assert host.step(MS).controlword == 0x00
    host.request(DriveTarget.FAULT_RESET)
    assert [host.step(k * MS).controlword for k in (2, 3, 4)] == [0x80, 0x80, 0x80]
    host.request(DriveTarget.FAULT_RESET)  # re-arm: drop bit 7, then a new edge
    assert [host.step(k * MS).controlword for k in (5, 6)] == [0x00, 0x80]
    feed(host, 0x0250, 7 * MS)
    step = host.step(7 * MS)
    assert step.controlword == Controlword.DISABLE_VOLTAGE and step.reached


def test_host_reports_a_transition_timeout_as_data() -> None:
    host = DriveHost(transition_timeout_ns=100 * MS)
    host.request(DriveTarget.ENABLED)
    feed(host, 0x0250, 0)
    assert not host.step(0).timed_out
    step = host.step(100 * MS)
    assert step.waited_ns == 100 * MS and not step.timed_out
    step = host.step(100 * MS + 1)
    assert step.timed_out and not step.reached and step.state is S.SWITCH_ON_DISABLED
    feed(host, 0x0231, 101 * MS)
    step = host.step(101 * MS)  # the drive moved: a new transition, a new timer
    assert step.waited_ns == 0 and not step.timed_out
    assert step.heartbeat is HeartbeatState.WAITING
