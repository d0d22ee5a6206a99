"""The full CAN stack in one process (virtual bus, lockstep) against ``sim`` and the protocol."""

from __future__ import annotations

from collections.abc import Callable

import can
import pytest
from helpers import config, keep_records

from drivers.cia301.error_codes import ErrorCode
from drivers.cia301.nmt import NmtState
from drivers.cia402 import DriveState
from drivers.cia402.reactions import SYNC_LOST_CYCLES
from sea_hil.errors import DeviceError
from sea_hil.runtime.clock import SteppedClocks
from sea_hil.runtime.emulator import PlantEmulator
from sea_hil.runtime.session import InProcessPair
from sea_hil.safety.watchdog import TripReason
from sea_hil.sim import simulate


def assert_current_within_limit(records: list, limit: float) -> None:  # type: ignore[type-arg]
    for r in records:
        assert abs(r.safe.current_permille) <= limit, f"cycle {r.cycle}: {r.safe.current_permille}"


@pytest.mark.parametrize("kind", ["rrc", "l1rrc", "l1rrc-gc"])
@pytest.mark.parametrize("load_kg", [0.75, 1.5, 2.25])
def test_can_run_reproduces_sim_bit_for_bit(
    make_pair: Callable[..., InProcessPair], kind: str, load_kg: float
) -> None:
    cfg = config(**{"controller.kind": kind, "plant.load_kg": load_kg, "scenario.duration_s": 1.0})
    pair = make_pair(cfg)
    records = keep_records(pair.node)
    res = pair.node.execute()
    expected = simulate(cfg)
    assert res.exit_reason == "completed" and res.fault is None
    assert res.cycles == expected.cycles == len(records) == 1000
    # every observation, estimate and command, bit for bit (a digest of each record's repr:
    # exact floats, NaN == NaN)
    assert res.tally.digest is not None and res.tally.digest == expected.digest
    assert res.tally.metrics.result() == expected.metrics() | {"peak_contact_torque_nm": None}
    assert_current_within_limit(records, cfg.safety.current_limit_permille)
    # brought down: zero torque, disabled, NMT stopped
    assert pair.emu.drive.state is DriveState.SWITCH_ON_DISABLED
    assert pair.emu.drive.nmt_state is NmtState.STOPPED
    assert pair.emu.encoder.nmt_state is NmtState.STOPPED
    assert pair.emu.plant.command_permille == 0.0


def test_emulator_lost_latches_stale_feedback_within_three_cycles(
    make_pair: Callable[..., InProcessPair],
) -> None:
    cfg = config(**{"can.feedback_timeout_s": 0.02, "scenario.duration_s": 1.0})

    def pump_until_dead(emu: PlantEmulator) -> None:
        if emu.stats.syncs < 300:
            emu.pump()

    pair = make_pair(cfg, idle=pump_until_dead)
    records = keep_records(pair.node)
    res = pair.node.execute()
    assert res.exit_reason == "fault"
    assert res.fault is not None and res.fault.reason is TripReason.STALE_FEEDBACK
    stale = [r.cycle for r in records if not r.fresh]
    first_stale = stale[0]
    tripped = next(r.cycle for r in records if r.safe.quick_stop)
    assert tripped - first_stale <= 2  # latched on the third stale cycle
    assert all(r.safe.current_permille == 0.0 for r in records if r.cycle >= tripped)
    assert_current_within_limit(records, cfg.safety.current_limit_permille)


def test_injected_drive_fault_latches_with_its_name(
    make_pair: Callable[..., InProcessPair],
) -> None:
    cfg = config(**{"scenario.duration_s": 1.0})

    def inject(emu: PlantEmulator) -> None:
        if emu.stats.syncs == 400:
            emu.inject_fault(int(ErrorCode.CONTINUOUS_OVER_CURRENT))

    pair = make_pair(cfg)
    pair.emu.on_sync = inject
    records = keep_records(pair.node)
    res = pair.node.execute()
    assert res.exit_reason == "fault"
    assert res.fault is not None and res.fault.reason is TripReason.DRIVE_FAULT
    assert "over current" in res.fault.detail.lower()
    assert_current_within_limit(records, cfg.safety.current_limit_permille)


def test_operator_stop_brings_the_drive_down(make_pair: Callable[..., InProcessPair]) -> None:
    cfg = config(**{"scenario.duration_s": 2.0})
    pair = make_pair(cfg)
    node = pair.node

    at_request: list[int] = []

    def stop_half_way(emu: PlantEmulator) -> None:
        if emu.stats.syncs == 500:
            at_request.append(node.result.cycles)
            node.request_stop("SIGINT")

    pair.emu.on_sync = stop_half_way
    res = node.execute()
    assert res.exit_reason == "interrupted"
    # the loop ends after the cycle under way when the stop was asked for
    assert at_request and 0 <= res.cycles - at_request[0] <= 1
    assert pair.emu.drive.state is DriveState.SWITCH_ON_DISABLED
    assert pair.emu.drive.nmt_state is NmtState.STOPPED


def test_controller_heartbeat_loss_quick_stops_the_drive(
    make_pair: Callable[..., InProcessPair],
) -> None:
    """After the controller dies, the drive sends EMCY 0x8130 and quick-stops in time."""
    cfg = config(**{"scenario.duration_s": 0.3})
    # 1 ms of supervision time (both sides) per controller wait
    clocks = SteppedClocks(round(cfg.controller.period_s * 1e9), step_ns=1_000_000)
    pair = make_pair(cfg, clocks=clocks)
    pair.node.bring_up()
    pair.node.run()  # no bring-down: the controller "dies" with the drive enabled
    emu = pair.emu
    assert emu.drive.state is DriveState.OPERATION_ENABLED
    spy = can.Bus(interface="virtual", channel=pair.channel, receive_own_messages=False)
    try:
        timeout_ms = cfg.can.heartbeat_timeout_ms
        t_dead = clocks.supervision_ns()
        while emu.drive.state is DriveState.OPERATION_ENABLED and (
            clocks.supervision_ns() - t_dead < 2e9
        ):
            clocks.advance(1_000_000)
            emu.tick()
        lost_after_ms = (clocks.supervision_ns() - t_dead) / 1e6
        sent = list(iter(lambda: spy.recv(timeout=0), None))
    finally:
        spy.shutdown()
    assert emu.drive.state is DriveState.QUICK_STOP_ACTIVE
    # the consumer time runs from the last heartbeat, sent at most one period before the death
    assert timeout_ms - cfg.can.heartbeat_period_ms <= lost_after_ms <= timeout_ms + 1
    emcy = [m for m in sent if m.arbitration_id == 0x80 + cfg.can.drive_node]
    assert emcy and int.from_bytes(emcy[0].data[0:2], "little") == 0x8130
    # 0x605A = 2: no SYNCs come, so the torque ramps down on the drive's own clock (after
    # SYNC_LOST_CYCLES periods, at 0x6087 = 100 ‰/ms), then SWITCH ON DISABLED
    t_stop = clocks.supervision_ns()
    while emu.drive.state is DriveState.QUICK_STOP_ACTIVE and (
        clocks.supervision_ns() - t_stop < 1e9
    ):
        clocks.advance(1_000_000)
        emu.tick()
    assert emu.drive.state is DriveState.SWITCH_ON_DISABLED
    assert emu.plant.command_permille == 0.0
    ramp_ms = (clocks.supervision_ns() - t_stop) / 1e6
    assert ramp_ms <= SYNC_LOST_CYCLES + cfg.safety.current_limit_permille / 100 + 1


def test_wrong_drive_identity_stops_bring_up_before_enabling(
    make_pair: Callable[..., InProcessPair],
) -> None:
    cfg = config(**{"can.drive_identity": {"vendor_id": 0x0000029C, "product_code": 0x5EA1}})
    pair = make_pair(cfg)
    with pytest.raises(DeviceError, match=r"vendor-ID 0x1018:01 expected 0x0000029C, found 0x0+\b"):
        pair.node.bring_up()
    assert pair.emu.drive.state is DriveState.SWITCH_ON_DISABLED
    assert pair.emu.drive.nmt_state is NmtState.PRE_OPERATIONAL


def test_reversed_link_encoder_with_the_direction_bit_still_equals_sim(
    make_pair: Callable[..., InProcessPair],
) -> None:
    """The emulated encoder mounted reversed; bring-up's 0x6000 bit 0 undoes it, bit for bit."""
    cfg = config(**{"can.encoder_invert_direction": True, "scenario.duration_s": 0.3})
    pair = make_pair(cfg)
    res = pair.node.execute()
    assert res.exit_reason == "completed"
    assert pair.emu.encoder.mounted_inverted and not pair.emu.encoder.inverted
    assert res.tally.digest is not None and res.tally.digest == simulate(cfg).digest
    assert pair.emu.drive.store.get_int(0x1006) == 1000  # the control period, µs
    assert pair.emu.drive.store.get_int(0x60C2, 1) == 1
    assert pair.emu.drive.store.get_int(0x60C2, 2) == -3
