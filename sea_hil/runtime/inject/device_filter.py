"""Device-side injection: a frame filter and SYNC hook for the plant emulator.

The emulator calls :meth:`DeviceInjector.on_sync` after each SYNC and passes every batch of
frames it sends through :meth:`DeviceInjector.filter`. Time is the plant's (``plant.t_ns``:
k·T at SYNC k in lockstep); nothing acts before the drive is enabled for the first time
(bring-up is never disturbed).
"""

from __future__ import annotations

import random
from collections.abc import Iterable
from dataclasses import dataclass

import can

from drivers.cia301.cob_id import FunctionCode, cob_id
from sea_hil.config import Config
from sea_hil.injection import Injection, Side
from sea_hil.runtime.emulator import PlantEmulator


@dataclass
class DeviceInjectionStats:
    """What was injected so far (frame counts)."""

    dropped: int = 0
    delayed: int = 0
    frozen: int = 0
    noisy: int = 0
    heartbeats_suppressed: int = 0
    emcy_sent: int = 0


class DeviceInjector:
    """The device side of a plan: filters the emulator's frames and fires its EMCY events."""

    def __init__(
        self, items: Iterable[Injection], seed: int, drive_node: int, encoder_node: int
    ) -> None:
        self.items = tuple(items)
        self.rng = random.Random(seed)
        self.stats = DeviceInjectionStats()
        # the predefined connection set (ARCHITECTURE.md, "CAN object map"): TPDO1 of both
        # devices, TPDO2 of the drive
        self._drive_tpdo1 = cob_id(FunctionCode.TPDO1, drive_node)
        self._encoder_tpdo1 = cob_id(FunctionCode.TPDO1, encoder_node)
        self._tpdos = {
            self._drive_tpdo1,
            cob_id(FunctionCode.TPDO2, drive_node),
            self._encoder_tpdo1,
        }
        self._heartbeat = {
            "drive": cob_id(FunctionCode.HEARTBEAT, drive_node),
            "encoder": cob_id(FunctionCode.HEARTBEAT, encoder_node),
        }
        self._held: list[tuple[int, can.Message]] = []  # (release at SYNC count, frame)
        self._frozen: dict[str, bytes] = {}
        self._last: dict[str, bytes] = {}
        self._fired: set[int] = set()
        self._syncs = 0
        self._t_ns = 0
        self._started = False

    def on_sync(self, node: PlantEmulator) -> None:
        """After each SYNC: follow the plant's time, fire the EMCY events now due."""
        self._syncs += 1
        if not node.running:
            return
        self._started = True
        self._t_ns = node.plant.t_ns
        for i, f in enumerate(self.items):
            if f.name == "emcy" and i not in self._fired and f.active(self._t_ns):
                self._fired.add(i)
                self.stats.emcy_sent += 1
                node.inject_fault(int(f.number))

    def _active(self, name: str) -> list[Injection]:
        return [f for f in self.items if f.name == name and f.active(self._t_ns)]

    def filter(self, frames: list[can.Message]) -> list[can.Message]:
        """The frames the emulator really puts on the bus this time."""
        out: list[can.Message] = []
        if self._held:
            delaying = bool(self._started and self._active("delay"))
            due = [m for when, m in self._held if when <= self._syncs or not delaying]
            self._held = [(w, m) for w, m in self._held if w > self._syncs and delaying]
            out.extend(due)
        for msg in frames:
            cob = msg.arbitration_id
            if cob in self._heartbeat.values() and self._started:
                node = "drive" if cob == self._heartbeat["drive"] else "encoder"
                if any(f.value == node for f in self._active("hbstop")):
                    self.stats.heartbeats_suppressed += 1
                    continue
            if cob not in self._tpdos or not self._started:
                out.append(msg)
                continue
            msg = self._sensor(msg)
            if self._drop():
                self.stats.dropped += 1
                continue
            delay = self._active("delay")
            if delay:
                self.stats.delayed += 1
                self._held.append((self._syncs + int(delay[-1].number), msg))
                continue
            out.append(msg)
        return out

    def _drop(self) -> bool:
        for f in self._active("drop"):
            p = f.number
            if p >= 1.0 or self.rng.random() < p:
                return True
        return False

    def _sensor(self, msg: can.Message) -> can.Message:
        """``msg`` with the link or motor position frozen or noisy, as the plan says now."""
        cob = msg.arbitration_id
        data = bytes(msg.data)
        if cob == self._encoder_tpdo1:
            key, span = "link", slice(0, 8)  # position and speed
        elif cob == self._drive_tpdo1:
            key, span = "motor", slice(4, 8)  # position actual only
        else:
            return msg
        freezing = any(f.value == key for f in self._active("freeze"))
        if freezing:
            frozen = self._frozen.setdefault(key, self._last.get(key, data[span]))
            data = data[: span.start] + frozen + data[span.stop :]
            self.stats.frozen += 1
        else:
            self._frozen.pop(key, None)
            self._last[key] = data[span]
        if key == "link" and not freezing:
            data = self._noise(data)
        if data == bytes(msg.data):
            return msg
        return can.Message(
            arbitration_id=cob,
            is_extended_id=msg.is_extended_id,
            data=data,
            timestamp=msg.timestamp,
        )

    def _noise(self, data: bytes) -> bytes:
        """The link encoder's TPDO1 with Gaussian noise (increments) on its position."""
        for f in self._active("noise"):
            sigma = f.number
            if sigma > 0:
                pos = int.from_bytes(data[0:4], "little", signed=True)
                pos += round(self.rng.gauss(0.0, sigma))
                pos = (pos + 2**31) % 2**32 - 2**31
                data = pos.to_bytes(4, "little", signed=True) + data[4:]
                self.stats.noisy += 1
        return data


def device_injector(cfg: Config) -> DeviceInjector | None:
    """The device side of ``cfg.faults`` for an emulator on ``cfg.can``; None when it has none."""
    plan = cfg.faults.plan
    items = plan.of(Side.DEVICE)
    if not items:
        return None
    seed = plan.seed_for(Side.DEVICE, cfg.faults.seed)
    return DeviceInjector(items, seed, cfg.can.drive_node, cfg.can.encoder_node)
