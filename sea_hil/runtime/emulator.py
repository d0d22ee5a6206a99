"""The plant emulator node: the SEA model behind an emulated CiA 402 drive and CiA 406 encoder.

Mirror image of the controller's cycle: SYNC ─► (integrate the plant) ─► devices apply the
RPDO latched since the last SYNC and sample the plant ─► TPDOs. Device supervision
(heartbeats, consumer timeouts) always runs on the wall clock, like real devices; the plant
runs on SYNCs (lockstep: exactly one period per SYNC, so a run is deterministic whatever the
machine's speed) or on the wall clock (real time: integrated up to now at each SYNC and tick).
Fault injection, when the session hands one in, is a :class:`DeviceFilter` (what goes on the
bus, a call at each SYNC); this module knows no fault.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import can

from drivers.cia301.bus_io import send_all
from drivers.cia301.cob_id import FunctionCode
from drivers.cia301.sync import is_sync_payload
from drivers.cia402 import EmulatedDrive
from drivers.cia406 import EmulatedEncoder
from sea_hil import build
from sea_hil.config import Config
from sea_hil.runtime.plant import EmulatedSea

SYNC_ID = int(FunctionCode.SYNC)  # 0x080


class DeviceFilter(Protocol):
    """Device-side fault injection (``sea_hil.runtime.inject.device_filter``)."""

    def on_sync(self, node: PlantEmulator) -> None:
        """Called after every SYNC, before the ``on_sync`` hook."""

    def filter(self, frames: list[can.Message]) -> list[can.Message]:
        """The frames that really go on the bus, of ``frames`` about to be sent."""
        ...


@dataclass
class EmulatorStats:
    frames_rx: int = 0
    frames_tx: int = 0
    syncs: int = 0
    send_errors: int = 0


class PlantEmulator:
    """Owns the plant and both devices; the caller owns the bus loop (or calls ``serve``)."""

    def __init__(
        self,
        cfg: Config,
        bus: can.BusABC,
        *,
        lockstep: bool,
        wall_ns: Callable[[], int] = time.monotonic_ns,
        device_filter: DeviceFilter | None = None,
    ) -> None:
        self.cfg = cfg
        self.bus = bus
        self.lockstep = lockstep
        self.wall_ns = wall_ns
        self.period_ns = round(cfg.controller.period_s * 1e9)
        timed = lockstep and not build.make_schedule(cfg).nominal  # timing faults
        self.plant = EmulatedSea(build.make_model(cfg),
                                 functools.partial(build.make_schedule, cfg) if timed else None)
        self.drive = EmulatedDrive(
            self.plant,
            cfg.can.drive_node,
            increments_per_rev=cfg.encoders.motor_increments_per_rev,
            rated_torque_mnm=round(cfg.plant.torque_constant_nm_per_permille * 1e6),  # 0x6076
        )
        self.encoder = EmulatedEncoder(
            self.plant,
            cfg.can.encoder_node,
            increments_per_rev=cfg.encoders.link_increments_per_rev,
            mounted_inverted=cfg.can.encoder_invert_direction,  # bring-up's 0x6000 undoes it
        )
        self.devices = (self.drive, self.encoder)
        self.stats = EmulatorStats()
        self.running = False  # the plant integrates (brake released)
        self._t0_ns = 0
        self._epoch_offset_ns = time.time_ns() - time.monotonic_ns()  # epoch − monotonic
        self.on_sync: Callable[[PlantEmulator], None] | None = None  # hook, after every SYNC
        self.device_filter = device_filter  # what really goes on the bus (fault injection)

    # --- life cycle ---------------------------------------------------------------------------
    def boot(self) -> None:
        """Power both devices on: boot-up messages, NMT pre-operational."""
        t = self.wall_ns()
        self._send([f for d in self.devices for f in d.boot(t)])

    def handle(self, msg: can.Message) -> None:
        """Process one received frame (never raises on bad frames)."""
        self.stats.frames_rx += 1
        t = self.wall_ns()
        is_sync = (
            msg.arbitration_id == SYNC_ID
            and not msg.is_extended_id
            and not msg.is_remote_frame
            and is_sync_payload(msg.data)
        )
        if is_sync:
            t_sample = t if self.lockstep else self._arrival_ns(msg, t)
            self._before_sync(t_sample)
        out = [f for d in self.devices for f in d.receive(msg, t)]
        if is_sync:
            self._after_sync(t_sample)
        self._send(out)

    def tick(self) -> None:
        """Let time pass: heartbeats, consumer timeouts, real-time plant integration."""
        t = self.wall_ns()
        if self.running and not self.lockstep:
            self._catch_up(t)
        self._send([f for d in self.devices for f in d.tick(t)])

    def pump(self, limit: int = 1000) -> int:
        """Handle every frame already received, without waiting; then tick. Returns the count."""
        n = 0
        while n < limit:
            msg = self.bus.recv(timeout=0)
            if msg is None:
                break
            self.handle(msg)
            n += 1
        self.tick()
        return n

    def serve(self, should_stop: Callable[[], bool], poll_s: float = 0.0005) -> None:
        """Run until ``should_stop()``: receive with a short timeout, handle, tick."""
        while not should_stop():
            msg = self.bus.recv(timeout=poll_s)
            if msg is not None:
                self.handle(msg)
                # drain what else is queued before ticking
                while (more := self.bus.recv(timeout=0)) is not None:
                    self.handle(more)
            self.tick()

    # --- plant timing --------------------------------------------------------------------------
    def _arrival_ns(self, msg: can.Message, now_ns: int) -> int:
        """When the frame reached this host, on the wall clock.

        SocketCAN and udp_multicast stamp frames in the kernel; that instant, not the moment
        this process got round to the frame, is when a drive samples at SYNC. A stamp that is
        missing or off by more than 50 ms (another clock) falls back to ``now_ns``.
        """
        if self.wall_ns is not time.monotonic_ns or not msg.timestamp:
            return now_ns
        t = round(msg.timestamp * 1e9) - self._epoch_offset_ns
        return t if abs(t - now_ns) < 50_000_000 else now_ns

    def _before_sync(self, t: int) -> None:
        self.stats.syncs += 1
        if not self.drive.powering:
            # brake engaged; the current drops once the drive has been powering the motor
            self.plant.set_target_torque_permille(0.0)
            self.plant.hold(unpowered=self.running)
            self.running = False
            return
        if self.running:
            if self.lockstep:
                self.plant.advance(1)
            else:
                self._catch_up(t)

    def _after_sync(self, t: int) -> None:
        if not self.running and self.drive.powering:
            self.running = True  # brake released: this SYNC's sample is the plant's t = 0
            self._t0_ns = t
            self.plant.steps = 0
            self.plant.t_ns = 0
        if self.device_filter is not None:
            self.device_filter.on_sync(self)
        if self.on_sync is not None:
            self.on_sync(self)

    def _catch_up(self, t: int) -> None:
        self.plant.advance_to(t - self._t0_ns)

    def inject_fault(self, error_code: int) -> None:
        """The drive detects a fault: EMCY ``error_code``, FAULT REACTION ACTIVE, FAULT."""
        self._send(self.drive.inject_fault(error_code, self.wall_ns()))

    def _send(self, frames: list[can.Message]) -> None:
        if self.device_filter is not None:
            frames = self.device_filter.filter(frames)
        if not frames:
            return
        try:
            self.stats.frames_tx += send_all(self.bus, frames)
        except Exception:  # a full queue must not kill the emulator; it is counted
            self.stats.send_errors += 1
