"""In-process controller + emulator pairs on a virtual bus (lockstep, one thread)."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import can
import pytest

from sea_hil.config import Config
from sea_hil.runtime.controller import ControllerNode, RunOptions
from sea_hil.runtime.emulator import EmulatorNode

_names = itertools.count()


@dataclass
class Pair:
    node: ControllerNode
    emu: EmulatorNode
    ctrl_bus: can.BusABC
    emu_bus: can.BusABC


@pytest.fixture
def make_pair() -> Iterator[Callable[..., Pair]]:
    buses: list[can.BusABC] = []

    def make(
        cfg: Config,
        on_idle: Callable[[EmulatorNode], object] | None = None,
        wall_ns: Callable[[], int] | None = None,
        **options: Any,
    ) -> Pair:
        channel = f"rt-test-{next(_names)}"
        ctrl = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
        emu_bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
        buses.extend((ctrl, emu_bus))
        nodes: list[ControllerNode] = []
        virtual = wall_ns is None  # default: the shared SYNC-count clock of in-process runs
        emu = EmulatorNode(
            cfg, emu_bus, lockstep=True,
            wall_ns=wall_ns or (lambda: nodes[0].wall_ns() if nodes else 0),
        )
        emu.boot()
        idle = (lambda: on_idle(emu)) if on_idle else emu.pump
        node = ControllerNode(
            cfg, ctrl, RunOptions(lockstep=True, on_idle=idle, virtual_time=virtual, **options)
        )
        nodes.append(node)
        return Pair(node, emu, ctrl, emu_bus)

    yield make
    for b in buses:
        b.shutdown()
