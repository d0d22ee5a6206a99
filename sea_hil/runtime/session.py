"""Whole runs as the CLI starts them: recording, the two nodes (fault injection wired in here),
in-process lockstep, metrics."""

from __future__ import annotations

import datetime as _dt
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, suppress
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import can

from sea_hil import build
from sea_hil.config import Config, to_yaml
from sea_hil.cycle import CycleRecord
from sea_hil.record import metadata as md
from sea_hil.record.cyclelog import CycleLogger
from sea_hil.record.recorder import NullRecorder, Recorder, RecordSink
from sea_hil.runtime.bus import BusSpec
from sea_hil.runtime.clock import Clocks, VirtualClocks, with_timing_faults
from sea_hil.runtime.controller import ControllerNode, RunOptions, RunResult
from sea_hil.runtime.emulator import PlantEmulator
from sea_hil.runtime.inject.device_filter import device_injector
from sea_hil.runtime.inject.host_bus import wrap_host_bus
from sea_hil.sim import SimResult, simulate
from sea_hil.summary.run import OUTCOME, Outcome, run_summary_of
from sea_hil.summary.run import cyclic_bus_load_pct as cyclic_bus_load_pct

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
    *,
    block: bool = False,
) -> RecordSink:
    """A Recorder writing ``path`` with the run's metadata, or a NullRecorder for None.

    ``block``: an offline run (sim, lockstep) waits for the recorder rather than drop.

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
        block=block,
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


def run_outcome(res: RunResult, log_dropped: int = 0) -> Outcome:
    """How the run ended and its non-per-cycle counts (the ``sea_hil.outcome`` record)."""
    rt = res.realtime
    return Outcome(
        mode="lockstep" if res.lockstep else "realtime",
        exit_reason=res.exit_reason,
        cycles=res.cycles,
        send_errors=res.bus.send_errors,
        send_retries=res.bus.send_retries,
        frames_tx=res.bus.frames_tx,
        frames_rx=res.bus.frames_rx,
        bus_bits=res.bus.bits,
        bitrate=res.bus.bitrate,
        wall_s=res.wall_s,
        missed_deadlines=res.timing.missed_deadlines,
        deadline_tolerance_us=res.timing.tolerance_us,
        scheduler=None if rt is None else rt.scheduler,
        affinity=None if rt is None else rt.affinity,
        log_dropped=log_dropped,
    )


def run_summary(res: RunResult) -> dict[str, Any]:
    """``run --json``: the sim metrics, plus timing and bus figures (``run_summary_of``,
    which ``sea-hil report`` calls on the same figures read back from the log)."""
    return run_summary_of(res.cfg, res.tally.metrics.result(), run_outcome(res), res.timing,
                          [e.to_json() for e in res.events])


def record_outcome(sink: RecordSink, res: RunResult) -> None:
    """Write the closing ``sea_hil.outcome`` metadata record of a run (before ``close``)."""
    sink.add_metadata(OUTCOME, run_outcome(res, sink.stats.dropped).to_metadata())


def run_sim(cfg: Config, sink: RecordSink | None = None) -> tuple[SimResult, CycleLogger]:
    """``simulate`` with every cycle logged as a CAN run logs it (``CycleLogger``: states,
    collision events, the trip) as it is made, then the outcome; returns the result and the
    logger (its ``events``). Nothing per cycle is kept in memory."""
    log = CycleLogger(sink)

    def observe(rec: CycleRecord) -> None:
        log.state(rec)
        log.cycle_events(rec)

    result = simulate(cfg, observe)
    if sink is not None:
        m = result.metrics()
        outcome = Outcome(
            mode="sim",
            exit_reason="fault" if m["faults"] else "completed",
            cycles=result.cycles,
            peak_contact_torque_nm=m["peak_contact_torque_nm"],
            log_dropped=sink.stats.dropped,
        )
        sink.add_metadata(OUTCOME, outcome.to_metadata())
    return result, log


def sim_summary(result: SimResult, log: CycleLogger) -> dict[str, Any]:
    """``sim --json``: the metrics, then the ``events``."""
    return {**result.metrics(), "events": log.events_json()}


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


@dataclass
class InProcessPair:
    """A controller and the plant emulator on one ``virtual`` channel, in one thread."""

    node: ControllerNode
    emu: PlantEmulator
    clocks: Clocks
    channel: str  # the virtual channel (a third bus on it sees every frame)
    ctrl_bus: can.BusABC  # as opened (before ``wrap_bus``)
    emu_bus: can.BusABC

    def shutdown(self) -> None:
        self.ctrl_bus.shutdown()
        self.emu_bus.shutdown()


def in_process_pair(
    cfg: Config,
    channel: str,
    *,
    clocks: Clocks | None = None,
    options: RunOptions | None = None,
    idle: Callable[[PlantEmulator], object] | None = None,
    on_emulator: Callable[[PlantEmulator], None] | None = None,
    wrap_bus: Callable[[can.BusABC], can.BusABC] | None = None,
) -> InProcessPair:
    """Controller and emulator in one process on a ``virtual`` bus, lockstep, one thread.

    The controller calls ``idle(emulator)`` (default: ``emulator.pump``) whenever it waits,
    so nothing races and the run is deterministic (bit-identical to ``sim``). ``clocks``
    default to ``VirtualClocks`` (supervision time = SYNCs sent × period); the emulator's
    wall clock is their supervision clock, so both sides share one time. ``on_emulator``
    sees the emulator before it boots; ``wrap_bus`` wraps the controller's bus. The caller
    shuts the pair down (``shutdown``).
    """
    period_ns = round(cfg.controller.period_s * 1e9)
    clocks = clocks or VirtualClocks(period_ns)
    ctrl_bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
    emu_bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
    try:
        emu = PlantEmulator(
            cfg, emu_bus, lockstep=True, wall_ns=clocks.supervision_ns,
            device_filter=device_injector(cfg),
        )
        if clocks.on_idle is None:
            clocks.on_idle = emu.pump if idle is None else (lambda: idle(emu))
        if on_emulator is not None:
            on_emulator(emu)
        emu.boot()
        bus = ctrl_bus if wrap_bus is None else wrap_bus(ctrl_bus)
        node = controller_node(cfg, bus, clocks, options)
    except BaseException:
        ctrl_bus.shutdown()
        emu_bus.shutdown()
        raise
    return InProcessPair(node, emu, clocks, channel, ctrl_bus, emu_bus)


def run_in_process(
    cfg: Config,
    channel: str,
    *,
    recorder: RecordSink | None = None,
    on_emulator: Callable[[PlantEmulator], None] | None = None,
    on_cycle: Callable[[CycleRecord], None] | None = None,
) -> tuple[RunResult, PlantEmulator]:
    """``in_process_pair`` run once (``execute``; SIGINT/SIGTERM stop it). A ``recorder``
    also gets the closing ``sea_hil.outcome`` record; the caller closes it. ``on_cycle``
    sees every record (none is kept)."""
    pair = in_process_pair(cfg, channel, options=RunOptions(recorder=recorder, on_cycle=on_cycle),
                           on_emulator=on_emulator)  # fmt: skip
    try:
        with stop_on_signals(pair.node.request_stop):
            res = pair.node.execute()
        if recorder is not None:
            record_outcome(recorder, res)
        return res, pair.emu
    finally:
        pair.shutdown()


def controller_node(
    cfg: Config, bus: can.BusABC, clocks: Clocks, options: RunOptions | None = None
) -> ControllerNode:
    """A ControllerNode on ``bus``, with the host and timing sides of ``cfg.faults``
    injected into it (the bus wrapped, the clocks scheduled)."""
    timed = with_timing_faults(clocks, build.make_schedule(cfg))
    return ControllerNode(cfg, wrap_host_bus(cfg.faults, bus, timed.run_time_ns), timed, options)
