"""The controller node: brings the drive and encoder up, runs the loop, brings them down.

One cycle is literally read → update → write::

    wait for cycle k ─► link cycle (SYNC + heartbeat when due, gather TPDOs) ─► health
    ─► ControlCycle.step ─► DriveHost.step (CiA 402 state machine) ─► send RPDO ─► log

The parts: ``Clocks`` (cycle clock, supervision clock, waiting; runtime/clock.py), ``Link``
(every frame sent and received; runtime/link.py), ``HealthCheck`` (runtime/health.py),
``CycleLogger`` (record/cyclelog.py, shared with the offline recorder). The control math
runs on the cycle clock (lockstep: k·T exactly; real time: absolute deadlines); device
supervision (heartbeats, state-machine timeouts, SDO) on the supervision clock.

Raises (from ``execute``): DeviceError when a device does not answer or refuses its
configuration, FeedbackTimeout when it does not enable, BusError when the bus fails. A
safety trip is not an exception: it ends the run with ``RunResult.fault`` set.
"""

from __future__ import annotations

import gc
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import can
from canopen.objectdictionary import ObjectDictionary

from drivers.cia301.bringup import DeviceIdentity, send_nmt
from drivers.cia301.dictionary import load_eds
from drivers.cia301.heartbeat import HeartbeatProducer
from drivers.cia301.identity import ExpectedIdentity
from drivers.cia301.nmt import NmtCommand, NmtState
from drivers.cia402 import EDS_PATH as DRIVE_EDS
from drivers.cia402 import DriveHost, DriveSetup, DriveState, DriveTarget, configure_drive
from drivers.cia402 import load_od as drive_od
from drivers.cia402.bringup import torque_per_current
from drivers.cia402.pdo import OUR_PDOS as OUR_DRIVE_PDOS
from drivers.cia402.pdo import drive_pdos
from drivers.cia406 import EDS_PATH as ENCODER_EDS
from drivers.cia406 import EncoderHost, EncoderSetup, configure_encoder
from drivers.cia406 import load_od as encoder_od
from drivers.cia406.pdo import encoder_pdos
from drivers.errors import CanOpenError, EdsError
from sea_hil import build
from sea_hil.approach import FirstMotion
from sea_hil.config import Config, IdentityConfig
from sea_hil.cycle import CycleRecord
from sea_hil.errors import BusError, FeedbackTimeout, driver_errors
from sea_hil.record.cyclelog import CycleLogger, TimingRecord
from sea_hil.record.events import Event, EventKind
from sea_hil.record.recorder import RecordSink
from sea_hil.record.schemas import LogLevel
from sea_hil.runtime.clock import Clocks, RealtimeSetup, try_realtime
from sea_hil.runtime.health import HealthCheck
from sea_hil.runtime.link import Link, LinkSample
from sea_hil.safety.guard import Health
from sea_hil.safety.watchdog import Trip
from sea_hil.sim import CycleTally
from sea_hil.summary.bus import BusStats
from sea_hil.summary.timing import TimingStats

MS = 1_000_000
ENABLE_TIMEOUT_NS = 2_000 * MS  # bring-up: OPERATION ENABLED within 2 s
DISABLE_TIMEOUT_NS = 500 * MS  # bring-down: SWITCH ON DISABLED within 0.5 s
QUICK_STOP_CYCLES = 20  # after a trip: cycles of quick-stop controlword before bring-down


def device_setups(cfg: Config) -> tuple[DriveSetup, EncoderSetup]:
    """What bring-up writes to the drive and the encoder (SDO), from ``cfg``."""
    c, s = cfg.can, cfg.safety
    drive = DriveSetup(
        controller_node_id=c.controller_node,
        consumer_time_ms=c.heartbeat_timeout_ms,
        producer_time_ms=c.heartbeat_period_ms,
        max_current_permille=round(s.current_limit_permille),
        increments_per_rev=cfg.encoders.motor_increments_per_rev,
        cycle_period_us=round(cfg.controller.period_s * 1e6),
        expected_identity=expected_identity(c.drive_identity),
        torque_constant_nm_per_permille=cfg.plant.torque_constant_nm_per_permille,
    )
    encoder = EncoderSetup(
        cfg.encoders.link_increments_per_rev,
        c.heartbeat_period_ms,
        invert_direction=c.encoder_invert_direction,
        preset_increments=c.encoder_preset_increments,
        expected_identity=expected_identity(c.encoder_identity),
    )
    return drive, encoder


def expected_identity(cfg: IdentityConfig) -> ExpectedIdentity | None:
    """The 0x1018 check a ``can.*_identity`` section asks for; None when it sets nothing."""
    if cfg.vendor_id is None and cfg.product_code is None and cfg.revision is None:
        return None
    return ExpectedIdentity(cfg.vendor_id, cfg.product_code, cfg.revision)


@dataclass(frozen=True)
class RunOptions:
    """Knobs of one run (time sources are the ``Clocks``)."""

    duration_s: float | None = None  # None: the scenario's duration
    realtime_scheduling: bool = True  # ask for SCHED_FIFO and a CPU (real time only)
    feedback_budget_ns: int = 800_000  # real time: wait this long after SYNC for TPDOs
    recorder: RecordSink | None = None
    status_line: Callable[[CycleRecord], None] | None = None  # every ~0.1 s
    on_cycle: Callable[[CycleRecord], None] | None = None  # every record (none is kept)
    deadline_tolerance_us: float | None = None  # None: safety.deadline_tolerance_us


@dataclass
class RunResult:
    """What a run keeps: online metrics and a digest of its records (``tally``; the records
    themselves go to the log and to ``RunOptions.on_cycle``), timing, bus counts, events."""

    cfg: Config
    lockstep: bool
    tally: CycleTally
    exit_reason: str = "completed"  # completed | fault | interrupted
    fault: Trip | None = None
    timing: TimingStats = field(default_factory=TimingStats)
    bus: BusStats = field(default_factory=lambda: BusStats(1_000_000))
    realtime: RealtimeSetup | None = None
    identities: dict[str, DeviceIdentity] = field(default_factory=dict)
    events: list[Event] = field(default_factory=list)  # at most record.cyclelog.MAX_EVENTS
    wall_s: float = 0.0
    first_motion: FirstMotion | None = None  # the approach run before the scenario, if any

    @property
    def cycles(self) -> int:
        """Cycles run (skipped ones and the first motion included)."""
        return self.tally.cycles


@driver_errors()
def device_dictionaries(cfg: Config) -> tuple[ObjectDictionary, ObjectDictionary]:
    """The drive's and the encoder's dictionaries: ``can.drive_eds`` / ``can.encoder_eds``,
    or ours. Raises ConfigError when a file cannot be read."""
    c = cfg.can
    drive = load_eds(c.drive_eds, c.drive_node) if c.drive_eds else drive_od(c.drive_node)
    encoder = (
        load_eds(c.encoder_eds, c.encoder_node) if c.encoder_eds else encoder_od(c.encoder_node)
    )
    return drive, encoder

class ControllerNode:
    """Runs one scenario of ``cfg`` on ``bus`` against a CiA 402 drive and a CiA 406 encoder,
    on ``clocks`` (``clock.clocks_for``; in process ``session.in_process_pair``)."""

    def __init__(
        self, cfg: Config, bus: can.BusABC, clocks: Clocks, options: RunOptions | None = None
    ) -> None:
        self.cfg = cfg
        self.clocks = clocks
        self.opt = options = options or RunOptions()
        c = cfg.can
        self.period_ns = clocks.period_ns
        if self.period_ns != round(cfg.controller.period_s * 1e9):
            raise ValueError(f"clocks at {self.period_ns} ns, controller.period_s at "
                             f"{cfg.controller.period_s} s")  # fmt: skip
        hb_timeout = c.heartbeat_timeout_ms * MS
        self.drive_od, self.encoder_od = device_dictionaries(cfg)
        self.drive_source = c.drive_eds or DRIVE_EDS.name
        try:
            drive_plan = drive_pdos(self.drive_od, self.drive_source)
        except EdsError:
            # bring_up's configure_drive raises it again (ConfigError), after refusing a drive
            # without torque mode as such (0x6502, DeviceError); no PDO flows before that
            drive_plan = OUR_DRIVE_PDOS
        with driver_errors():  # an EDS that cannot carry the PDOs: ConfigError
            encoder_plan = encoder_pdos(self.encoder_od, c.encoder_eds or ENCODER_EDS.name)
        self.drive = DriveHost(
            c.drive_node,
            pdos=drive_plan,
            increments_per_rev=cfg.encoders.motor_increments_per_rev,
            heartbeat_timeout_ns=hb_timeout,
            transition_timeout_ns=500 * MS,
        )
        self.encoder = EncoderHost(
            c.encoder_node,
            pdos=encoder_plan,
            increments_per_rev=cfg.encoders.link_increments_per_rev,
            heartbeat_timeout_ns=hb_timeout,
        )
        self.cycle = build.make_cycle(cfg, realtime=clocks.realtime)
        self.log = CycleLogger(options.recorder)
        self.result = RunResult(
            cfg, not clocks.realtime, CycleTally(cfg, digest=not clocks.realtime),
            bus=BusStats(cfg.bus.bitrate_or_default), events=self.log.events,
        )
        self.tolerance_us = (
            cfg.safety.deadline_tolerance_us
            if options.deadline_tolerance_us is None
            else options.deadline_tolerance_us
        )
        self.result.timing.tolerance_us = self.tolerance_us
        self._stop: str | None = None
        self.bus = bus
        heartbeat = HeartbeatProducer(
            c.controller_node, c.heartbeat_period_ms * MS, NmtState.OPERATIONAL
        )
        frame_log = self._log_frame if self.log.logs_frames else None
        self.link = Link(
            bus, clocks, self.drive, self.encoder, heartbeat, self.result.bus, frame_log
        )
        self.health = HealthCheck(self.drive, self.encoder, self.link,
                                  cfg.safety.stale_feedback_cycles)  # fmt: skip

    def run_time_ns(self) -> int | None:
        """Time of the run (cycle clock, ns since cycle 0) inside the loop, None outside."""
        return self.clocks.run_time_ns()

    # --- control from outside (signal handlers) -------------------------------------------
    def request_stop(self, reason: str) -> None:
        """Ask the loop to end after the current cycle (safe from a signal handler)."""
        self._stop = reason

    def _log_frame(self, msg: can.Message, received: bool) -> None:
        clocks = self.clocks
        t = clocks.supervision_ns() if clocks.realtime else clocks.cycle_ns()
        self.log.frame(t, msg.arbitration_id, msg.is_extended_id, msg.dlc, bytes(msg.data),
                       received)  # fmt: skip

    # --- bring-up -----------------------------------------------------------------------------
    @driver_errors()
    def bring_up(self) -> None:
        """Configure both nodes over SDO, start them, and enable the drive with zero torque."""
        self.configure()
        self.start()
        self.drive.request(
            DriveTarget.FAULT_RESET if self.drive.state is DriveState.FAULT else DriveTarget.ENABLED
        )
        self._walk(DriveTarget.ENABLED, ENABLE_TIMEOUT_NS)
        self.log.event(0, EventKind.BRINGUP, LogLevel.INFO, "drive OPERATION ENABLED")

    def configure(self) -> None:
        """Both nodes pre-operational, then their SDO configuration (identities kept)."""
        c, link = self.cfg.can, self.link
        for node in (c.drive_node, c.encoder_node):
            send_nmt(self.bus, NmtCommand.ENTER_PRE_OPERATIONAL, node)
        self.clocks.idle()
        link.drain()
        drive_setup, encoder_setup = device_setups(self.cfg)
        drive_sdo = link.sdo(c.drive_node, self.drive_od, c.sdo_timeout_s)
        self.result.identities["drive"] = configure_drive(
            drive_sdo, drive_setup, self.drive_od, self.drive_source
        )
        if self.drive.pdos.torque_feedback:  # 0x6077 instead of 0x6078: ‰ torque → ‰ current
            self.drive.torque_per_current = torque_per_current(
                drive_sdo, self.drive_od, self.cfg.plant.torque_constant_nm_per_permille
            )
        self.result.identities["encoder"] = configure_encoder(
            link.sdo(c.encoder_node, self.encoder_od, c.sdo_timeout_s), encoder_setup,
            self.encoder_od,
        )

    def start(self) -> None:
        """Our heartbeat, then NMT start of both nodes (PDOs flow from the next SYNC)."""
        link = self.link
        # 0x1016 is set now: a heartbeat at once starts the drive's watch over us (CiA 301)
        link.heartbeat.restart(link.heartbeat.period_ns)
        link.heartbeat_if_due()
        for node in (self.cfg.can.drive_node, self.cfg.can.encoder_node):
            send_nmt(self.bus, NmtCommand.START, node)
        self.log.event(0, EventKind.BRINGUP, LogLevel.INFO, "devices configured and started")

    def _walk(self, target: DriveTarget, timeout_ns: int) -> None:
        """SYNC cycles with zero torque until the drive reaches ``target``.

        Returns at the SYNC whose feedback shows the target reached: that SYNC's sample is
        cycle 0 of the run. Raises FeedbackTimeout when the drive does not get there.
        """
        clocks, drive = self.clocks, self.drive
        start = clocks.supervision_ns()
        drive.request(target)
        wait = self.period_ns if clocks.realtime else int(self.cfg.can.feedback_timeout_s * 1e9)
        while True:
            t = self.link.exchange(wait)
            if drive.state is DriveState.FAULT and target is DriveTarget.ENABLED:
                drive.request(DriveTarget.FAULT_RESET)
            elif drive.target is DriveTarget.FAULT_RESET and drive.state is not DriveState.FAULT:
                drive.request(target)
            step = drive.step(clocks.supervision_ns())
            if step.reached and drive.target is target:
                return
            self.link.send(drive.make_rpdo(0.0))
            if clocks.supervision_ns() - start > timeout_ns:
                fault = f"; last fault: {step.fault.name}" if step.fault else ""
                raise FeedbackTimeout(
                    f"drive node {self.cfg.can.drive_node} did not reach {target.value} within "
                    f"{timeout_ns / 1e9:g} s (state {drive.state.value}{fault})"
                )
            clocks.pace(t)

    # --- the loop ------------------------------------------------------------------------------
    def run(self) -> RunResult:
        """Cycles until the duration, a latched trip, or a stop request."""
        res, clocks, link, drive = self.result, self.clocks, self.link, self.drive
        if clocks.realtime and self.opt.realtime_scheduling:
            res.realtime = try_realtime()
        n_cycles = self._cycles()
        clocks.start_run(link.last_sync_ns)
        link.start_run()  # from here a receive or send failure is a trip, not an exception
        wall_start = time.perf_counter()
        k, overrun, latched_at = 0, False, None
        while k < n_cycles:
            # cycle 0 uses the feedback of the SYNC that showed the drive enabled (bring-up)
            wake_err_ns = clocks.wait_cycle(k) if k else 0
            sample = link.cycle(self._feedback_wait_ns()) if k else link.first_cycle()
            t_fb = clocks.supervision_ns()
            if k == 0:
                n_cycles += self._first_motion()
            health = self.health(t_fb, sample.complete, overrun)
            rec = self._step(k, sample, health)
            if rec.safe.quick_stop and latched_at is None:
                latched_at = k
                self._latch()
            self.log.cycle_events(rec)
            drive.step(clocks.supervision_ns())
            link.send(drive.make_rpdo(rec.safe.current_permille))
            link.end_cycle()
            overrun = self._account(rec, wake_err_ns, sample, t_fb)
            k += 1
            k += self._skip_stall(k, rec, health)
            if latched_at is not None and k - latched_at >= QUICK_STOP_CYCLES:
                break
            if self._stop is not None:
                res.exit_reason = "interrupted"
                self.log.event(rec.t_ns, EventKind.STOP, LogLevel.WARNING,
                               f"stop requested: {self._stop}", {"reason": self._stop})
                break
        link.end_run()
        clocks.end_run()
        res.wall_s = time.perf_counter() - wall_start
        return res

    def _first_motion(self) -> int:
        """At enable: start from the measured link position (``build.begin_run``); returns
        the cycles the first motion adds before the scenario's t = 0 (0: none)."""
        q, theta = self.encoder.feedback.position_rad, self.drive.feedback.position_rad
        motion = build.begin_run(self.cfg, self.cycle, q, theta)
        if self.cfg.scenario.start_deg == "measured":
            self.log.event(0, EventKind.PHASE, LogLevel.INFO, f"scenario starts where the link is: "
                                             f"{math.degrees(q):.2f}°")  # fmt: skip
        if motion is None:
            return 0
        self.result.first_motion = motion
        a, p = self.cfg.approach, motion.profile
        self.log.event(0, EventKind.PHASE, LogLevel.INFO, (
            f"first motion: link at {math.degrees(q):.2f}°, scenario starts at "
            f"{math.degrees(motion.start_rad):.2f}°: hold {a.dwell_s:g} s, approach "
            f"{p.duration_s:.3f} s (≤ {a.speed_dps:g} °/s, ≤ {a.accel_dps2:g} °/s²), "
            f"settle {a.dwell_s:g} s"))  # fmt: skip
        return math.ceil(motion.approach_s * 1e9 / self.period_ns - 1e-6)

    def _cycles(self) -> int:
        duration = self.opt.duration_s
        if duration is None:
            duration = self.cfg.scenario.duration_s
        return round(duration / self.cfg.controller.period_s)

    def _feedback_wait_ns(self) -> int:
        """How long a cycle waits for its TPDOs after the SYNC, ns."""
        if self.clocks.realtime:
            return self.opt.feedback_budget_ns
        return int(self.cfg.can.feedback_timeout_s * 1e9)

    def _step(self, k: int, sample: LinkSample, health: Health) -> CycleRecord:
        """ControlCycle.step on the latest samples of both devices."""
        fb = self.drive.feedback
        return self.cycle.step(
            k,
            self.encoder.feedback.position_rad,
            fb.position_rad,
            float(fb.current_actual_permille),
            health,
            self.clocks.sample_ns(k, sample.t_sync_ns),
        )

    def _latch(self) -> None:
        """The guard latched a trip: the run ends after QUICK_STOP_CYCLES of quick stop."""
        self.result.fault = self.cycle.guard.trip
        self.result.exit_reason = "fault"
        self.health.tripped = True
        self.drive.request(DriveTarget.QUICK_STOP)

    def _account(
        self, rec: CycleRecord, wake_err_ns: int, sample: LinkSample, t_fb: int
    ) -> bool:
        """Keep and log the cycle and its timing; returns whether it overran."""
        t_done = self.clocks.supervision_ns()
        compute_us = (t_done - t_fb) / 1e3
        latency_us = (t_fb - sample.t_sync_ns) / 1e3
        late_us = wake_err_ns / 1e3 + (t_done - sample.t_sync_ns) / 1e3
        overrun = self.clocks.realtime and late_us > self.tolerance_us
        res = self.result
        res.timing.add(wake_err_ns / 1e3, compute_us, latency_us if sample.complete else None,
                       overrun, late_us)  # fmt: skip
        self._keep(rec)
        self.log.timing(rec, TimingRecord(wake_err_ns / 1e3, compute_us, latency_us, overrun))
        status = self.opt.status_line
        if status is not None and rec.cycle % max(1, round(0.1e9 / self.period_ns)) == 0:
            status(rec)
        return overrun

    def _skip_stall(self, k: int, rec: CycleRecord, health: Health) -> int:
        """More than a period late (a stall of this process or machine): skip to the present;
        returns the cycles skipped.

        The controller sees the real sample times, so its estimates stay right. Skipped cycles
        are counted; they are missed deadlines only when the stall is longer than the
        tolerance. The controller's filters must not fall behind real time: the skipped
        cycles run as stale ones (no sample, nothing sent) and are logged, at times between
        the last sample and now, before the next SYNC, so log times never go back.
        """
        behind = self.clocks.behind(k)
        if behind < 2:
            return 0
        timing = self.result.timing
        timing.skipped_cycles += behind
        if behind * self.period_ns > self.tolerance_us * 1e3:
            timing.missed_deadlines += behind
        stale = replace(health, fresh=False, sample_owed=False)
        step_ns = max(1, (self.clocks.since_start_ns() - rec.t_ns) // (behind + 1))
        for j in range(behind):
            skipped = self.cycle.step(k + j, rec.q_rad, rec.theta_rad, rec.current_meas_permille,
                                      stale, rec.t_ns + (j + 1) * step_ns)  # fmt: skip
            self._keep(skipped)
        return behind

    def _keep(self, rec: CycleRecord) -> None:
        """A cycle's record: into the tally and the log, to ``on_cycle``; not kept."""
        self.result.tally.add(rec)
        self.log.state(rec)
        if self.opt.on_cycle is not None:
            self.opt.on_cycle(rec)

    # --- bring-down -----------------------------------------------------------------------------
    def bring_down(self) -> None:
        """Zero torque, disable, NMT stop. Best effort: never raises on a dead device."""
        clocks, drive = self.clocks, self.drive
        try:
            deadline = clocks.supervision_ns() + DISABLE_TIMEOUT_NS
            drive.request(DriveTarget.DISABLED)
            wait = self.period_ns * (1 if clocks.realtime else 50)
            while clocks.supervision_ns() < deadline:
                t = self.link.exchange(wait)
                step = drive.step(clocks.supervision_ns())
                self.link.send(drive.make_rpdo(0.0))
                if step.reached:
                    break
                clocks.pace(t)
            for node in (self.cfg.can.drive_node, self.cfg.can.encoder_node):
                send_nmt(self.bus, NmtCommand.STOP, node)
            clocks.idle()
        except (BusError, CanOpenError):
            pass

    def execute(self) -> RunResult:
        """bring_up, run, and always bring_down."""
        realtime = self.clocks.realtime
        if realtime:
            # A full garbage collection stalled the loop for 120–250 ms (BENCHMARKS.md,
            # when every record was kept): collect and freeze now, before the drive is
            # enabled, and collect nothing until the run is over (a run keeps nothing per
            # cycle, so its garbage is reference-counted away and memory stays bounded).
            gc.collect()
            gc.freeze()
            gc.disable()
        try:
            self.bring_up()
            return self.run()
        finally:
            if realtime:
                gc.enable()
                gc.unfreeze()
            self.bring_down()

