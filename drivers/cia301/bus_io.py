"""Thin, non-blocking bus helpers shared by bring-up, tests and the runtime loops."""

from __future__ import annotations

from collections.abc import Callable, Iterable

import can

from drivers.errors import BusIoError


def send_all(bus: can.BusABC, frames: Iterable[can.Message]) -> int:
    """Send frames in order; returns how many. Raises ``BusIoError`` if the bus refuses one."""
    count = 0
    try:
        for frame in frames:
            bus.send(frame)
            count += 1
    except can.CanError as exc:
        raise BusIoError(f"CAN send failed on {bus.channel_info}: {exc}") from exc
    return count


def drain(bus: can.BusABC, handle: Callable[[can.Message], None], limit: int = 10_000) -> int:
    """Hand every frame already queued on ``bus`` to ``handle`` without waiting.

    Returns the number of frames; stops after ``limit``. Raises ``BusIoError`` if receiving
    fails.
    """
    count = 0
    try:
        while count < limit:
            msg = bus.recv(timeout=0)
            if msg is None:
                break
            handle(msg)
            count += 1
    except can.CanError as exc:
        raise BusIoError(f"CAN receive failed on {bus.channel_info}: {exc}") from exc
    return count
