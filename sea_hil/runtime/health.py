"""What the controller knows about its devices and link each cycle → ``Health`` for the guard.

Drive state and faults, heartbeats of both devices (on the supervision clock), the receive
path and sends that keep failing (from the link), fresh feedback and the last overrun.
"""

from __future__ import annotations

from drivers.cia301.heartbeat import HeartbeatState
from drivers.cia402 import DriveHost, DriveState
from drivers.cia406 import EncoderHost
from sea_hil.runtime.link import Link
from sea_hil.safety.guard import Health


class HealthCheck:
    """Builds each cycle's Health; after a trip the drive leaving OPERATION ENABLED (it is
    quick-stopping on our request) is no longer a fault of its own."""

    def __init__(
        self, drive: DriveHost, encoder: EncoderHost, link: Link, stale_cycles: int
    ) -> None:
        self.drive = drive
        self.encoder = encoder
        self.link = link
        self.stale_cycles = stale_cycles  # sends failing this many cycles in a row: bus error
        self.tripped = False

    def drive_fault(self) -> str | None:
        drive = self.drive
        if drive.state in (DriveState.FAULT, DriveState.FAULT_REACTION_ACTIVE):
            fault = drive.last_fault
            return fault.name if fault else f"drive in {drive.state.value}"
        if not self.tripped and drive.state is not DriveState.OPERATION_ENABLED:
            return f"drive left OPERATION ENABLED ({drive.state.value})"
        return None

    def bus_error(self) -> str | None:
        link = self.link
        if link.rx_error is not None:
            return link.rx_error
        failing = link.failing_for()
        if failing >= self.stale_cycles:
            return (f"sends failing for {failing} cycles in a row "
                    f"({link.send_error or link.last_send_error})")  # fmt: skip
        return None

    def __call__(self, t_ns: int, fresh: bool, overrun: bool) -> Health:
        """Health at supervision time ``t_ns`` (heartbeats are checked against it)."""
        drive_hb = self.drive.check_heartbeat(t_ns)
        enc_hb = self.encoder.check_heartbeat(t_ns)
        return Health(
            fresh=fresh,
            overrun=overrun,
            drive_fault=self.drive_fault(),
            drive_heartbeat_lost=drive_hb is HeartbeatState.TIMED_OUT,
            encoder_heartbeat_lost=enc_hb is HeartbeatState.TIMED_OUT,
            bus_error=self.bus_error(),
            # an injected stall: the controller sent no SYNC itself, so no sample is owed
            sample_owed=self.link.clocks.transmits(),
        )
