"""Clocks for the cycle loop: real time with absolute deadlines, or lockstep; and ``Clocks``,
every time source of one controller run in one object.

Real time: cycle k is due at t0 + k·T (absolute, so errors never accumulate); the loop sleeps
until shortly before the deadline and spins the rest, which keeps the wake-up error near the
machine's floor. Lockstep: time is k·T, nothing waits, and a run is bit-for-bit repeatable.

``Clocks`` implementations: ``LockstepClocks`` (against another process, supervision on the
wall clock), ``SteppedClocks`` (supervision moves a fixed step per wait: the fault matrix),
``VirtualClocks`` (in process: supervision = SYNCs × period), ``RealTimeClocks``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass

from sea_hil.sampling import SampleSchedule, Slot


class LockstepClock:
    """t(k) = k·T exactly; waiting returns at once."""

    realtime = False

    def __init__(self, period_ns: int) -> None:
        self.period_ns = period_ns
        self._now = 0

    def start(self, t0_monotonic_ns: int | None = None) -> None:
        del t0_monotonic_ns
        self._now = 0

    def now_ns(self) -> int:
        return self._now

    def wait_cycle(self, k: int) -> int:
        """Wait for cycle k; returns its wake-up error in ns (always 0)."""
        self._now = k * self.period_ns
        return 0


class RealTimeClock:
    """Absolute 1 kHz-style deadlines on ``time.monotonic_ns``."""

    realtime = True

    def __init__(self, period_ns: int, spin_ns: int = 150_000) -> None:
        self.period_ns = period_ns
        self.spin_ns = spin_ns
        self._t0 = 0

    def start(self, t0_monotonic_ns: int | None = None) -> None:
        """Cycle 0 is due at ``t0_monotonic_ns`` (default: now)."""
        self._t0 = time.monotonic_ns() if t0_monotonic_ns is None else t0_monotonic_ns

    def now_ns(self) -> int:
        """ns since ``start()``."""
        return time.monotonic_ns() - self._t0

    def deadline_ns(self, k: int) -> int:
        return k * self.period_ns

    def wait_cycle(self, k: int) -> int:
        """Sleep, then spin, until cycle k is due; returns the wake-up error (ns, ≥ 0 late)."""
        due = self._t0 + k * self.period_ns
        now = time.monotonic_ns()
        remaining = due - now - self.spin_ns
        if remaining > 0:
            time.sleep(remaining * 1e-9)
        while (now := time.monotonic_ns()) < due:
            pass
        return now - due


@dataclass(frozen=True)
class RealtimeSetup:
    scheduler: str  # "SCHED_FIFO 50" or why not
    affinity: str  # "CPU 1" or why not


def try_realtime(priority: int = 50, cpu: int | None = None) -> RealtimeSetup:
    """Ask for SCHED_FIFO and pin to one CPU where permitted; says what happened."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        sched = f"SCHED_FIFO {priority}"
    except (OSError, AttributeError) as exc:
        sched = f"SCHED_OTHER (SCHED_FIFO not permitted: {getattr(exc, 'strerror', exc)})"
    try:
        cpus = sorted(os.sched_getaffinity(0))
        chosen = cpus[-1] if cpu is None else cpu
        os.sched_setaffinity(0, {chosen})
        aff = f"CPU {chosen}"
    except (OSError, AttributeError, IndexError) as exc:
        aff = f"unpinned ({getattr(exc, 'strerror', exc)})"
    return RealtimeSetup(sched, aff)


# --- the clocks of one controller run -----------------------------------------------------------


class Clocks:
    """Every time source of a controller run, in one object (base: lockstep on the wall clock).

    - the *cycle clock*: when cycle k is due and what time its sample gets (``wait_cycle``,
      ``sample_ns``, ``behind``); lockstep: k·T exactly, nothing waits;
    - the *supervision clock* (``supervision_ns``): heartbeats, state-machine and SDO timeouts,
      frame times; ns since these clocks were made;
    - *waiting*: how long one receive may block (``recv_timeout_s``), what runs meanwhile
      (``idle``: the in-process emulator's pump), and pacing between bring-up and bring-down
      SYNCs (``pace``).

    Subclasses fill narrow hooks; a later clock (injected stalls, jittered sample times) is one
    more subclass, not a flag.
    """

    realtime = False  # real-time pacing: absolute deadlines, measured sample times, overruns

    def __init__(
        self,
        period_ns: int,
        on_idle: Callable[[], object] | None = None,
        wall_ns: Callable[[], int] = time.monotonic_ns,
    ) -> None:
        self.period_ns = period_ns
        self.on_idle = on_idle  # called while waiting (the in-process emulator's pump)
        self._wall = wall_ns
        self._t0_wall = wall_ns()
        self._cycle: LockstepClock | RealTimeClock = self._make_cycle_clock()
        self._running = False
        self._t_start_ns = 0  # supervision time of cycle 0's SYNC

    def _make_cycle_clock(self) -> LockstepClock | RealTimeClock:
        return LockstepClock(self.period_ns)

    # --- supervision clock --------------------------------------------------------------------
    def supervision_ns(self) -> int:
        """Supervision time, ns since these clocks were made."""
        return self._wall() - self._t0_wall

    def sync_sent(self) -> None:
        """A SYNC went out (hook: virtual supervision time advances a period)."""

    # --- cycle clock --------------------------------------------------------------------------
    def start_run(self, t_sync_ns: int) -> None:
        """Cycle 0 is the SYNC sent at supervision time ``t_sync_ns``."""
        self._t_start_ns = t_sync_ns
        self._cycle.start()
        self._running = True

    def end_run(self) -> None:
        self._running = False

    def cycle_ns(self) -> int:
        """The cycle clock, ns since cycle 0 (0 before the run)."""
        return self._cycle.now_ns()

    def run_time_ns(self) -> int | None:
        """The cycle clock inside the run, None outside it (fault injection, tests)."""
        return self._cycle.now_ns() if self._running else None

    def wait_cycle(self, k: int) -> int:
        """Wait until cycle k is due; returns the wake-up error, ns (≥ 0: late)."""
        return self._cycle.wait_cycle(k)

    def sample_ns(self, k: int, t_sync_ns: int) -> int | None:
        """The sample time of cycle k whose SYNC went at supervision time ``t_sync_ns``, ns
        since cycle 0; None: exactly k·T (lockstep)."""
        del k, t_sync_ns
        return None

    def since_start_ns(self) -> int:
        """Supervision time since cycle 0's SYNC, ns (times of skipped cycles)."""
        return self.supervision_ns() - self._t_start_ns

    def behind(self, k: int) -> int:
        """Cycles the loop is behind when cycle k is next (a stall); always 0 in lockstep."""
        del k
        return 0

    def sends_sync(self) -> bool:
        """Whether this cycle's SYNC goes out (False: an injected lost SYNC)."""
        return True

    def transmits(self) -> bool:
        """Whether the controller sends anything this cycle (False: an injected stall)."""
        return True

    # --- waiting ------------------------------------------------------------------------------
    def idle(self) -> None:
        """Let the other side run while we wait (the in-process emulator's pump)."""
        if self.on_idle is not None:
            self.on_idle()

    def recv_timeout_s(self, remaining_ns: int) -> float | None:
        """How long one receive may block with ``remaining_ns`` left; None: stop waiting."""
        return min(remaining_ns * 1e-9, 0.002 if self.on_idle is not None else 0.05)

    def pace(self, since_ns: int) -> None:
        """Between bring-up and bring-down SYNCs: wait out the period begun at ``since_ns``."""
        del since_ns


class LockstepClocks(Clocks):
    """Lockstep against another process: cycle time k·T, supervision on the wall clock."""


class SteppedClocks(Clocks):
    """Lockstep with a supervision clock that moves ``step_ns`` at each wait (``idle``) and
    when ``advance`` is called: heartbeats and timeouts as reproducible as the plant."""

    def __init__(
        self, period_ns: int, step_ns: int, on_idle: Callable[[], object] | None = None
    ) -> None:
        self._now_ns = 0
        self.step_ns = step_ns
        super().__init__(period_ns, on_idle, lambda: self._now_ns)

    def advance(self, ns: int) -> None:
        self._now_ns += ns

    def idle(self) -> None:
        self.advance(self.step_ns)
        super().idle()

    def recv_timeout_s(self, remaining_ns: int) -> float | None:
        del remaining_ns
        return 0.0  # time moves only while idle: blocking would gain nothing


class VirtualClocks(Clocks):
    """In-process lockstep (demo, tests): supervision time is SYNCs sent × period, shared with
    the emulator, so heartbeats and timeouts are as deterministic as the plant whatever the
    machine's load; a wait for feedback ends as soon as the pumped emulator has answered."""

    def __init__(self, period_ns: int, on_idle: Callable[[], object] | None = None) -> None:
        self._virtual_ns = 0
        super().__init__(period_ns, on_idle, lambda: self._virtual_ns)

    def sync_sent(self) -> None:
        self._virtual_ns += self.period_ns

    def recv_timeout_s(self, remaining_ns: int) -> float | None:
        del remaining_ns
        return None  # the pumped emulator has answered all it will


class RealTimeClocks(Clocks):
    """Real time: absolute deadlines (``RealTimeClock``, spinning the last ``spin_ns``),
    measured sample times, stalls skipped, bring-up paced at one SYNC per period."""

    realtime = True

    def __init__(self, period_ns: int, spin_ns: int = 150_000) -> None:
        self.spin_ns = spin_ns
        super().__init__(period_ns)

    def _make_cycle_clock(self) -> LockstepClock | RealTimeClock:
        return RealTimeClock(self.period_ns, self.spin_ns)

    def start_run(self, t_sync_ns: int) -> None:
        """Cycle 1 is due a period after the later of cycle 0's SYNC and now (bring-up's
        garbage collection may have taken a while since)."""
        self._t_start_ns = t_sync_ns
        now = self._wall()
        self._cycle.start(max(self._t0_wall + t_sync_ns, now - self.period_ns))
        self._running = True

    def sample_ns(self, k: int, t_sync_ns: int) -> int | None:
        del k
        return t_sync_ns - self._t_start_ns

    def behind(self, k: int) -> int:
        return self._cycle.now_ns() // self.period_ns - k

    def recv_timeout_s(self, remaining_ns: int) -> float | None:
        return min(remaining_ns * 1e-9, 0.05)

    def pace(self, since_ns: int) -> None:
        time.sleep(max(0.0, (self.period_ns - (self.supervision_ns() - since_ns)) * 1e-9))


class ScheduledClocks(Clocks):
    """Lockstep clocks with timing faults: another ``Clocks`` whose cycle k samples at the
    schedule's time and sends its SYNC (or anything) as the schedule says
    (``sea_hil.sampling``; the emulator integrates the plant over the same intervals)."""

    def __init__(self, inner: Clocks, schedule: SampleSchedule) -> None:
        # no super().__init__: every clock is the inner one's
        self.inner = inner
        self.schedule = schedule
        self.period_ns = inner.period_ns
        self.realtime = inner.realtime
        self._slot = Slot.NORMAL

    @property
    def on_idle(self) -> Callable[[], object] | None:
        return self.inner.on_idle

    @on_idle.setter
    def on_idle(self, fn: Callable[[], object] | None) -> None:
        self.inner.on_idle = fn

    def wait_cycle(self, k: int) -> int:
        self._slot = self.schedule.cycle(k)[1]
        return self.inner.wait_cycle(k)

    def sample_ns(self, k: int, t_sync_ns: int) -> int | None:
        del t_sync_ns
        return self.schedule.cycle(k)[0]

    def sends_sync(self) -> bool:
        return self._slot is not Slot.NO_SYNC

    def transmits(self) -> bool:
        return self._slot is not Slot.STALLED

    def end_run(self) -> None:
        self._slot = Slot.NORMAL
        self.inner.end_run()

    def supervision_ns(self) -> int:
        return self.inner.supervision_ns()

    def sync_sent(self) -> None:
        self.inner.sync_sent()

    def start_run(self, t_sync_ns: int) -> None:
        self.inner.start_run(t_sync_ns)

    def cycle_ns(self) -> int:
        return self.inner.cycle_ns()

    def run_time_ns(self) -> int | None:
        return self.inner.run_time_ns()

    def since_start_ns(self) -> int:
        return self.inner.since_start_ns()

    def behind(self, k: int) -> int:
        return self.inner.behind(k)

    def idle(self) -> None:
        self.inner.idle()

    def recv_timeout_s(self, remaining_ns: int) -> float | None:
        return self.inner.recv_timeout_s(remaining_ns)

    def pace(self, since_ns: int) -> None:
        self.inner.pace(since_ns)


def with_timing_faults(clocks: Clocks, schedule: SampleSchedule) -> Clocks:
    """``clocks`` with the timing faults of ``schedule`` (lockstep only; real time has its
    own jitter and stalls, and ignores them); ``clocks`` itself without any."""
    if schedule.nominal or clocks.realtime:
        return clocks
    return ScheduledClocks(clocks, schedule)


def clocks_for(period_ns: int, lockstep: bool) -> Clocks:
    """The clocks of ``sea-hil run``: lockstep against another process, or real time."""
    return LockstepClocks(period_ns) if lockstep else RealTimeClocks(period_ns)
