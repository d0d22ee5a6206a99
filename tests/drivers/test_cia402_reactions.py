"""The emulated drive's stop reactions (0x605A–0x605E), torque limit 0x6072 and value ranges."""

from __future__ import annotations

import can
import pytest
from drivers_harness import FakeDrivePlant
from test_cia402_state_machine import Bench

from drivers.cia301.nmt import NmtState, make_heartbeat
from drivers.cia301.sdo_codec import AbortCode
from drivers.cia402 import DriveState, Obj
from drivers.cia402.reactions import SYNC_LOST_CYCLES

S = DriveState
MS = 1_000_000


def write(bench: Bench, index: int, subindex: int, value: int, size: int = 2) -> None:
    bench.drive.store.write_raw(index, subindex, value.to_bytes(size, "little", signed=True))


def enabled(torque: int = 500, **options: int) -> Bench:
    """A drive in OPERATION ENABLED applying ``torque`` ‰ (1 ms SYNCs, 0x6087 100 ‰/ms)."""
    bench = Bench(FakeDrivePlant())
    for name, value in options.items():
        write(bench, int(Obj[name]), 0, value)
    bench.start()
    for controlword in (0x06, 0x07, 0x0F):
        bench.cycle(controlword, torque)
    assert bench.drive.state is S.OPERATION_ENABLED and bench.plant.torque_permille == torque
    return bench


def ramp(bench: Bench, controlword: int, cycles: int) -> list[tuple[float, DriveState]]:
    """(torque handed to the plant, state) after each of ``cycles`` SYNCs."""
    out = []
    for _ in range(cycles):
        bench.cycle(controlword, 500)
        out.append((bench.plant.torque_permille, bench.drive.state))
    return out


def test_quick_stop_option_2_ramps_the_torque_then_switches_on_disabled() -> None:
    bench = enabled(350)
    assert ramp(bench, 0x02, 4) == [
        (250.0, S.QUICK_STOP_ACTIVE),  # 100 ‰ per 1 ms SYNC: 0x6087 × 0x1006 (0: 1 ms)
        (150.0, S.QUICK_STOP_ACTIVE),
        (50.0, S.QUICK_STOP_ACTIVE),
        (0.0, S.SWITCH_ON_DISABLED),  # the target torque is ignored throughout
    ]


def test_quick_stop_option_6_ramps_and_stays_and_option_0_cuts_at_once() -> None:
    bench = enabled(-150, QUICK_STOP_OPTION=6)
    assert ramp(bench, 0x02, 3) == [
        (-50.0, S.QUICK_STOP_ACTIVE),
        (0.0, S.QUICK_STOP_ACTIVE),
        (0.0, S.QUICK_STOP_ACTIVE),
    ]
    assert ramp(bench, 0x0F, 1) == [(500.0, S.OPERATION_ENABLED)]  # transition 16
    bench = enabled(400, QUICK_STOP_OPTION=0)
    assert ramp(bench, 0x02, 2) == [(0.0, S.QUICK_STOP_ACTIVE), (0.0, S.SWITCH_ON_DISABLED)]


def test_ramp_step_follows_the_cycle_period_and_the_torque_slope() -> None:
    bench = enabled(1000)
    write(bench, Obj.CYCLE_PERIOD, 0, 2000, size=4)  # 2 ms per SYNC
    write(bench, Obj.TORQUE_SLOPE, 0, 50_000, size=4)  # 50 ‰/ms
    assert [t for t, _ in ramp(bench, 0x02, 10)] == [900.0, 800.0, 700.0, 600.0, 500.0,
                                                     400.0, 300.0, 200.0, 100.0, 0.0]  # fmt: skip
    assert bench.drive.state is S.SWITCH_ON_DISABLED


def test_shutdown_and_disable_operation_options() -> None:
    bench = enabled(250, SHUTDOWN_OPTION=1)
    assert ramp(bench, 0x06, 3) == [
        (150.0, S.OPERATION_ENABLED),  # transition 8 waits for the ramp
        (50.0, S.OPERATION_ENABLED),
        (0.0, S.READY_TO_SWITCH_ON),
    ]
    bench = enabled(250)  # 0x605B default 0: disable drive function at once
    assert ramp(bench, 0x06, 1) == [(0.0, S.READY_TO_SWITCH_ON)]
    bench = enabled(150)  # 0x605C default 1: ramp, then SWITCHED ON (transition 5)
    assert ramp(bench, 0x07, 2) == [(50.0, S.OPERATION_ENABLED), (0.0, S.SWITCHED_ON)]
    bench = enabled(150, DISABLE_OPERATION_OPTION=0)
    assert ramp(bench, 0x07, 1) == [(0.0, S.SWITCHED_ON)]


def test_halt_ramps_to_zero_and_stays_enabled() -> None:
    bench = enabled(250)  # 0x605D default 1: slow-down ramp
    assert ramp(bench, 0x10F, 4) == [
        (150.0, S.OPERATION_ENABLED),
        (50.0, S.OPERATION_ENABLED),
        (0.0, S.OPERATION_ENABLED),
        (0.0, S.OPERATION_ENABLED),
    ]
    assert ramp(bench, 0x0F, 1) == [(500.0, S.OPERATION_ENABLED)]  # halt released
    bench = enabled(250, HALT_OPTION=3)  # current limit: torque off at once
    assert ramp(bench, 0x10F, 1) == [(0.0, S.OPERATION_ENABLED)]


def test_fault_reaction_option() -> None:
    bench = enabled(250, FAULT_REACTION_OPTION=2)
    bench.drive.inject_fault(0x2310)
    assert bench.drive.state is S.FAULT_REACTION_ACTIVE and bench.plant.torque_permille == 150.0
    assert bench.drive.powering  # the brake stays released while the torque ramps
    assert ramp(bench, 0x0F, 2) == [(50.0, S.FAULT_REACTION_ACTIVE), (0.0, S.FAULT)]
    assert not bench.drive.powering
    bench = enabled(250)  # 0x605E default 0: torque off at once, FAULT at the next SYNC
    bench.drive.inject_fault(0x2310)
    assert bench.plant.torque_permille == 0.0
    assert ramp(bench, 0x0F, 1) == [(0.0, S.FAULT)]


def test_ramp_runs_on_the_drive_clock_when_syncs_stop() -> None:
    bench = enabled(2000, MAX_CURRENT=2000, MAX_TORQUE=2000)
    bench.cycle(0x02, 0)  # quick stop; then the master falls silent
    assert bench.plant.torque_permille == 1900.0
    t = bench.t_ns
    bench.drive.tick(t + (SYNC_LOST_CYCLES - 1) * MS)
    assert bench.plant.torque_permille == 1900.0  # SYNCs may still come
    bench.drive.tick(t + SYNC_LOST_CYCLES * MS)
    assert bench.plant.torque_permille == 900.0  # one step per elapsed period
    bench.drive.tick(t + (SYNC_LOST_CYCLES + 9) * MS)
    assert bench.plant.torque_permille == 900.0
    bench.drive.tick(t + 2 * SYNC_LOST_CYCLES * MS)
    assert bench.plant.torque_permille == 0.0 and bench.drive.state is S.SWITCH_ON_DISABLED


def test_max_torque_limits_the_applied_torque() -> None:
    bench = enabled(100)
    write(bench, Obj.MAX_TORQUE, 0, 250)  # below 0x6073 = 1000
    status = bench.cycle(0x0F, 900)
    assert bench.plant.torque_permille == 250.0 and status.statusword & 0x0800
    status = bench.cycle(0x0F, -900)
    assert bench.plant.torque_permille == -250.0
    write(bench, Obj.MAX_CURRENT, 0, 200)  # the lower of the two limits
    bench.cycle(0x0F, 900)
    assert bench.plant.torque_permille == 200.0


def test_error_behaviour_on_a_lost_heartbeat() -> None:
    bench = enabled(0)
    bench.drive.store.write_raw(Obj.CONSUMER_HEARTBEAT, 1, (0x7F << 16 | 20).to_bytes(4, "little"))
    bench.drive.store.write_raw(Obj.ERROR_BEHAVIOUR, 1, bytes((2,)))  # stopped
    bench.send(make_heartbeat(0x7F, NmtState.OPERATIONAL))
    bench.drive.tick(bench.t_ns + 21 * MS)
    assert bench.drive.nmt_state is NmtState.STOPPED


def sdo_write(bench: Bench, index: int, subindex: int, data: bytes) -> bytes:
    command = 0x23 | (4 - len(data)) << 2
    request = bytes((command,)) + index.to_bytes(2, "little") + bytes((subindex,))
    request += data.ljust(4, b"\0")
    msg = can.Message(arbitration_id=0x601, is_extended_id=False, data=request)
    (response,) = bench.send(msg)
    return bytes(response.data)


@pytest.mark.parametrize(
    ("index", "subindex", "data", "code"),
    [
        (0x6073, 0, (32768).to_bytes(2, "little"), AbortCode.VALUE_TOO_HIGH),
        (0x6072, 0, (40000).to_bytes(2, "little"), AbortCode.VALUE_TOO_HIGH),
        (0x605A, 0, (9).to_bytes(2, "little"), AbortCode.VALUE_TOO_HIGH),
        (0x605A, 0, (-1).to_bytes(2, "little", signed=True), AbortCode.VALUE_TOO_LOW),
        (0x605D, 0, (0).to_bytes(2, "little"), AbortCode.VALUE_TOO_LOW),
        (0x60C2, 2, (-7).to_bytes(1, "little", signed=True), AbortCode.VALUE_TOO_LOW),
        (0x1005, 0, (0x81).to_bytes(4, "little"), AbortCode.VALUE_TOO_HIGH),
        (0x1029, 1, bytes((3,)), AbortCode.VALUE_TOO_HIGH),
        (0x6087, 0, (0).to_bytes(4, "little"), AbortCode.VALUE_TOO_LOW),
        (0x6060, 0, bytes((4,)), AbortCode.INVALID_VALUE),  # in range, not supported
    ],
)
def test_sdo_server_refuses_out_of_range_values(
    index: int, subindex: int, data: bytes, code: int
) -> None:
    bench = Bench()
    before = bench.drive.store.get(index, subindex)
    response = sdo_write(bench, index, subindex, data)
    assert response[0] == 0x80 and int.from_bytes(response[4:8], "little") == code
    assert bench.drive.store.get(index, subindex) == before  # not stored
    assert sdo_write(bench, 0x6073, 0, (32767).to_bytes(2, "little"))[0] == 0x60  # the top
