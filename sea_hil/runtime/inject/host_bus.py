"""Host-side injection: a python-can bus wrapper whose sends and receives fail on cue.

Like python-can's ``ThreadSafeBus`` it wraps any bus and is used in its place; the controller
node never knows. ``now_ns`` tells the run's time (ns since cycle 0, None outside the run
loop, when nothing is injected), so bring-up and bring-down are never disturbed.
"""

from __future__ import annotations

import errno
import random
from collections.abc import Callable, Iterable

import can

from sea_hil.config import FaultsConfig
from sea_hil.injection import Injection, Side

RunTime = Callable[[], int | None]  # ns since cycle 0, None outside the run loop


class InjectingBus(can.BusABC):
    """``inner`` with ENOBUFS on sends (``enobufs=P``) and bus off on receives (``rxerror@T``).

    ``send`` raises ``can.CanOperationError`` (errno ENOBUFS) with probability P while an
    ``enobufs`` item is active; ``recv`` raises ``can.CanOperationError`` while ``rxerror`` is.
    """

    def __init__(
        self, inner: can.BusABC, items: Iterable[Injection], seed: int, now_ns: RunTime
    ) -> None:
        self.inner = inner
        self.items = tuple(items)
        self.rng = random.Random(seed)
        self.now_ns = now_ns
        self.send_failures = 0
        self.recv_failures = 0
        self.channel_info = getattr(inner, "channel_info", "injecting")
        super().__init__(channel=self.channel_info)

    def _active(self, name: str) -> list[Injection]:
        t = self.now_ns()
        if t is None:
            return []
        return [f for f in self.items if f.name == name and f.active(t)]

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        for f in self._active("enobufs"):
            p = f.number
            if p >= 1.0 or self.rng.random() < p:
                self.send_failures += 1
                raise can.CanOperationError(
                    f"Failed to transmit: [Errno {errno.ENOBUFS}] No buffer space available "
                    f"(injected: {f.text})",
                    error_code=errno.ENOBUFS,
                )
        self.inner.send(msg, timeout)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        items = self._active("rxerror")
        if items:
            self.recv_failures += 1
            raise can.CanOperationError(f"bus off: receive failed (injected: {items[0].text})")
        msg: can.Message | None = self.inner.recv(timeout)
        return msg

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        raise NotImplementedError  # recv is overridden

    def shutdown(self) -> None:
        """Marks the wrapper shut; the inner bus stays its owner's to shut down."""
        super().shutdown()

    def __del__(self) -> None:  # owns nothing; python-can would warn about a missed shutdown
        pass


def wrap_host_bus(faults: FaultsConfig, bus: can.BusABC, now_ns: RunTime) -> can.BusABC:
    """``bus`` with the host side of ``faults`` injected (``bus`` itself when it has none)."""
    items = faults.plan.of(Side.HOST)
    if not items:
        return bus
    return InjectingBus(bus, items, faults.plan.seed_for(Side.HOST, faults.seed), now_ns)
