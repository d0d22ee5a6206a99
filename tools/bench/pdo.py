"""Figure 3: our PDO encode/decode per cycle against the ``canopen`` package's PDO path."""

from __future__ import annotations

import time
from typing import Any

import can
import canopen

from drivers.cia402 import EDS_PATH as DRIVE_EDS
from drivers.cia402 import DriveHost, DriveStatus, DriveVelocity
from drivers.cia406 import EDS_PATH as ENCODER_EDS
from drivers.cia406 import EncoderHost
from drivers.cia406.pdo import EncoderSample
from tools.bench.common import med


class _NullBus:
    """A bus that accepts frames and drops them (both codecs pay the same for a send)."""

    channel_info = "null"

    def send(self, msg: Any, timeout: float | None = None) -> None:
        del msg, timeout


def bench_pdo(cycles: int, repeats: int) -> dict[str, Any]:
    """One cycle's PDO work on the host: encode RPDO1, decode drive TPDO1/TPDO2 + encoder TPDO1.

    Ours: DriveHost.make_rpdo and HostNode.receive (every frame to both hosts, as the
    controller loop does) then the feedback values. canopen: RemoteNode PDO maps read from the
    same EDS files; ``.raw`` writes + ``transmit()``, ``network.notify`` + ``.raw`` reads.
    """


    frames = [
        can.Message(arbitration_id=0x181, is_extended_id=False,
                    data=DriveStatus(0x1237, -120, 123456).encode()),
        can.Message(arbitration_id=0x281, is_extended_id=False,
                    data=DriveVelocity(-4567).encode()),
        can.Message(arbitration_id=0x182, is_extended_id=False,
                    data=EncoderSample(654321, 999).encode()),
    ]  # fmt: skip
    bus = _NullBus()

    drive, encoder = DriveHost(1), EncoderHost(2)
    hosts = (drive, encoder)

    def ours(k: int) -> tuple[float, ...]:
        for msg in frames:
            for h in hosts:
                h.receive(msg, k)
        fb, efb = drive.feedback, encoder.feedback
        bus.send(drive.make_rpdo(k % 500))
        return (fb.statusword, fb.current_actual_permille, fb.position_actual_inc,
                fb.velocity_actual_inc_s, efb.position_inc, efb.speed_inc_s)  # fmt: skip

    network = canopen.Network(bus)  # type: ignore[arg-type]
    nodes = [canopen.RemoteNode(1, str(DRIVE_EDS)), canopen.RemoteNode(2, str(ENCODER_EDS))]
    for node in nodes:
        network.add_node(node)
        node.tpdo.read(from_od=True)  # type: ignore[no-untyped-call]
        node.rpdo.read(from_od=True)  # type: ignore[no-untyped-call]
        node.tpdo.subscribe()  # type: ignore[no-untyped-call]
    d_t1, d_t2, e_t1 = nodes[0].tpdo[1], nodes[0].tpdo[2], nodes[1].tpdo[1]
    rpdo = nodes[0].rpdo[1]
    cw, torque = rpdo["Controlword"], rpdo["Target torque"]
    sw, cur, pos = d_t1["Statusword"], d_t1["Current actual value"], d_t1["Position actual value"]
    vel = d_t2["Velocity actual value"]
    epos, espeed = e_t1[0], e_t1[1]

    def theirs(k: int) -> tuple[float, ...]:
        for msg in frames:
            network.notify(msg.arbitration_id, msg.data, k * 1e-3)
        values = (sw.raw, cur.raw, pos.raw, vel.raw, epos.raw, espeed.raw)
        cw.raw = 0x0F
        torque.raw = k % 500
        rpdo.transmit()
        return values

    assert ours(1) == theirs(1), (ours(1), theirs(1))  # same mapping, same values
    res: dict[str, list[float]] = {"ours": [], "canopen": []}
    for _ in range(repeats):
        for name, fn in (("ours", ours), ("canopen", theirs)):
            t0 = time.perf_counter_ns()
            for k in range(cycles):
                fn(k)
            res[name].append((time.perf_counter_ns() - t0) * 1e-3 / cycles)
    o, c = med(res["ours"]), med(res["canopen"])
    return {"ours_us": o, "canopen_us": c, "ratio": c / o}
