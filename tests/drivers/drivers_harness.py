"""Test doubles for the driver tests: trivial plants, a lockstep loop, a threaded pump."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import can

from drivers.cia301.bus_io import drain, send_all
from drivers.cia301.device_node import DeviceNode
from drivers.cia301.heartbeat import HeartbeatProducer
from drivers.cia301.host_node import HostNode
from drivers.cia301.sync import make_sync
from drivers.cia402.host import DriveHost, DriveStep

MS = 1_000_000
CONTROLLER_NODE = 0x7F


@dataclass
class FakeDrivePlant:
    """Echo plant: the measured current is the last torque command (1 ‰ = 1 ‰)."""

    theta_rad: float = 0.0
    omega_rad_s: float = 0.0
    torque_permille: float = 0.0
    commands: list[float] = field(default_factory=list)

    def motor_position_rad(self) -> float:
        return self.theta_rad

    def motor_velocity_rad_s(self) -> float:
        return self.omega_rad_s

    def current_permille(self) -> float:
        return self.torque_permille

    def set_target_torque_permille(self, permille: float) -> None:
        self.torque_permille = permille
        self.commands.append(permille)


@dataclass
class FakeEncoderPlant:
    q_rad: float = 0.0
    q_dot_rad_s: float = 0.0

    def link_position_rad(self) -> float:
        return self.q_rad

    def link_velocity_rad_s(self) -> float:
        return self.q_dot_rad_s


def respond(devices: Sequence[DeviceNode], msg: can.Message, t_ns: int) -> list[can.Message]:
    """Every device's answer to one frame."""
    out: list[can.Message] = []
    for device in devices:
        out += device.receive(msg, t_ns)
    return out


class Lockstep:
    """Controller (host bus) and emulated devices (device bus), time ``t_ns`` = k · period."""

    def __init__(
        self,
        host_bus: can.BusABC,
        device_bus: can.BusABC,
        devices: Sequence[DeviceNode],
        hosts: Sequence[HostNode],
        period_ns: int = MS,
    ) -> None:
        self.host_bus = host_bus
        self.device_bus = device_bus
        self.devices = devices
        self.hosts = hosts
        self.period_ns = period_ns
        self.t_ns = 0
        self.heartbeat = HeartbeatProducer(CONTROLLER_NODE, 10 * MS)
        self.controller_alive = True
        self.last_beat_ns: int | None = None  # when the controller last sent its heartbeat

    def clock_ns(self) -> int:
        return self.t_ns

    def boot(self) -> None:
        for device in self.devices:
            send_all(self.device_bus, device.boot(self.t_ns))
        self.collect()

    def serve(self) -> None:
        """Deliver queued frames to the devices, tick them, send what they answer."""
        drain(
            self.device_bus,
            lambda m: send_all(self.device_bus, respond(self.devices, m, self.t_ns)),
        )
        for device in self.devices:
            send_all(self.device_bus, device.tick(self.t_ns))

    def idle(self) -> None:
        """Bring-up hook: 100 µs pass, devices are served."""
        self.t_ns += 100_000
        self.serve()

    def collect(self) -> None:
        def handle(msg: can.Message) -> None:
            for host in self.hosts:
                host.receive(msg, self.t_ns)

        drain(self.host_bus, handle)

    def send(self, frames: Iterable[can.Message]) -> None:
        send_all(self.host_bus, frames)

    def cycle(
        self, drive: DriveHost | None = None, torque_permille: float = 0.0
    ) -> DriveStep | None:
        """One controller cycle: heartbeat, SYNC, devices answer, decode, step, RPDO."""
        self.t_ns += self.period_ns
        if self.controller_alive:
            beat = self.heartbeat.poll(self.t_ns)
            if beat is not None:
                self.send((beat,))
                self.last_beat_ns = self.t_ns
        self.send((make_sync(),))
        self.serve()
        self.collect()
        step = None
        if drive is not None:
            step = drive.step(self.t_ns)
            self.send((drive.make_rpdo(torque_permille),))
        for host in self.hosts:
            host.check_heartbeat(self.t_ns)
        self.serve()
        self.collect()
        return step

    def run_until(
        self,
        done: Callable[[], bool],
        drive: DriveHost | None = None,
        limit: int = 1000,
        torque_permille: float = 0.0,
    ) -> int:
        """Cycle until ``done()``; returns the number of cycles (fails after ``limit``)."""
        for k in range(1, limit + 1):
            self.cycle(drive, torque_permille)
            if done():
                return k
        raise AssertionError(f"condition not reached in {limit} cycles")


class ThreadedPump:
    """Serves emulated devices from a thread in real time (for canopen's blocking master)."""

    def __init__(self, bus: can.BusABC, devices: Sequence[DeviceNode]) -> None:
        self.bus = bus
        self.devices = devices
        self.lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="device-pump", daemon=True)

    def __enter__(self) -> ThreadedPump:
        with self.lock:
            for device in self.devices:
                send_all(self.bus, device.boot(time.monotonic_ns()))
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)

    def call(self, action: Callable[[int], list[can.Message]]) -> None:
        """Run ``action(t_ns)`` on the devices under the pump's lock and send its frames."""
        with self.lock:
            send_all(self.bus, action(time.monotonic_ns()))

    def _run(self) -> None:
        while not self._stop.is_set():
            msg = self.bus.recv(timeout=0.001)
            with self.lock:
                now = time.monotonic_ns()
                frames = respond(self.devices, msg, now) if msg is not None else []
                for device in self.devices:
                    frames += device.tick(now)
                send_all(self.bus, frames)


def written(request: str) -> list[tuple[str, str]]:
    """An expedited SDO write (request hex), its confirmation and its read-back exchange.

    Bring-up reads back every object it writes: the upload answers with the same bytes.
    """
    data = bytes.fromhex(request)
    mux = data[1:4].hex(" ")
    upload = {0x2F: 0x4F, 0x2B: 0x4B, 0x23: 0x43}[data[0]]
    return [
        (request, f"60 {mux} 00 00 00 00"),
        (f"40 {mux} 00 00 00 00", f"{upload:02x} {mux} {data[4:8].hex(' ')}"),
    ]
