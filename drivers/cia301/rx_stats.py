"""Counters of what a receive path did with each frame (the 1 kHz path reports, never raises)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(slots=True)
class RxStats:
    """Frame counters of one host or emulated node; every received frame lands in one bucket."""

    accepted: int = 0  # decoded and used
    foreign: int = 0  # another node's or a broadcast service this node does not consume
    unknown: int = 0  # this node's COB-ID, but a service it does not handle here
    malformed: int = 0  # a handled service with a wrong length, content, RTR or state
    bus_errors: int = 0  # CAN error frames
    internal_errors: int = 0  # the decoder raised (a bug); frame dropped, loop kept alive

    @property
    def total(self) -> int:
        """All frames seen."""
        return (
            self.accepted
            + self.foreign
            + self.unknown
            + self.malformed
            + self.bus_errors
            + self.internal_errors
        )
