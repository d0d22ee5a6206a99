"""Heartbeat producer and consumer (CiA 301 §7.2.8.3.2), driven by ``t_ns`` passed in.

A consumer watches one producer. It starts at the first heartbeat received (a boot-up message
is not a heartbeat: it puts the monitor back to waiting, because a rebooted producer may not
be configured yet) and times out when ``t_ns - last heartbeat > timeout_ns``. A device that
gets a new consumer configuration (0x1016) starts new monitors, which wait for the next
heartbeat: a producer must keep beating after configuring its consumers. Nothing here reads
a clock, so lockstep runs are repeatable.
"""

from __future__ import annotations

from enum import Enum

import can

from drivers.cia301.nmt import NmtState, make_heartbeat


class HeartbeatState(Enum):
    """What a consumer knows about its producer."""

    DISABLED = "disabled"  # no consumer time configured
    WAITING = "waiting"  # no heartbeat received yet (or producer rebooted)
    ALIVE = "alive"
    TIMED_OUT = "timed out"


class HeartbeatMonitor:
    """Consumer of one node's heartbeat."""

    def __init__(self, node_id: int, timeout_ns: int) -> None:
        self.node_id = node_id
        self.timeout_ns = timeout_ns
        self.last_t_ns: int | None = None  # arrival of the last heartbeat
        self.last_state: NmtState | None = None  # NMT state it carried
        self.timeouts = 0  # number of times the producer was lost
        self.state = HeartbeatState.WAITING if timeout_ns > 0 else HeartbeatState.DISABLED

    def on_heartbeat(self, nmt_state: NmtState, t_ns: int) -> bool:
        """Record a heartbeat (or boot-up); True if it ends a timeout (producer is back)."""
        self.last_state = nmt_state
        if nmt_state is NmtState.BOOT_UP:
            recovered = self.state is HeartbeatState.TIMED_OUT
            self.last_t_ns = None
            if self.state is not HeartbeatState.DISABLED:
                self.state = HeartbeatState.WAITING
            return recovered
        self.last_t_ns = t_ns
        if self.state is HeartbeatState.DISABLED:
            return False
        recovered = self.state is HeartbeatState.TIMED_OUT
        self.state = HeartbeatState.ALIVE
        return recovered

    def poll(self, t_ns: int) -> bool:
        """Update for time ``t_ns``; True exactly once, when the producer is declared lost."""
        if self.state is not HeartbeatState.ALIVE or self.last_t_ns is None:
            return False
        if t_ns - self.last_t_ns > self.timeout_ns:
            self.state = HeartbeatState.TIMED_OUT
            self.timeouts += 1
            return True
        return False


class HeartbeatProducer:
    """Produces a node's heartbeat every ``period_ns`` (0 = off), first at the first poll."""

    def __init__(self, node_id: int, period_ns: int, state: NmtState = NmtState.OPERATIONAL):
        self.node_id = node_id
        self.state = state
        self._period_ns = period_ns
        self._next_ns: int | None = None

    @property
    def period_ns(self) -> int:
        """Production period, ns (0 = not producing)."""
        return self._period_ns

    def restart(self, period_ns: int, t_ns: int | None = None) -> None:
        """Change the period; the next heartbeat is due at ``t_ns + period`` (or the next poll)."""
        self._period_ns = period_ns
        self._next_ns = None if t_ns is None else t_ns + period_ns

    def poll(self, t_ns: int) -> can.Message | None:
        """The heartbeat frame if one is due at ``t_ns``, else ``None``."""
        if self._period_ns <= 0:
            return None
        if self._next_ns is not None and t_ns < self._next_ns:
            return None
        if self._next_ns is None or t_ns - self._next_ns >= self._period_ns:
            self._next_ns = t_ns + self._period_ns  # first beat, or fell behind: re-anchor
        else:
            self._next_ns += self._period_ns
        return make_heartbeat(self.node_id, self.state)
