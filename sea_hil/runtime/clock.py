"""Clocks for the cycle loop: real time with absolute deadlines, or lockstep.

Real time: cycle k is due at t0 + k·T (absolute, so errors never accumulate); the loop sleeps
until shortly before the deadline and spins the rest, which keeps the wake-up error near the
machine's floor. Lockstep: time is k·T, nothing waits, and a run is bit-for-bit repeatable.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass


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
