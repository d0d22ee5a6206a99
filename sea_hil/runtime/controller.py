"""The controller node: brings the drive and encoder up, runs the loop, brings them down.

One cycle is literally read → update → write::

    wait for cycle k ─► send SYNC (+ heartbeat when due) ─► gather TPDOs ─► ControlCycle.step
    ─► DriveHost.step (CiA 402 state machine) ─► send RPDO ─► recorder.put (never blocks)

Time: the control math runs on the cycle clock (lockstep: k·T exactly; real time: absolute
deadlines). Device supervision (heartbeats, state-machine timeouts, SDO) always runs on the
wall clock, like the devices themselves.

Raises (from ``execute``): DeviceError when a device does not answer or refuses its
configuration, FeedbackTimeout when it does not enable, BusError when the bus fails. A
safety trip is not an exception: it ends the run with ``RunResult.fault`` set.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import can

from drivers.cia301.bringup import DeviceIdentity, send_nmt
from drivers.cia301.bus_sdo import BusSdoClient
from drivers.cia301.heartbeat import HeartbeatProducer, HeartbeatState
from drivers.cia301.nmt import NmtCommand, NmtState
from drivers.cia301.sync import make_sync
from drivers.cia402 import DriveHost, DriveSetup, DriveState, DriveTarget, configure_drive
from drivers.cia402 import load_od as drive_od
from drivers.cia406 import EncoderHost, EncoderSetup, configure_encoder
from drivers.cia406 import load_od as encoder_od
from drivers.errors import CanOpenError
from sea_hil import build
from sea_hil.config import Config
from sea_hil.cycle import ControlCycle, CycleRecord
from sea_hil.errors import BusError, FeedbackTimeout, driver_errors
from sea_hil.record.recorder import RecordSink
from sea_hil.record.schemas import (
    CanFrame,
    JointState,
    JointStates,
    LogEvent,
    LogLevel,
    add_sea_channels,
)
from sea_hil.runtime.busstats import BusStats
from sea_hil.runtime.clock import LockstepClock, RealTimeClock, RealtimeSetup, try_realtime
from sea_hil.runtime.timing import TimingStats
from sea_hil.safety.guard import Health
from sea_hil.safety.watchdog import Trip
from sea_hil.trajectory import reference

MS = 1_000_000
ENABLE_TIMEOUT_NS = 2_000 * MS  # bring-up: OPERATION ENABLED within 2 s
DISABLE_TIMEOUT_NS = 500 * MS  # bring-down: SWITCH ON DISABLED within 0.5 s
QUICK_STOP_CYCLES = 20  # after a trip: cycles of quick-stop controlword before bring-down
SEND_RETRIES = 3
SEND_RETRY_BUDGET_NS = 200_000  # real time: retries of one frame end this long after the first
SEND_RETRY_PAUSE_S = 20e-6  # real time: let the TX queue drain a little between attempts
LOST_AFTER = 2  # periods after which an unanswered SYNC's TPDO is presumed lost


@dataclass(frozen=True)
class RunOptions:
    lockstep: bool = True
    duration_s: float | None = None  # None: the scenario's duration
    realtime_scheduling: bool = True  # ask for SCHED_FIFO and a CPU (real time only)
    feedback_budget_ns: int = 800_000  # real time: wait this long after SYNC for TPDOs
    on_idle: Callable[[], object] | None = None  # called while waiting (in-process emulator)
    recorder: RecordSink | None = None
    status_line: Callable[[CycleRecord], None] | None = None  # every ~0.1 s
    deadline_tolerance_us: float | None = None  # None: safety.deadline_tolerance_us
    wall_ns: Callable[[], int] = time.monotonic_ns  # supervision clock (tests: a fake one)
    # In-process lockstep (demo, tests): supervision time is SYNCs sent × period, shared with
    # the emulator, so heartbeats and timeouts are as deterministic as the plant, whatever the
    # machine's load; a wait for feedback ends as soon as the pumped emulator has answered.
    virtual_time: bool = False


@dataclass(frozen=True, slots=True)
class TimingRecord:
    """Payload of /sea/timing (field names = the recorder's TIMING_FIELDS)."""

    period_error_us: float
    compute_us: float
    feedback_latency_us: float
    overrun: bool


@dataclass
class RunResult:
    cfg: Config
    lockstep: bool
    records: list[CycleRecord] = field(default_factory=list)
    exit_reason: str = "completed"  # completed | fault | interrupted
    fault: Trip | None = None
    timing: TimingStats = field(default_factory=TimingStats)
    bus: BusStats = field(default_factory=lambda: BusStats(1_000_000))
    realtime: RealtimeSetup | None = None
    identities: dict[str, DeviceIdentity] = field(default_factory=dict)
    events: list[str] = field(default_factory=list)
    wall_s: float = 0.0


def _write_off(need: int, have: int, late: int) -> tuple[int, int]:
    """Samples still owed by earlier SYNCs (``need`` > ``have``) are written off once they
    have been outstanding for more than LOST_AFTER cycles; returns (need, late cycles)."""
    if need <= have:
        return have, 0
    late += 1
    return (have, 0) if late > LOST_AFTER else (need, late)


class ControllerNode:
    """Runs one scenario of ``cfg`` on ``bus`` against a CiA 402 drive and a CiA 406 encoder."""

    def __init__(self, cfg: Config, bus: can.BusABC, options: RunOptions) -> None:
        self.cfg = cfg
        self.bus = bus
        self.opt = options
        c = cfg.can
        self.period_ns = round(cfg.controller.period_s * 1e9)
        hb_timeout = c.heartbeat_timeout_ms * MS
        self.drive = DriveHost(
            c.drive_node,
            increments_per_rev=cfg.encoders.motor_increments_per_rev,
            heartbeat_timeout_ns=hb_timeout,
            transition_timeout_ns=500 * MS,
        )
        self.encoder = EncoderHost(
            c.encoder_node,
            increments_per_rev=cfg.encoders.link_increments_per_rev,
            heartbeat_timeout_ns=hb_timeout,
        )
        self.heartbeat = HeartbeatProducer(
            c.controller_node, c.heartbeat_period_ms * MS, NmtState.OPERATIONAL
        )
        self.cycle = ControlCycle(
            build.make_controller(cfg),
            build.make_guard(cfg, realtime=not options.lockstep),
            reference(cfg.scenario),
            self.period_ns,
            cfg.plant.spring_stiffness_nm_per_rad,
        )
        self.clock: LockstepClock | RealTimeClock = (
            LockstepClock(self.period_ns) if options.lockstep else RealTimeClock(self.period_ns)
        )
        self.result = RunResult(cfg, options.lockstep, bus=BusStats(cfg.bus.bitrate))
        self.tolerance_us = (
            cfg.safety.deadline_tolerance_us
            if options.deadline_tolerance_us is None
            else options.deadline_tolerance_us
        )
        self.result.timing.tolerance_us = self.tolerance_us
        self._stop: str | None = None
        self._last_sync_ns = 0  # wall time of the last SYNC sent
        self._last_sync_ns_at_start = 0
        self._t0_wall = options.wall_ns()
        self._virtual_ns = 0
        self._channels = add_sea_channels(options.recorder) if options.recorder else None
        self._log_frames = options.recorder is not None
        # Run-loop robustness: a receive failure latches BUS_ERROR; so do cyclic sends that
        # keep failing (after retries) for stale_feedback_cycles cycles in a row.
        self._in_run = False
        self._sync_sent = True
        self._last_send_error = ""
        self._rx_error: str | None = None
        self._send_error: str | None = None  # the last failed send of this cycle

    def run_time_ns(self) -> int | None:
        """Time of the run (cycle clock, ns since cycle 0) inside the loop, None outside (what
        a host-side injecting bus, made before this node, reads)."""
        return self.clock.now_ns() if self._in_run else None

    # --- control from outside (signal handlers) -------------------------------------------
    def request_stop(self, reason: str) -> None:
        """Ask the loop to end after the current cycle (safe from a signal handler)."""
        self._stop = reason

    # --- I/O helpers ------------------------------------------------------------------------
    def wall_ns(self) -> int:
        """Wall time since the node was made, ns (heartbeats, timeouts, frame times)."""
        if self.opt.virtual_time:
            return self._virtual_ns
        return self.opt.wall_ns() - self._t0_wall

    def _send(self, msg: can.Message) -> bool:
        """Send with a few retries (e.g. ENOBUFS); a persistent failure is counted, not raised.

        Retries stay within the cycle: at most SEND_RETRIES attempts, and in real time at most
        SEND_RETRY_BUDGET_NS after the first, with a short pause for the TX queue to drain.
        ``send_retries`` counts the extra attempts, ``send_errors`` the frames given up.
        """
        t_first = 0 if self.opt.lockstep else time.monotonic_ns()
        error: can.CanError | None = None
        for attempt in range(SEND_RETRIES):
            if attempt:
                self.result.bus.send_retries += 1
            try:
                self.bus.send(msg)
                self.result.bus.tx(msg.dlc)
                if self._log_frames:
                    self._put_frame(msg, False)
                return True
            except can.CanError as exc:
                error = exc
                if not self.opt.lockstep:
                    if time.monotonic_ns() - t_first > SEND_RETRY_BUDGET_NS:
                        break
                    time.sleep(SEND_RETRY_PAUSE_S)
        self.result.bus.send_errors += 1
        self._send_error = f"cannot send 0x{msg.arbitration_id:03X}: {error}"
        return False

    def _send_or_raise(self, msg: can.Message) -> None:
        if not self._send(msg):
            raise BusError(f"{self.bus.channel_info}: cannot send 0x{msg.arbitration_id:03X}")

    def _dispatch(self, msg: can.Message) -> None:
        """Hand a received frame to both hosts (each ignores what is not its node's)."""
        t = self.wall_ns()
        self.result.bus.rx(msg.dlc)
        self.drive.receive(msg, t)
        self.encoder.receive(msg, t)
        if self._log_frames:
            self._put_frame(msg, True)

    def _put_frame(self, msg: can.Message, is_rx: bool) -> None:
        assert self._channels is not None and self.opt.recorder is not None
        t = max(0, self.clock.now_ns() if self.opt.lockstep else self.wall_ns())
        self.opt.recorder.put(
            self._channels.frames,
            t,
            CanFrame(t, msg.arbitration_id, msg.is_extended_id, msg.dlc, bytes(msg.data), is_rx),
        )

    def _event(self, level: LogLevel, text: str, t_ns: int | None = None) -> None:
        self.result.events.append(text)
        if self._channels is not None and self.opt.recorder is not None:
            t = max(0, self.clock.now_ns() if t_ns is None else t_ns)
            self.opt.recorder.put(self._channels.events, t, LogEvent(t, int(level), text))

    def _receive_failed(self, exc: Exception) -> None:
        """In the loop a receive failure latches a fault (health.bus_error); else it raises."""
        text = f"{self.bus.channel_info}: receive failed: {type(exc).__name__}: {exc}"
        if not self._in_run:
            raise BusError(text) from exc
        if self._rx_error is None:
            self._rx_error = text

    def _drain(self) -> None:
        if self._rx_error is not None:
            return  # the receive path failed: nothing more is read this run
        try:
            while (msg := self.bus.recv(timeout=0)) is not None:
                self._dispatch(msg)
        except Exception as exc:  # anything: a dead receive path must not pass silently
            self._receive_failed(exc)

    def _idle(self) -> None:
        if self.opt.on_idle is not None:
            self.opt.on_idle()

    def _heartbeat(self) -> None:
        beat = self.heartbeat.poll(self.wall_ns())
        if beat is not None:
            self._send(beat)

    def _sync(self) -> int:
        """SYNC (and the heartbeat when due); returns the SYNC's wall time.

        Raises BusError when the SYNC cannot be sent, except in the loop (see ``_sync_sent``).
        """
        self._virtual_ns += self.period_ns
        t = self.wall_ns()
        if self._in_run:
            self._sync_sent = self._send(make_sync())
        else:
            self._send_or_raise(make_sync())
        self._heartbeat()
        self._last_sync_ns = t
        return t

    def _gather(self, drive_seen: int, enc_seen: int, deadline_wall_ns: int) -> bool:
        """Receive until this SYNC's TPDOs are in or the deadline passes; True if complete."""
        while True:
            self._idle()
            self._drain()
            if (
                self.drive.feedback.samples > drive_seen
                and self.encoder.feedback.samples > enc_seen
            ):
                return True
            if self.opt.virtual_time:
                return False  # the pumped emulator has answered all it will
            remaining = deadline_wall_ns - self.wall_ns()
            if remaining <= 0 or self._rx_error is not None:
                return False
            try:
                msg = self.bus.recv(
                    timeout=min(remaining * 1e-9, 0.002 if self.opt.on_idle else 0.05)
                )
                if msg is not None:
                    self._dispatch(msg)
            except Exception as exc:  # anything: a dead receive path must not pass silently
                self._receive_failed(exc)
                return False

    def _sdo(self, node: int, od: Any) -> BusSdoClient:
        return BusSdoClient(
            self.bus,
            node,
            od,
            timeout_s=self.cfg.can.sdo_timeout_s,
            on_idle=self._idle,
            on_other=self._dispatch,
        )

    # --- bring-up -----------------------------------------------------------------------------
    @driver_errors()
    def bring_up(self) -> None:
        """Configure both nodes over SDO, start them, and enable the drive with zero torque."""
        c, s = self.cfg.can, self.cfg.safety
        for node in (c.drive_node, c.encoder_node):
            send_nmt(self.bus, NmtCommand.ENTER_PRE_OPERATIONAL, node)
        self._idle()
        self._drain()
        drive_setup = DriveSetup(
            controller_node_id=c.controller_node,
            consumer_time_ms=c.heartbeat_timeout_ms,
            producer_time_ms=c.heartbeat_period_ms,
            max_current_permille=round(s.current_limit_permille),
            increments_per_rev=self.cfg.encoders.motor_increments_per_rev,
        )
        self.result.identities["drive"] = configure_drive(
            self._sdo(c.drive_node, drive_od(c.drive_node)), drive_setup
        )
        self.result.identities["encoder"] = configure_encoder(
            self._sdo(c.encoder_node, encoder_od(c.encoder_node)),
            EncoderSetup(self.cfg.encoders.link_increments_per_rev, c.heartbeat_period_ms),
        )
        # 0x1016 is set now: a heartbeat at once starts the drive's watch over us (CiA 301)
        self.heartbeat.restart(self.heartbeat.period_ns)
        self._heartbeat()
        for node in (c.drive_node, c.encoder_node):
            send_nmt(self.bus, NmtCommand.START, node)
        self._event(LogLevel.INFO, "devices configured and started", 0)
        self.drive.request(
            DriveTarget.FAULT_RESET if self.drive.state is DriveState.FAULT else DriveTarget.ENABLED
        )
        self._walk(DriveTarget.ENABLED, ENABLE_TIMEOUT_NS)
        self._event(LogLevel.INFO, "drive OPERATION ENABLED", 0)

    def _walk(self, target: DriveTarget, timeout_ns: int) -> None:
        """SYNC cycles with zero torque until the drive reaches ``target``.

        Returns at the SYNC whose feedback shows the target reached: that SYNC's sample is
        cycle 0 of the run. Raises FeedbackTimeout when the drive does not get there.
        """
        start = self.wall_ns()
        self.drive.request(target)
        while True:
            d0, e0 = self.drive.feedback.samples, self.encoder.feedback.samples
            t = self._sync()
            budget = (
                (self.cfg.can.feedback_timeout_s * 1e9) if self.opt.lockstep else self.period_ns
            )
            self._gather(d0, e0, t + int(budget))
            if self.drive.state is DriveState.FAULT and target is DriveTarget.ENABLED:
                self.drive.request(DriveTarget.FAULT_RESET)
            elif (
                self.drive.target is DriveTarget.FAULT_RESET
                and self.drive.state is not DriveState.FAULT
            ):
                self.drive.request(target)
            step = self.drive.step(self.wall_ns())
            if step.reached and self.drive.target is target:
                return
            self._send(self.drive.make_rpdo(0.0))
            if self.wall_ns() - start > timeout_ns:
                fault = f"; last fault: {step.fault.name}" if step.fault else ""
                raise FeedbackTimeout(
                    f"drive node {self.cfg.can.drive_node} did not reach {target.value} within "
                    f"{timeout_ns / 1e9:g} s (state {self.drive.state.value}{fault})"
                )
            if not self.opt.lockstep:
                time.sleep(max(0.0, (self.period_ns - (self.wall_ns() - t)) * 1e-9))

    # --- the loop ------------------------------------------------------------------------------
    def run(self) -> RunResult:
        """Cycles until the duration, a latched fault, or a stop request."""
        res = self.result
        opt = self.opt
        duration = self.cfg.scenario.duration_s if opt.duration_s is None else opt.duration_s
        n_cycles = round(duration / self.cfg.controller.period_s)
        if not opt.lockstep and opt.realtime_scheduling:
            res.realtime = try_realtime()
        drive, enc = self.drive, self.encoder
        clock = self.clock
        status_every = max(1, round(0.1 / self.cfg.controller.period_s))
        chan = self._channels
        rec_sink = opt.recorder
        latched_at: int | None = None
        fb_timeout = int(self.cfg.can.feedback_timeout_s * 1e9)
        overrun = False
        # Cycle 0 uses the feedback of the SYNC that showed the drive enabled (bring-up).
        first = True
        d_need, e_need = drive.feedback.samples, enc.feedback.samples
        self._last_sync_ns_at_start = self._last_sync_ns
        # cycle 0 is the enabling SYNC; cycle 1 is due a period after the later of that SYNC
        # and now (bring-up's garbage collection may have taken a while since)
        clock.start(max(self._t0_wall + self._last_sync_ns, self.opt.wall_ns() - self.period_ns))
        wall_start = time.perf_counter()
        send_fail_streak = 0
        d_late = e_late = 0  # cycles the frames owed by earlier SYNCs have been outstanding
        self._in_run = True  # from here a receive or send failure is a fault, not an exception
        k = 0
        while k < n_cycles:
            self._send_error = None
            if first:
                wake_err_ns, t_sync, complete = 0, self._last_sync_ns, True
                first = False
            else:
                wake_err_ns = clock.wait_cycle(k)
                self._drain()  # late TPDOs of earlier SYNCs belong to earlier samples
                # Each SYNC is answered by one TPDO1 per device, in order: this SYNC's sample
                # is in once every SYNC sent so far is answered. A frame owed for more than
                # LOST_AFTER periods is presumed lost, so one lost frame costs a few cycles.
                # Lockstep: what a SYNC gets has all arrived by the end of its gather, so a
                # frame missing then is lost and nothing is owed.
                d_have, e_have = drive.feedback.samples, enc.feedback.samples
                if opt.lockstep:
                    d_need, e_need = d_have, e_have
                else:
                    d_need, d_late = _write_off(d_need, d_have, d_late)
                    e_need, e_late = _write_off(e_need, e_have, e_late)
                t_sync = self._sync()
                deadline = t_sync + (fb_timeout if opt.lockstep else opt.feedback_budget_ns)
                # no SYNC on the bus: no sample is coming, and none is owed
                complete = self._sync_sent and self._gather(d_need, e_need, deadline)
                if self._sync_sent:
                    d_need, e_need = d_need + 1, e_need + 1
            # cycles in a row with a frame given up (this cycle's SYNC counts at once)
            fail_streak = send_fail_streak + (self._send_error is not None)
            t_fb = self.wall_ns()
            step_hb = drive.check_heartbeat(t_fb)
            enc_hb = enc.check_heartbeat(t_fb)
            fault = drive.last_fault
            drive_fault = None
            if drive.state in (DriveState.FAULT, DriveState.FAULT_REACTION_ACTIVE):
                drive_fault = fault.name if fault else f"drive in {drive.state.value}"
            elif latched_at is None and drive.state is not DriveState.OPERATION_ENABLED:
                drive_fault = f"drive left OPERATION ENABLED ({drive.state.value})"
            bus_error = self._rx_error
            if bus_error is None and fail_streak >= self.cfg.safety.stale_feedback_cycles:
                bus_error = (
                    f"sends failing for {fail_streak} cycles in a row "
                    f"({self._send_error or self._last_send_error})"
                )
            health = Health(
                fresh=complete,
                overrun=overrun,
                drive_fault=drive_fault,
                drive_heartbeat_lost=step_hb is HeartbeatState.TIMED_OUT,
                encoder_heartbeat_lost=enc_hb is HeartbeatState.TIMED_OUT,
                bus_error=bus_error,
            )
            fb = drive.feedback
            t_sample = None if opt.lockstep else t_sync - self._last_sync_ns_at_start
            rec = self.cycle.step(
                k,
                enc.feedback.position_rad,
                fb.position_rad,
                float(fb.current_actual_permille),
                health,
                t_sample,
            )
            if rec.safe.quick_stop and latched_at is None:
                latched_at = k
                trip = self.cycle.guard.trip
                res.fault = trip
                res.exit_reason = "fault"
                drive.request(DriveTarget.QUICK_STOP)
                if trip is not None:
                    self._event(
                        LogLevel.ERROR,
                        f"safety fault: {trip.reason.value}: {trip.detail}",
                        rec.t_ns,
                    )
            coll = rec.safe.status.collision
            if coll is not None and coll.event is not None:
                self._event(
                    LogLevel.WARNING if coll.in_contact else LogLevel.INFO,
                    coll.event,
                    rec.t_ns,
                )
            drive.step(self.wall_ns())
            self._send(drive.make_rpdo(rec.safe.current_permille))
            if self._send_error is not None:  # SYNC, heartbeat or RPDO given up
                send_fail_streak += 1
                self._last_send_error = self._send_error
            else:
                send_fail_streak = 0
            t_done = self.wall_ns()
            compute_us = (t_done - t_fb) / 1e3
            latency_us = (t_fb - t_sync) / 1e3
            late_us = wake_err_ns / 1e3 + (t_done - t_sync) / 1e3
            overrun = (not opt.lockstep) and late_us > self.tolerance_us
            res.timing.add(wake_err_ns / 1e3, compute_us, latency_us if complete else None, overrun)
            res.records.append(rec)
            if chan is not None and rec_sink is not None:
                rec_sink.put(chan.state, rec.t_ns, rec)
                rec_sink.put(
                    chan.timing,
                    rec.t_ns,
                    TimingRecord(wake_err_ns / 1e3, compute_us, latency_us, overrun),
                )
                if k % 10 == 0:
                    rec_sink.put(
                        chan.joint_states,
                        rec.t_ns,
                        JointStates(
                            rec.t_ns,
                            (
                                JointState("link", rec.q_rad, rec.dq_rad_s, rec.spring_torque_nm),
                                JointState(
                                    "motor", rec.theta_rad, rec.dtheta_rad_s, rec.safe.torque_nm
                                ),
                            ),
                        ),
                    )
            if opt.status_line is not None and k % status_every == 0:
                opt.status_line(rec)
            k += 1
            if not opt.lockstep:
                # More than a period late (a stall of this process or machine): skip to the
                # present. The controller sees the real sample times, so its estimates stay
                # right. Skipped cycles are counted; they are missed deadlines only when the
                # stall is longer than the tolerance.
                behind = (clock.now_ns() // self.period_ns) - k
                if behind >= 2:
                    res.timing.skipped_cycles += behind
                    if behind * self.period_ns > self.tolerance_us * 1e3:
                        res.timing.missed_deadlines += behind
                    # The controller's filters must not fall behind real time: the skipped
                    # cycles run as stale ones (no sample, nothing sent) and are logged.
                    stale = replace(health, fresh=False, sample_owed=False)
                    # their times lie between the last sample and now, before the next SYNC,
                    # so log times never go back
                    now = self.wall_ns() - self._last_sync_ns_at_start
                    step_ns = max(1, (now - rec.t_ns) // (behind + 1))
                    for j in range(behind):
                        skipped = self.cycle.step(
                            k + j, rec.q_rad, rec.theta_rad, rec.current_meas_permille, stale,
                            rec.t_ns + (j + 1) * step_ns,
                        )
                        res.records.append(skipped)
                        if chan is not None and rec_sink is not None:
                            rec_sink.put(chan.state, skipped.t_ns, skipped)
                    k += behind
            if latched_at is not None and k - latched_at >= QUICK_STOP_CYCLES:
                break
            if self._stop is not None:
                res.exit_reason = "interrupted"
                self._event(LogLevel.WARNING, f"stop requested: {self._stop}", rec.t_ns)
                break
        self._in_run = False
        res.wall_s = time.perf_counter() - wall_start
        return res

    # --- bring-down -----------------------------------------------------------------------------
    def bring_down(self) -> None:
        """Zero torque, disable, NMT stop. Best effort: never raises on a dead device."""
        try:
            deadline = self.wall_ns() + DISABLE_TIMEOUT_NS
            self.drive.request(DriveTarget.DISABLED)
            while self.wall_ns() < deadline:
                d0, e0 = self.drive.feedback.samples, self.encoder.feedback.samples
                t = self._sync()
                wait = self.period_ns * (50 if self.opt.lockstep else 1)
                self._gather(d0, e0, t + wait)
                step = self.drive.step(self.wall_ns())
                self._send(self.drive.make_rpdo(0.0))
                if step.reached:
                    break
                if not self.opt.lockstep:
                    time.sleep(self.period_ns * 1e-9)
            for node in (self.cfg.can.drive_node, self.cfg.can.encoder_node):
                send_nmt(self.bus, NmtCommand.STOP, node)
            self._idle()
        except (BusError, CanOpenError):
            pass

    def execute(self) -> RunResult:
        """bring_up, run, and always bring_down."""
        realtime = not self.opt.lockstep
        if realtime:
            # A full garbage collection of the growing record list stalled the loop for
            # 120–250 ms (BENCHMARKS.md): collect and freeze now, before the drive is
            # enabled, and collect nothing until the run is over (its garbage is bounded).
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
