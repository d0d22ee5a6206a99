"""Heartbeat consumer and producer semantics (CiA 301 §7.2.8.3.2), t_ns passed in."""

from __future__ import annotations

import can

from drivers.cia301 import HeartbeatMonitor, HeartbeatProducer, HeartbeatState, NmtState
from drivers.cia402 import DriveHost, DriveState, DriveStatus

MS = 1_000_000


def test_monitor_starts_at_the_first_heartbeat_and_times_out_after_the_consumer_time() -> None:
    monitor = HeartbeatMonitor(1, 50 * MS)
    assert monitor.state is HeartbeatState.WAITING
    assert not monitor.poll(10_000 * MS)  # never heard: nothing to time out
    monitor.on_heartbeat(NmtState.OPERATIONAL, 100 * MS)
    assert not monitor.poll(150 * MS) and monitor.state is HeartbeatState.ALIVE
    assert monitor.poll(150 * MS + 1) and monitor.state is HeartbeatState.TIMED_OUT
    assert not monitor.poll(300 * MS)  # reported once
    assert monitor.on_heartbeat(NmtState.OPERATIONAL, 301 * MS)  # recovered
    assert monitor.timeouts == 1


def test_boot_up_is_not_a_heartbeat() -> None:
    monitor = HeartbeatMonitor(1, 50 * MS)
    monitor.on_heartbeat(NmtState.OPERATIONAL, 0)
    monitor.on_heartbeat(NmtState.BOOT_UP, 10 * MS)
    assert monitor.state is HeartbeatState.WAITING and not monitor.poll(100 * MS)
    assert HeartbeatMonitor(1, 0).state is HeartbeatState.DISABLED


def test_producer_period_and_re_anchoring() -> None:
    producer = HeartbeatProducer(0x7F, 10 * MS)
    sent = [t for t in range(0, 35 * MS, MS) if producer.poll(t) is not None]
    assert sent == [0, 10 * MS, 20 * MS, 30 * MS]
    beat = producer.poll(100 * MS)  # fell behind: one beat, then every 10 ms from here
    assert beat is not None and (beat.arbitration_id, bytes(beat.data)) == (0x77F, b"\x05")
    assert producer.poll(105 * MS) is None and producer.poll(110 * MS) is not None
    producer.restart(0)
    assert producer.poll(200 * MS) is None


def test_host_forgets_the_drive_state_on_boot_up() -> None:
    host = DriveHost()
    tpdo1 = DriveStatus(0x1237, 0, 0).encode()
    host.receive(can.Message(arbitration_id=0x181, is_extended_id=False, data=tpdo1), 0)
    host.receive(can.Message(arbitration_id=0x701, is_extended_id=False, data=b"\x05"), 0)
    assert host.state is DriveState.OPERATION_ENABLED and host.nmt_state is NmtState.OPERATIONAL
    host.receive(can.Message(arbitration_id=0x701, is_extended_id=False, data=b"\x00"), MS)
    assert host.state is DriveState.UNKNOWN and host.nmt_state is NmtState.PRE_OPERATIONAL
    assert host.boot_ups == 1 and host.heartbeat.state is HeartbeatState.WAITING
