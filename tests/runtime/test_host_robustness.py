"""The controller's bus path: failed sends are retried within the cycle and counted; an
exception anywhere in the receive path latches BUS_ERROR instead of killing the loop."""

from __future__ import annotations

import errno
from collections.abc import Callable, Iterator

import can
import pytest
from helpers import config, keep_records

from drivers.cia402 import DriveState
from sea_hil.errors import BusError
from sea_hil.runtime.clock import SteppedClocks
from sea_hil.runtime.controller import ControllerNode
from sea_hil.runtime.emulator import PlantEmulator
from sea_hil.runtime.session import InProcessPair, in_process_pair
from sea_hil.safety.watchdog import TripReason
from sea_hil.sim import simulate


class FlakyBus(can.BusABC):
    """Wraps a bus; ``fail_send(msg)`` / ``fail_recv()`` decide which calls raise."""

    def __init__(
        self,
        inner: can.BusABC,
        fail_send: Callable[[can.Message], BaseException | None] = lambda m: None,
        fail_recv: Callable[[], BaseException | None] = lambda: None,
    ) -> None:
        self.inner, self.fail_send, self.fail_recv = inner, fail_send, fail_recv
        self.channel_info = "flaky"
        super().__init__(channel="flaky")

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        exc = self.fail_send(msg)
        if exc is not None:
            raise exc
        self.inner.send(msg, timeout)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        exc = self.fail_recv()
        if exc is not None:
            raise exc
        msg: can.Message | None = self.inner.recv(timeout)
        return msg

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        raise NotImplementedError

    def __del__(self) -> None:
        pass


@pytest.fixture
def pair() -> Iterator[Callable[..., tuple[ControllerNode, PlantEmulator, FlakyBus]]]:
    pairs: list[InProcessPair] = []

    def make(cfg, **flaky):  # type: ignore[no-untyped-def]
        wrapped: list[FlakyBus] = []

        def wrap(bus: can.BusABC) -> can.BusABC:
            wrapped.append(FlakyBus(bus, **flaky))
            return wrapped[0]

        # Supervision time moves 1 ms per wait (as the fault matrix's): a two-process lockstep
        # run's wall clock made these tests flaky on a loaded machine, where a 20 ms stall
        # of this process between SYNC and gather read as a lost TPDO (feedback timeout).
        clocks = SteppedClocks(round(cfg.controller.period_s * 1e9), step_ns=1_000_000)
        p = in_process_pair(cfg, f"safety-host-{len(pairs)}", clocks=clocks, wrap_bus=wrap)
        pairs.append(p)
        return p.node, p.emu, wrapped[0]

    yield make
    for p in pairs:
        p.shutdown()


def test_a_send_that_fails_once_is_retried_and_the_run_is_unchanged(pair) -> None:  # type: ignore[no-untyped-def]
    """In the loop every frame's first attempt fails with ENOBUFS: all go out on the retry,
    the run is the sim's bit for bit, and the retries are counted."""
    cfg = config(**{"scenario.duration_s": 0.5})
    calls = {"n": 0}
    state: dict[str, ControllerNode] = {}

    def first_fails(msg: can.Message) -> BaseException | None:
        if state["node"].run_time_ns() is None:  # outside the loop
            return None
        calls["n"] += 1  # odd calls are first attempts (the retry is the next call)
        if calls["n"] % 2:
            return can.CanOperationError("No buffer space available", error_code=errno.ENOBUFS)
        return None

    node, emu, _ = pair(cfg, fail_send=first_fails)
    state["node"] = node
    res = node.execute()
    assert res.exit_reason == "completed"
    # a SYNC and an RPDO per cycle, but cycle 0 uses bring-up's SYNC (heartbeats come on top)
    assert res.bus.send_errors == 0 and res.bus.send_retries >= 2 * 500 - 1
    assert res.tally.digest == simulate(cfg).digest
    assert emu.drive.state is DriveState.SWITCH_ON_DISABLED


@pytest.mark.parametrize(
    "exc",
    [can.CanOperationError("bus off"), OSError(errno.ENETDOWN, "Network is down"),
     RuntimeError("decoder bug"), ValueError("bad frame")],
    ids=["CanOperationError", "OSError", "RuntimeError", "ValueError"],
)
def test_any_exception_in_the_receive_path_latches_bus_error(pair, exc: Exception) -> None:  # type: ignore[no-untyped-def]
    cfg = config(**{"scenario.duration_s": 1.0, "can.feedback_timeout_s": 0.02})
    state = {"node": None}

    def recv_fails() -> BaseException | None:
        node = state["node"]
        t = None if node is None else node.run_time_ns()  # type: ignore[attr-defined]
        if t is not None and t >= 300_000_000:
            return exc
        return None

    node, emu, _ = pair(cfg, fail_recv=recv_fails)
    state["node"] = node
    records = keep_records(node)
    res = node.execute()  # does not raise
    assert res.exit_reason == "fault"
    assert res.fault is not None and res.fault.reason is TripReason.BUS_ERROR
    assert type(exc).__name__ in res.fault.detail
    tripped = next(r.cycle for r in records if r.safe.quick_stop)
    assert tripped == 300
    assert all(r.safe.current_permille == 0.0 for r in records[tripped:])
    assert emu.drive.state is not DriveState.OPERATION_ENABLED  # quick stop, then disabled


def test_an_exception_while_handling_a_received_frame_latches_too(pair) -> None:  # type: ignore[no-untyped-def]
    cfg = config(**{"scenario.duration_s": 0.6})
    node, _, _ = pair(cfg)
    real = node.encoder.receive
    calls = {"n": 0}

    def explode(msg: can.Message, t_ns: int) -> None:
        calls["n"] += 1
        t = node.run_time_ns()
        if t is not None and t >= 200_000_000:
            raise KeyError("handler bug")
        real(msg, t_ns)

    node.encoder.receive = explode  # type: ignore[method-assign]
    res = node.execute()
    assert res.fault is not None and res.fault.reason is TripReason.BUS_ERROR
    assert "KeyError" in res.fault.detail


def test_outside_the_loop_a_receive_failure_is_a_bus_error(pair) -> None:  # type: ignore[no-untyped-def]
    """Bring-up has nothing to latch: it raises BusError (exit 3), as before."""
    cfg = config(**{"scenario.duration_s": 0.2})
    node, _, _ = pair(cfg, fail_recv=lambda: can.CanOperationError("bus off"))
    with pytest.raises(BusError, match="receive failed"):
        node.bring_up()
