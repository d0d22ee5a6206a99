"""The controller's link to its two devices: one object for everything that touches the bus.

Per cycle (``cycle``): drain late frames ─► write off samples owed too long ─► SYNC (+ the
heartbeat when due) ─► gather this SYNC's TPDOs. Around it: sends with retries, the receive
path, SDO clients, and the failure state the health check reads (``rx_error``,
``failing_for``). Outside the run a failure raises BusError; inside it is latched (``live``),
so the safety layer can stop the drive.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import can
from canopen.objectdictionary import ObjectDictionary

from drivers.cia301.bus_sdo import BusSdoClient
from drivers.cia301.heartbeat import HeartbeatProducer
from drivers.cia301.sync import make_sync
from drivers.cia402 import DriveHost
from drivers.cia406 import EncoderHost
from sea_hil.errors import BusError
from sea_hil.runtime.clock import Clocks
from sea_hil.summary.bus import BusStats

SEND_RETRIES = 3
SEND_RETRY_BUDGET_NS = 200_000  # real time: retries of one frame end this long after the first
SEND_RETRY_PAUSE_S = 20e-6  # real time: let the TX queue drain a little between attempts
LOST_AFTER = 2  # periods after which an unanswered SYNC's TPDO is presumed lost

FrameLog = Callable[[can.Message, bool], None]  # (frame, received) → logged


def write_off(need: int, have: int, late: int) -> tuple[int, int]:
    """Samples still owed by earlier SYNCs (``need`` > ``have``) are written off once they
    have been outstanding for more than LOST_AFTER cycles; returns (need, late cycles)."""
    if need <= have:
        return have, 0
    late += 1
    return (have, 0) if late > LOST_AFTER else (need, late)


@dataclass(frozen=True, slots=True)
class LinkSample:
    """What one link cycle brought: the SYNC's supervision time (ns) and whether both
    devices' samples for it are in."""

    t_sync_ns: int
    complete: bool


class Link:
    """SYNC, heartbeat, sends and receives of the controller, on ``clocks``."""

    def __init__(
        self,
        bus: can.BusABC,
        clocks: Clocks,
        drive: DriveHost,
        encoder: EncoderHost,
        heartbeat: HeartbeatProducer,
        stats: BusStats,
        frame_log: FrameLog | None = None,
    ) -> None:
        self.bus = bus
        self.clocks = clocks
        self.drive = drive
        self.encoder = encoder
        self.heartbeat = heartbeat
        self.stats = stats
        self.frame_log = frame_log
        self.live = False  # in the run: failures are latched, not raised
        self.last_sync_ns = 0  # supervision time of the last SYNC sent
        self.sync_sent = True
        self.rx_error: str | None = None
        self.send_error: str | None = None  # the last failed send of this cycle
        self.last_send_error = ""
        self._fail_streak = 0  # cycles in a row (before this one) with a frame given up
        self._need = (0, 0)  # samples owed (drive, encoder) by the SYNCs sent so far
        self._late = (0, 0)  # cycles they have been outstanding

    # --- sending -----------------------------------------------------------------------------
    def send(self, msg: can.Message) -> bool:
        """Send with a few retries (e.g. ENOBUFS); a persistent failure is counted, not raised.

        Retries stay within the cycle: at most SEND_RETRIES attempts, and in real time at most
        SEND_RETRY_BUDGET_NS after the first, with a short pause for the TX queue to drain.
        ``send_retries`` counts the extra attempts, ``send_errors`` the frames given up.
        """
        if self.live and not self.clocks.transmits():
            return True  # a stalled controller sends nothing (injected, ``sea_hil.sampling``)
        realtime = self.clocks.realtime
        t_first = time.monotonic_ns() if realtime else 0
        error: can.CanError | None = None
        for attempt in range(SEND_RETRIES):
            if attempt:
                self.stats.send_retries += 1
            try:
                self.bus.send(msg)
                self.stats.tx(msg.dlc)
                if self.frame_log is not None:
                    self.frame_log(msg, False)
                return True
            except can.CanError as exc:
                error = exc
                if realtime:
                    if time.monotonic_ns() - t_first > SEND_RETRY_BUDGET_NS:
                        break
                    time.sleep(SEND_RETRY_PAUSE_S)
        self.stats.send_errors += 1
        self.send_error = f"cannot send 0x{msg.arbitration_id:03X}: {error}"
        return False

    def send_or_raise(self, msg: can.Message) -> None:
        """Raises BusError when ``msg`` cannot be sent."""
        if not self.send(msg):
            raise BusError(f"{self.bus.channel_info}: cannot send 0x{msg.arbitration_id:03X}")

    def heartbeat_if_due(self) -> None:
        beat = self.heartbeat.poll(self.clocks.supervision_ns())
        if beat is not None:
            self.send(beat)

    def sync(self) -> int:
        """SYNC (and the heartbeat when due); returns the SYNC's supervision time, ns.

        Raises BusError when the SYNC cannot be sent, except in the run (see ``sync_sent``).
        """
        self.clocks.sync_sent()
        t = self.clocks.supervision_ns()
        if self.live and not (self.clocks.sends_sync() and self.clocks.transmits()):
            self.sync_sent = False  # an injected lost SYNC or stall
        elif self.live:
            self.sync_sent = self.send(make_sync())
        else:
            self.send_or_raise(make_sync())
        self.heartbeat_if_due()
        self.last_sync_ns = t
        return t

    # --- receiving ---------------------------------------------------------------------------
    def dispatch(self, msg: can.Message) -> None:
        """Hand a received frame to both hosts (each ignores what is not its node's)."""
        t = self.clocks.supervision_ns()
        self.stats.rx(msg.dlc)
        self.drive.receive(msg, t)
        self.encoder.receive(msg, t)
        if self.frame_log is not None:
            self.frame_log(msg, True)

    def _receive_failed(self, exc: Exception) -> None:
        """In the run a receive failure is latched (health.bus_error); else it raises."""
        text = f"{self.bus.channel_info}: receive failed: {type(exc).__name__}: {exc}"
        if not self.live:
            raise BusError(text) from exc
        if self.rx_error is None:
            self.rx_error = text

    def drain(self) -> None:
        """Dispatch every frame already received, without waiting."""
        if self.rx_error is not None:
            return  # the receive path failed: nothing more is read this run
        try:
            while (msg := self.bus.recv(timeout=0)) is not None:
                self.dispatch(msg)
        except Exception as exc:  # anything: a dead receive path must not pass silently
            self._receive_failed(exc)

    def gather(self, drive_seen: int, enc_seen: int, deadline_ns: int) -> bool:
        """Receive until both devices have more than ``*_seen`` samples or the supervision
        clock passes ``deadline_ns``; True if complete."""
        while True:
            self.clocks.idle()
            self.drain()
            drive, encoder = self.drive.feedback, self.encoder.feedback
            if drive.samples > drive_seen and encoder.samples > enc_seen:
                return True
            remaining = deadline_ns - self.clocks.supervision_ns()
            timeout = self.clocks.recv_timeout_s(remaining)
            if timeout is None or remaining <= 0 or self.rx_error is not None:
                return False
            try:
                msg = self.bus.recv(timeout=timeout)
                if msg is not None:
                    self.dispatch(msg)
            except Exception as exc:  # anything: a dead receive path must not pass silently
                self._receive_failed(exc)
                return False

    def exchange(self, wait_ns: int) -> int:
        """One SYNC outside the run and a wait of up to ``wait_ns`` for its samples; returns
        the SYNC's supervision time."""
        d0, e0 = self.drive.feedback.samples, self.encoder.feedback.samples
        t = self.sync()
        self.gather(d0, e0, t + wait_ns)
        return t

    def sdo(self, node: int, dictionary: ObjectDictionary, timeout_s: float) -> BusSdoClient:
        """An SDO client of ``node`` that keeps dispatching other frames while it waits."""
        return BusSdoClient(self.bus, node, dictionary, timeout_s=timeout_s,
                            on_idle=self.clocks.idle, on_other=self.dispatch)  # fmt: skip

    # --- the run -----------------------------------------------------------------------------
    def start_run(self) -> None:
        """From here a receive or send failure is latched, not raised; cycle 0 uses the
        samples of the last SYNC sent (bring-up's)."""
        self.live = True
        self._need = (self.drive.feedback.samples, self.encoder.feedback.samples)
        self._late = (0, 0)
        self._fail_streak = 0

    def end_run(self) -> None:
        self.live = False

    def cycle(self, wait_ns: int) -> LinkSample:
        """Late frames, SYNC, and this SYNC's TPDOs (waiting up to ``wait_ns``).

        Each SYNC is answered by one TPDO1 per device, in order: this SYNC's sample is in once
        every SYNC sent so far is answered. A frame owed for more than LOST_AFTER periods is
        presumed lost, so one lost frame costs a few cycles. Lockstep: what a SYNC gets has
        all arrived by the end of its gather, so a frame missing then is lost, nothing owed.
        """
        self.send_error = None
        self.drain()  # late TPDOs of earlier SYNCs belong to earlier samples
        have = (self.drive.feedback.samples, self.encoder.feedback.samples)
        if not self.clocks.realtime:
            need = have
        else:
            d, d_late = write_off(self._need[0], have[0], self._late[0])
            e, e_late = write_off(self._need[1], have[1], self._late[1])
            need, self._late = (d, e), (d_late, e_late)
        t_sync = self.sync()
        # no SYNC on the bus: no sample is coming, and none is owed
        complete = self.sync_sent and self.gather(need[0], need[1], t_sync + wait_ns)
        if self.sync_sent:
            need = (need[0] + 1, need[1] + 1)
        self._need = need
        return LinkSample(t_sync, complete)

    def first_cycle(self) -> LinkSample:
        """Cycle 0: the SYNC that showed the drive enabled, its samples in."""
        self.send_error = None
        return LinkSample(self.last_sync_ns, True)

    def failing_for(self) -> int:
        """Cycles in a row with a frame given up, this cycle's so far included."""
        return self._fail_streak + (self.send_error is not None)

    def end_cycle(self) -> None:
        """After the cycle's last send: count it into the failure streak."""
        if self.send_error is not None:  # SYNC, heartbeat or RPDO given up
            self._fail_streak += 1
            self.last_send_error = self.send_error
        else:
            self._fail_streak = 0
