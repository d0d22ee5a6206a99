"""Driver-test fixtures: virtual buses on unique channels, and a check that none leaks.

The suite-wide ``no_leaked_threads`` fixture (tests/conftest.py) already fails a test that
leaks a thread (a canopen notifier, a pump thread, a periodic heartbeat task).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator

import can
import pytest
from can.interfaces import virtual

_channel_ids = itertools.count()
BusFactory = Callable[[str], can.BusABC]


@pytest.fixture(autouse=True)
def no_leaked_buses() -> Iterator[None]:
    """Fail a test that leaves a virtual bus open."""
    before = set(virtual.channels)
    yield
    leaked = set(virtual.channels) - before
    for channel in leaked:  # close them so one leak does not cascade into other tests
        virtual.channels.pop(channel, None)
    assert not leaked, f"test left virtual buses open on channels {sorted(map(str, leaked))}"


@pytest.fixture
def channel() -> str:
    """A virtual channel name no other test uses."""
    return f"sea-hil-drivers-{next(_channel_ids)}"


@pytest.fixture
def open_bus(channel: str) -> Iterator[BusFactory]:
    """Open virtual buses on this test's channel; all are shut down after the test."""
    buses: list[can.BusABC] = []

    def factory(name: str) -> can.BusABC:
        bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
        buses.append(bus)
        return bus

    yield factory
    for bus in buses:
        bus.shutdown()
