"""The operator's view: ``sea-hil emulate`` and ``sea-hil run`` as two processes on a bus.

Runs on both backends of conftest.py (udp_multicast in a private netns; SocketCAN vcan).
Durations shrink inside the VM, where Python is ~20× slower.
"""

from __future__ import annotations

import json
import math
import signal
from pathlib import Path

import pytest

from sea_hil.config import load_config, override
from sea_hil.sim import simulate

from .conftest import (
    IN_VM,
    SLOW,
    Backend,
    parse_candump,
    wait_for_frame,
    write_config,
)

DURATION_S = 0.6 if IN_VM else 2.0
STEP_CASES = (
    [("rrc", 1.5), ("l1rrc", 2.25)]
    if IN_VM
    else [(k, m) for k in ("rrc", "l1rrc") for m in (0.75, 1.5, 2.25)]
)
NMT, SYNC, HB = 0x000, 0x080, 0x700


def sim_metrics(kind: str, load_kg: float, duration_s: float) -> dict:  # type: ignore[type-arg]
    cfg = override(
        load_config(None),
        "test",
        **{"controller.kind": kind, "plant.load_kg": load_kg, "scenario.duration_s": duration_s},
    )
    return simulate(cfg).metrics()


@pytest.mark.parametrize(("kind", "load_kg"), STEP_CASES)
def test_lockstep_step_matches_sim(
    backend: Backend, kind: str, load_kg: float, tmp_path: Path
) -> None:
    emu = backend.emulate("--lockstep", "--load-kg", str(load_kg))
    code, run = backend.run_json(
        "--lockstep",
        "--controller",
        kind,
        "--duration",
        str(DURATION_S),
    )
    emu.stop()
    assert code == 0, run
    sim = sim_metrics(kind, load_kg, DURATION_S)
    assert run["cycles"] == sim["cycles"] == round(DURATION_S * 1000)
    assert abs(run["static_error_deg"] - sim["static_error_deg"]) < 0.05
    assert abs(run["t50_s"] - sim["t50_s"]) < 0.005
    # lockstep over CAN reproduces the offline loop exactly
    for key in ("static_error_deg", "overshoot_pct", "t50_s", "peak_current_permille"):
        assert run[key] == sim[key], key
    assert run["faults"] == [] and run["exit"] == "completed"


def test_lockstep_with_timing_faults_matches_sim(backend: Backend) -> None:
    """Both nodes get the timing faults; they walk the same seeded schedule as ``sim``."""
    spec = "jitter=normal:200,syncloss=0.01,stall=3@0.6"
    emu = backend.emulate("--lockstep", "--faults", spec)
    code, run = backend.run_json("--lockstep", "--faults", spec, "--duration", str(DURATION_S))
    emu.stop()
    assert code == 0, run
    cfg = override(load_config(None), "test",
                   **{"scenario.duration_s": DURATION_S, "faults.spec": spec})  # fmt: skip
    sim = simulate(cfg).metrics()
    for key in ("static_error_deg", "overshoot_pct", "t50_s", "peak_current_permille"):
        assert run[key] == sim[key], key


@pytest.mark.vm_heavy
def test_two_lockstep_runs_print_identical_json(backend: Backend) -> None:
    outputs = []
    for _ in range(2):
        emu = backend.emulate("--lockstep", "--load-kg", "0.75")
        done = backend.sea_hil(
            "run",
            "--bus",
            backend.bus,
            "--lockstep",
            "--json",
            "--no-log",
            "--controller",
            "l1rrc",
            "--duration",
            str(DURATION_S),
        )
        emu.stop()
        assert done.returncode == 0, done.stderr
        outputs.append(done.stdout)
    assert outputs[0] == outputs[1]


def test_bring_up_frames_on_the_wire(backend: Backend, tmp_path: Path) -> None:
    """SDO configuration, NMT start, SYNC/PDO cycle and bring-down, checked byte by byte."""
    listener = backend.listen()
    emu = backend.emulate("--lockstep")
    code, run = backend.run_json("--lockstep", "--controller", "rrc", "--duration", "0.2")
    assert code == 0, run
    wait_for_frame(listener, NMT, bytes([0x02, 0x02]))  # the NMT stop of the encoder
    emu.stop()
    backend.stop_listener(listener)
    frames = parse_candump(listener.stdout_lines)
    ids = [f.can_id for f in frames]
    # SDO: 0x6060 := 10 (CST) to the drive: expedited download of one byte, 2F 60 60 00 0A
    assert any(f.can_id == 0x601 and f.data[:5] == bytes.fromhex("2F6060000A") for f in frames)
    # and its confirmation from the drive: 60 60 60 00
    assert any(f.can_id == 0x581 and f.data[:4] == bytes.fromhex("60606000") for f in frames)
    # NMT start of node 1 and node 2, then NMT stop of both at the end
    for node in (1, 2):
        assert any(f.can_id == NMT and f.data == bytes([0x01, node]) for f in frames)
        assert any(f.can_id == NMT and f.data == bytes([0x02, node]) for f in frames)
    syncs = [f for f in frames if f.can_id == SYNC]
    assert len(syncs) >= 200 and all(f.data == b"" for f in syncs)
    rpdos = [f for f in frames if f.can_id == 0x201]
    assert rpdos and all(len(f.data) == 4 for f in rpdos)
    # the enabling controlwords 0x06, 0x07, 0x0F go out in order (little-endian u16)
    words = [int.from_bytes(f.data[0:2], "little") for f in rpdos]
    assert [w for i, w in enumerate(words) if i == 0 or words[i - 1] != w][:4] == [
        0x00,
        0x06,
        0x07,
        0x0F,
    ] or [w for i, w in enumerate(words) if i == 0 or words[i - 1] != w][:3] == [0x06, 0x07, 0x0F]
    assert {len(f.data) for f in frames if f.can_id == 0x181} == {8}
    assert {len(f.data) for f in frames if f.can_id == 0x281} == {4}
    assert {len(f.data) for f in frames if f.can_id == 0x182} == {8}
    # the controller's heartbeat (node 0x7F, operational 0x05)
    assert any(f.can_id == HB + 0x7F and f.data == b"\x05" for f in frames)
    assert ids.index(SYNC) < max(i for i, c in enumerate(ids) if c == NMT)


def test_emulator_killed_latches_stale_feedback(backend: Backend, tmp_path: Path) -> None:
    # stale feedback (3 × 0.2 s) must show before the heartbeat consumer's 2 s
    fb_s, hb_ms = (1.0, 20000) if IN_VM else (0.2, 2000)
    cfg = write_config(
        tmp_path, f"can:\n  feedback_timeout_s: {fb_s}\n  heartbeat_timeout_ms: {hb_ms}\n"
    )
    listener = backend.listen()
    emu = backend.emulate("--lockstep")
    run = backend.start_run("--json", "--config", cfg)
    wait_for_frame(listener, 0x201, count=50, timeout_s=60)  # the loop is running
    emu.stop(signal.SIGKILL)
    backend.stop_listener(listener)
    code = run.popen.wait(timeout=60 * SLOW)
    out = json.loads("\n".join(run.stdout_lines) or run.popen.stdout.read())  # type: ignore[union-attr]
    assert code == 1
    assert out["faults"][0]["reason"] == "stale_feedback"
    assert out["faults"][0]["detail"] == "no feedback for 3 cycles"
    assert out["exit"] == "fault"


@pytest.mark.vm_heavy
def test_controller_killed_drive_quick_stops(backend: Backend) -> None:
    listener = backend.listen()
    emu = backend.emulate("--lockstep")  # heartbeats are on the wall clock in any mode
    run = backend.start_run("--controller", "rrc")
    wait_for_frame(listener, 0x201, count=50, timeout_s=60)
    run.stop(signal.SIGKILL)
    wait_for_frame(listener, 0x81, timeout_s=10)  # the drive's EMCY
    status = backend.sea_hil("status", "--bus", backend.bus, "--json", "--listen", "0.3")
    emu.stop()
    backend.stop_listener(listener)
    frames = parse_candump(listener.stdout_lines)
    beats = [f.t_s for f in frames if f.can_id == HB + 0x7F]
    emcy = [f for f in frames if f.can_id == 0x81 and f.data[:2] == bytes.fromhex("3081")]
    assert beats and emcy, "no controller heartbeat or no EMCY 0x8130 on the wire"
    lost_after_s = emcy[0].t_s - max(t for t in beats if t < emcy[0].t_s)
    assert lost_after_s <= 0.300 + 0.150 * SLOW  # consumer time 300 ms (+ scheduling)
    state = json.loads(status.stdout)["drive"]["state"]
    # 0x605A = 2: the torque ramps to zero on the drive's own clock (no SYNCs from a dead
    # controller), then the drive is in SWITCH ON DISABLED
    assert state == "SWITCH ON DISABLED"


@pytest.mark.vm_heavy
def test_sigint_leaves_drive_disabled_and_stopped(backend: Backend) -> None:
    listener = backend.listen()
    emu = backend.emulate("--lockstep")
    run = backend.start_run("--json", "--controller", "l1rrc")
    wait_for_frame(listener, 0x201, count=50, timeout_s=60)
    code = run.stop(signal.SIGINT)
    wait_for_frame(listener, NMT, bytes([0x02, 0x02]))
    emu.stop()
    backend.stop_listener(listener)
    assert code == 130
    frames = parse_candump(listener.stdout_lines)
    stops = [i for i, f in enumerate(frames) if f.can_id == NMT and f.data == b"\x02\x01"]
    assert stops, "no NMT stop to the drive"
    last_status = [f for f in frames[: stops[0]] if f.can_id == 0x181][-1]
    statusword = int.from_bytes(last_status.data[0:2], "little")
    assert statusword & 0x4F == 0x40  # SWITCH ON DISABLED
    last_rpdo = [f for f in frames[: stops[0]] if f.can_id == 0x201][-1]
    assert last_rpdo.data[2:4] == b"\x00\x00"  # zero target torque
    after = [f for f in frames[stops[0] :] if f.can_id == HB + 1]
    assert after and after[-1].data == b"\x04"  # drive heartbeat: NMT STOPPED


def test_status_and_estop(backend: Backend) -> None:
    listener = backend.listen()
    emu = backend.emulate()
    status = backend.sea_hil("status", "--bus", backend.bus, "--json", "--listen", "0.5")
    estop = backend.sea_hil("estop", "--bus", backend.bus, "--json")
    wait_for_frame(listener, NMT, bytes([0x02, 0x00]))
    emu.stop()
    backend.stop_listener(listener)
    assert status.returncode == 0, status.stderr
    s = json.loads(status.stdout)
    assert s["drive"]["name"] and s["encoder"]["name"]
    assert s["drive"]["state"] == "SWITCH ON DISABLED"
    assert math.isclose(s["encoder"]["position_deg"], 0.0, abs_tol=1e-3)
    assert estop.returncode == 0, estop.stderr
    assert json.loads(estop.stdout)["quick_stop"] == "acknowledged"
    frames = parse_candump(listener.stdout_lines)
    assert any(f.can_id == NMT and f.data == b"\x02\x00" for f in frames)  # NMT stop all
    assert any(
        f.can_id == 0x601 and f.data[:4] == bytes.fromhex("2B406000") and f.data[4:6] == b"\x02\x00"
        for f in frames
    )  # SDO 0x6040 := 0x0002


def test_status_without_devices_is_a_bus_error(backend: Backend) -> None:
    done = backend.sea_hil("status", "--bus", backend.bus, "--listen", "0.2")
    assert done.returncode == 3
    assert "no CANopen node answered" in done.stderr


@pytest.mark.vm_heavy
def test_realtime_1khz_for_10_s(backend: Backend, tmp_path: Path) -> None:
    """Real time: the step matches sim, and no deadline is missed beyond the tolerance.

    A stall of this machine must not read as a lost device: staleness is judged over
    safety.realtime_stale_feedback_ms in real time. This shared VM stalls a process for up to
    tens of ms now and then (an empty loop sleeping to the same deadlines shows it too, see
    BENCHMARKS.md), so the test configures a 100 ms tolerance; the figures are printed.
    The collision monitor is off here: on this VM the sample-time jitter shows in σ̂ and can
    read as a contact now and then (a safe false positive, see the notes); the monitor itself
    is tested deterministically in tests/safety.
    """
    if IN_VM:
        pytest.skip("real time is not meaningful under QEMU's software emulation")
    cfg = write_config(
        tmp_path, "safety:\n  deadline_tolerance_us: 100000\ncollision:\n  enabled: false\n"
    )
    emu = backend.emulate("--load-kg", "2.25")
    code, run = backend.run_json("--controller", "l1rrc", "--duration", "10", "--config", cfg)
    emu.stop()
    timing = run["timing"]
    print(
        f"\nreal time 10 s at 1 kHz on {backend.name}: period error p50/p99/max "
        f"{timing['period_error_us']['p50']:.0f}/{timing['period_error_us']['p99']:.0f}/"
        f"{timing['period_error_us']['max']:.0f} µs, missed {timing['missed_deadlines']}, "
        f"feedback latency p99 {timing['feedback_latency_us']['p99']:.0f} µs, "
        f"{timing['scheduler']}"
    )
    assert code == 0, run["faults"]
    assert run["cycles"] >= 9900
    assert timing["missed_deadlines"] == 0
    sim = sim_metrics("l1rrc", 2.25, 10.0)
    assert abs(run["static_error_deg"] - sim["static_error_deg"]) < 0.05
    assert abs(run["t50_s"] - sim["t50_s"]) < 0.005
