"""Host and emulated devices on python-can's virtual bus, lockstep (t_ns = k · 1 ms)."""

from __future__ import annotations

import math

import pytest
from drivers_harness import MS, FakeDrivePlant, FakeEncoderPlant, Lockstep

from drivers.cia301 import BusSdoClient, HeartbeatState, NmtCommand, NmtState, send_nmt
from drivers.cia402 import (
    DriveHost,
    DriveSetup,
    DriveState,
    DriveTarget,
    EmulatedDrive,
    configure_drive,
)
from drivers.cia402 import load_od as drive_od
from drivers.cia406 import EmulatedEncoder, EncoderHost, EncoderSetup, configure_encoder
from drivers.cia406 import load_od as encoder_od


class Rig:
    """Drive + encoder, configured and started over the bus, the drive enabled."""

    def __init__(self, open_bus) -> None:  # type: ignore[no-untyped-def]
        self.plant = FakeDrivePlant(theta_rad=math.pi / 2, omega_rad_s=1.0)
        self.link = FakeEncoderPlant(q_rad=0.25, q_dot_rad_s=-0.5)
        self.drive = EmulatedDrive(self.plant)
        self.encoder = EmulatedEncoder(self.link, increments_per_rev=1 << 12)
        self.host = DriveHost()
        self.encoder_host = EncoderHost()
        host_bus = open_bus("host")
        self.loop = Lockstep(host_bus, open_bus("device"), [self.drive, self.encoder],
                             [self.host, self.encoder_host])  # fmt: skip
        self.loop.boot()

        def client(node_id: int, od) -> BusSdoClient:  # type: ignore[no-untyped-def]
            return BusSdoClient(host_bus, node_id, od, on_idle=self.loop.idle,
                                on_other=lambda m: self.loop.hosts[0].receive(m, self.loop.t_ns)
                                or self.loop.hosts[1].receive(m, self.loop.t_ns),
                                clock_ns=self.loop.clock_ns)  # fmt: skip

        configure_drive(client(1, drive_od(1)), DriveSetup(max_current_permille=800))
        configure_encoder(client(2, encoder_od(2)), EncoderSetup())  # 2^19: overrides 2^12
        send_nmt(host_bus, NmtCommand.START, 0)
        self.loop.serve()

    def enable(self) -> int:
        self.host.request(DriveTarget.ENABLED)
        return self.loop.run_until(lambda: self.host.state is DriveState.OPERATION_ENABLED,
                                   self.host)  # fmt: skip


def test_configure_enable_command_and_read_feedback(open_bus) -> None:  # type: ignore[no-untyped-def]
    rig = Rig(open_bus)
    assert rig.encoder.increments_per_rev == 1 << 19
    assert rig.enable() == 4  # feedback, then SOD → RTSO → SO → OE, one transition per cycle
    loop, host = rig.loop, rig.host
    loop.cycle(host, 500.0)
    assert rig.plant.torque_permille == 0.0  # RPDO latched, applied at the next SYNC
    loop.cycle(host, 500.0)
    assert rig.plant.torque_permille == 500.0
    loop.cycle(host, 5000.0)
    loop.cycle(host, 5000.0)
    assert rig.plant.torque_permille == 800.0  # 0x6073 from bring-up

    fb = host.feedback
    assert fb.state is DriveState.OPERATION_ENABLED and fb.t_ns == loop.t_ns
    assert fb.current_actual_permille == 800
    assert fb.position_actual_inc == 1 << 15
    assert fb.position_rad == pytest.approx(math.pi / 2, abs=2 * math.pi / (1 << 17))
    assert fb.velocity_rad_s == pytest.approx(1.0, abs=2 * math.pi / (1 << 17))
    assert fb.velocity_t_ns == loop.t_ns and fb.samples == 8

    link = rig.encoder_host.feedback
    assert link.t_ns == loop.t_ns and link.samples == 8
    assert link.position_rad == pytest.approx(0.25, abs=2 * math.pi / (1 << 19))
    assert link.velocity_rad_s == pytest.approx(-0.5, abs=2 * math.pi / (1 << 19))

    for _ in range(10):  # the producers (10 ms) were configured during bring-up
        loop.cycle(host, 0.0)
    assert host.nmt_state is rig.encoder_host.nmt_state is NmtState.OPERATIONAL
    assert host.check_heartbeat(loop.t_ns) is HeartbeatState.ALIVE
    assert rig.encoder_host.check_heartbeat(loop.t_ns) is HeartbeatState.ALIVE
    for node in (host, rig.encoder_host):
        assert node.stats.malformed == node.stats.unknown == node.stats.internal_errors == 0


def test_injected_fault_is_reported_by_name_and_reset(open_bus) -> None:  # type: ignore[no-untyped-def]
    rig = Rig(open_bus)
    rig.enable()
    loop, host = rig.loop, rig.host
    loop.cycle(host, 300.0)
    loop.cycle(host, 300.0)
    loop.device_bus.send(rig.drive.inject_fault(0x2310, loop.t_ns)[0])
    step = loop.cycle(host, 300.0)
    assert step is not None and step.fault is not None
    assert step.fault.name == "continuous over current" and step.fault.error_register == 0x03
    assert rig.plant.torque_permille == 0.0
    assert host.state is DriveState.FAULT
    step = loop.cycle(host)
    assert step is not None and step.interrupted and not step.reached
    assert step.controlword == 0x02  # held: ENABLED neither resets a fault nor re-enables

    host.request(DriveTarget.FAULT_RESET)
    loop.run_until(lambda: host.state is DriveState.SWITCH_ON_DISABLED, host, limit=5)
    assert host.active_faults == () and host.last_fault is None
    assert [e.error_code for e in host.emcy_history] == [0x2310, 0x0000]
    assert rig.enable() == 4


def test_drive_heartbeat_loss_is_detected_by_the_host(open_bus) -> None:  # type: ignore[no-untyped-def]
    rig = Rig(open_bus)
    rig.enable()
    loop, host = rig.loop, rig.host
    for _ in range(20):
        loop.cycle(host)
    rig.drive.power_off()
    last = host.heartbeat.last_t_ns
    assert last is not None
    loop.run_until(lambda: host.heartbeat.state is HeartbeatState.TIMED_OUT, host, limit=100)
    detected = loop.t_ns - last
    assert 50 * MS < detected <= 51 * MS  # consumer time 50 ms, checked once per 1 ms cycle
    assert host.feedback.t_ns < loop.t_ns - 40 * MS  # feedback is stale too


def test_controller_heartbeat_loss_quick_stops_the_drive(open_bus) -> None:  # type: ignore[no-untyped-def]
    rig = Rig(open_bus)
    rig.enable()
    loop, host = rig.loop, rig.host
    loop.run_until(lambda: rig.plant.torque_permille == 200.0, host, torque_permille=200.0)
    loop.controller_alive = False
    last = loop.last_beat_ns
    assert last is not None
    loop.run_until(lambda: host.last_fault is not None, host, limit=100, torque_permille=200.0)
    assert host.last_fault is not None
    assert host.last_fault.name == "heartbeat/life guard error"
    assert 50 * MS < host.last_fault.t_ns - last <= 51 * MS
    # 0x6007 = 3 from bring-up: quick stop; 0x605A = 2: the torque ramps down at 0x6087 =
    # 100 000 ‰/s, 100 ‰ per 1 ms SYNC (0x1006 from bring-up), then SWITCH ON DISABLED
    assert rig.plant.torque_permille == 100.0
    loop.cycle(host, 200.0)  # the ramp ends at this SYNC, before its TPDO
    assert host.state is DriveState.SWITCH_ON_DISABLED
    assert rig.plant.torque_permille == 0.0

    for _ in range(20):
        step = loop.cycle(host)
        assert step is not None and step.interrupted
        assert host.state is DriveState.SWITCH_ON_DISABLED and rig.plant.torque_permille == 0.0
    loop.controller_alive = True
    loop.run_until(lambda: host.active_faults == (), host, limit=20)
    assert host.state is DriveState.SWITCH_ON_DISABLED  # no automatic re-enable
    assert rig.enable() == 4  # re-requested: SOD → RTSO → SO → OE
