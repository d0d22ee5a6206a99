"""Whole runs as the CLI starts them: recording, the two nodes, in-process lockstep, metrics."""

from __future__ import annotations

import datetime as _dt
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, suppress
from dataclasses import asdict
from pathlib import Path
from typing import Any

import can

from sea_hil import build
from sea_hil.config import Config, to_yaml
from sea_hil.cycle import CycleRecord
from sea_hil.record import metadata as md
from sea_hil.record.recorder import NullRecorder, Recorder, RecordSink
from sea_hil.record.schemas import LogEvent, LogLevel, add_sea_channels
from sea_hil.runtime.bus import BusSpec
from sea_hil.runtime.busstats import frame_bits
from sea_hil.runtime.controller import ControllerNode, RunOptions, RunResult
from sea_hil.runtime.emulator import EmulatorNode
from sea_hil.sim import SimResult, result_metrics

RUNS_DIR = Path("runs")


def default_log_path(command: str, now: _dt.datetime | None = None) -> Path:
    """runs/YYYYmmdd-HHMMSS-<command>.mcap (the folder is git-ignored)."""
    stamp = (now or _dt.datetime.now()).strftime("%Y%m%d-%H%M%S-%f")[:-3]
    return RUNS_DIR / f"{stamp}-{command}.mcap"


def open_recorder(
    path: Path | None,
    cfg: Config,
    argv: Sequence[str],
    spec: BusSpec | None,
    config_files: Sequence[str] = (),
) -> RecordSink:
    """A Recorder writing ``path`` with the run's metadata, or a NullRecorder for None.

    Raises RecordError when the file cannot be created.
    """
    if path is None:
        return NullRecorder()
    path.parent.mkdir(parents=True, exist_ok=True)
    controller = build.make_controller(cfg)
    params: dict[str, object] = {"name": controller.name, **asdict(cfg.controller)}
    gains = getattr(controller, "gains", None)
    if gains is not None:
        params.update({f"gain_{k}": v for k, v in asdict(gains).items()})
    attachments = []
    for f in config_files:
        with suppress(OSError):  # it was read moments ago by load_config
            attachments.append((f, md.CONFIG_MEDIA_TYPE, Path(f).read_bytes()))
    return Recorder(
        path,
        metadata={
            md.RUN: md.run_metadata(
                argv, spec.interface if spec else "none", spec.channel if spec else "none"
            ),
            md.CONFIG: {"yaml": to_yaml(cfg), "source": " + ".join(config_files) or "defaults"},
            md.CONTROLLER: params,
        },
        attachments=attachments,
    )


@contextmanager
def stop_on_signals(stop: Callable[[str], None]) -> Iterator[None]:
    """SIGINT and SIGTERM call ``stop(name)`` instead of killing the process."""
    previous = {}

    def handler(signum: int, _frame: object) -> None:
        stop(signal.Signals(signum).name)

    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def cyclic_bus_load_pct(cfg: Config) -> float:
    """Load of one cycle's frames (SYNC, RPDO1, 3 TPDOs) at the configured rate and bitrate."""
    bits = frame_bits(0) + frame_bits(4) + frame_bits(8) + frame_bits(4) + frame_bits(8)
    return 100.0 * bits / (cfg.controller.period_s * cfg.bus.bitrate)


def run_summary(res: RunResult) -> dict[str, Any]:
    """``run --json``: the sim metrics, plus timing and bus figures.

    In lockstep every figure is a function of the cycle data alone, so two runs print
    identical JSON; wall-clock timing and frame counts (heartbeats are wall-clock) are only
    reported in real time (the MCAP log has them in both modes).
    """
    m = result_metrics(res.cfg, res.records, None)
    m["mode"] = "lockstep" if res.lockstep else "realtime"
    m["exit"] = res.exit_reason
    m["bus"] = {"cyclic_bus_load_pct": round(cyclic_bus_load_pct(res.cfg), 2),
                "send_errors": res.bus.send_errors}
    if not res.lockstep:
        m["timing"] = res.timing.summary()
        m["bus"].update(res.bus.summary(res.wall_s, 0, 0))
        if res.realtime is not None:
            m["timing"]["scheduler"] = res.realtime.scheduler
            m["timing"]["affinity"] = res.realtime.affinity
    return m


def record_sim(sink: RecordSink, result: SimResult) -> None:
    """Log an offline run: one state message per cycle, the fault as an event."""
    ch = add_sea_channels(sink)
    for r in result.records:
        sink.put(ch.state, r.t_ns, r)
    for f in result.metrics()["faults"]:
        t = round(f["t_s"] * 1e9)
        sink.put(ch.events, t, LogEvent(t, int(LogLevel.ERROR), f"{f['reason']}: {f['detail']}"))


def status_printer(stream: Any = None) -> Callable[[CycleRecord], None] | None:
    """A one-line live status on a terminal (stderr); None when it is not a terminal."""
    out = stream or sys.stderr
    if not out.isatty():
        return None

    def show(rec: CycleRecord) -> None:
        st = rec.safe.status
        fault = "none" if st.ok else f"{st.reason.name.lower() if st.reason else ''}"
        out.write(
            f"\r t {rec.t_s:7.2f} s  q {rec.q_rad * 57.29578:7.2f}°  q_d "
            f"{rec.q_d_rad * 57.29578:7.2f}°  I {rec.safe.current_permille:7.0f} ‰  "
            f"faults {fault:<16}"
        )
        out.flush()

    return show


def run_in_process(
    cfg: Config,
    channel: str,
    *,
    recorder: RecordSink | None = None,
    on_emulator: Callable[[EmulatorNode], None] | None = None,
) -> tuple[RunResult, EmulatorNode]:
    """Controller and emulator in one process on a ``virtual`` bus, lockstep, one thread.

    The controller pumps the emulator whenever it waits, so nothing races and the run is
    deterministic (bit-identical to ``sim``).
    """
    ctrl_bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
    emu_bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
    try:
        emu = EmulatorNode(cfg, emu_bus, lockstep=True)
        if on_emulator is not None:
            on_emulator(emu)
        emu.boot()
        node = ControllerNode(cfg, ctrl_bus, RunOptions(lockstep=True, on_idle=emu.pump,
                                                       recorder=recorder))
        with stop_on_signals(node.request_stop):
            res = node.execute()
        return res, emu
    finally:
        ctrl_bus.shutdown()
        emu_bus.shutdown()
