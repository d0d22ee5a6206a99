"""Before the drive is enabled: the run's plan, what ``run`` reads to show it, and the dry run.

- ``survey``: read only. NMT pre-operational, then identity (0x1000/0x1008/0x1018), the
  drive's statusword 0x6041 and position 0x6064 and the encoder's position 0x6004 over SDO.
  ``run`` shows it on a hardware interface before it asks to enable the drive.
- ``dry_run``: the SDO configuration of a run (``ControllerNode.configure``), every written
  object read back, the statusword over SDO, then the PDOs started for a few SYNCs to read
  state and positions as the run would, and the run's bring-down. The only controlword it
  ever sends is 0x00 (disable voltage): the drive ends in SWITCH ON DISABLED (unless it is
  in FAULT, which only a run resets).
- ``run_plan``: nodes, identities, limits, trajectory and duration as one JSON-ready dict.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from drivers.cia301.bringup import (
    DeviceIdentity,
    SdoAccess,
    SdoStep,
    SdoWrite,
    read_identity,
    read_optional,
    send_nmt,
    steps_in_dictionary,
)
from drivers.cia301.nmt import NmtCommand
from drivers.cia402 import DriveState, Obj, drive_configuration, state_of
from drivers.cia402 import load_od as drive_od
from drivers.cia402.objects import PROFILE as DRIVE_PROFILE
from drivers.cia406 import load_od as encoder_od
from drivers.cia406.bringup import encoder_configuration
from drivers.cia406.objects import PROFILE as ENCODER_PROFILE
from drivers.cia406.objects import Obj as EncObj
from sea_hil.config import Config
from sea_hil.errors import DeviceError
from sea_hil.runtime.bus import BusSpec
from sea_hil.runtime.controller import ControllerNode, device_setups
from sea_hil.runtime.hardware import BusKind

FEEDBACK_SYNCS = 20  # dry run: at most this many SYNCs to get both devices' TPDOs


@dataclass(frozen=True)
class Reading:
    """What the devices said before enabling: identities, drive state, positions (deg)."""

    drive: DeviceIdentity
    encoder: DeviceIdentity
    statusword: int  # 0x6041
    motor_deg: float  # θ from 0x6064
    link_deg: float  # q from 0x6004

    @property
    def state(self) -> DriveState:
        return state_of(self.statusword)


@dataclass
class DryRun:
    """``run --dry-run``: the reading, each configured object read back, the final state."""

    reading: Reading
    read_back: list[dict[str, Any]] = field(default_factory=list)
    state_after: DriveState = DriveState.UNKNOWN
    pdo_samples: int = 0  # TPDO1 frames of the drive seen while the PDOs ran


def _deg(increments: int, per_rev: int) -> float:
    return increments * 360.0 / per_rev


def _sdo(node: ControllerNode) -> tuple[SdoAccess, SdoAccess]:
    c = node.cfg.can
    return (node.link.sdo(c.drive_node, drive_od(c.drive_node), c.sdo_timeout_s),
            node.link.sdo(c.encoder_node, encoder_od(c.encoder_node), c.sdo_timeout_s))  # fmt: skip


def _read(node: ControllerNode, drive: DeviceIdentity, encoder: DeviceIdentity) -> Reading:
    d, e = _sdo(node)
    enc = node.cfg.encoders
    return Reading(
        drive, encoder, _int(d.read(Obj.STATUSWORD, 0)),
        _deg(_int(d.read(Obj.POSITION_ACTUAL, 0)), enc.motor_increments_per_rev),
        _deg(_int(e.read(EncObj.POSITION, 0)), enc.link_increments_per_rev),
    )  # fmt: skip


def _int(value: object) -> int:
    if not isinstance(value, int):
        raise DeviceError(f"expected an integer over SDO, got {value!r}")
    return value


def survey(node: ControllerNode) -> Reading:
    """Read only (see module doc); raises DeviceError, FeedbackTimeout, BusError."""
    c = node.cfg.can
    for n in (c.drive_node, c.encoder_node):
        send_nmt(node.bus, NmtCommand.ENTER_PRE_OPERATIONAL, n)
    node.clocks.idle()
    node.link.drain()
    d, e = _sdo(node)
    return _read(node, read_identity(d, DRIVE_PROFILE), read_identity(e, ENCODER_PROFILE))


def read_back(sdo: SdoAccess, steps: tuple[SdoStep, ...]) -> list[dict[str, Any]]:
    """Read every object ``steps`` wrote (its last value; an optional one the node lacks is
    left out) and compare; raises DeviceError on the first that differs."""
    final: dict[tuple[int, int], SdoWrite] = {}
    for step in steps:
        if isinstance(step, SdoWrite):
            final[(step.index, step.subindex)] = step
    out = []
    for (index, sub), step in final.items():
        value = read_optional(sdo, index, sub) if step.optional else sdo.read(index, sub)
        if value is None:
            continue  # an optional object the node lacks (bring-up skipped it too)
        where = f"0x{index:04X}:{sub:02X}"
        if value != step.value:
            raise DeviceError(f"node {sdo.node_id}: {where} reads back {value!r}, "
                              f"wrote {step.value!r} ({step.note})")  # fmt: skip
        out.append({"node": sdo.node_id, "object": where, "value": value, "note": step.note})
    return out


def dry_run(node: ControllerNode) -> DryRun:
    """Configure, read back, read, run the PDOs with controlword 0x00, bring down (see
    module doc). Raises DeviceError, FeedbackTimeout, BusError."""
    node.configure()
    d, e = _sdo(node)
    drive_setup, encoder_setup = device_setups(node.cfg)
    drive_steps = drive_configuration(drive_setup, node.drive.pdos)
    encoder_steps = encoder_configuration(encoder_setup, node.encoder.pdos)
    checked = read_back(d, steps_in_dictionary(drive_steps, node.drive_od))
    checked += read_back(e, steps_in_dictionary(encoder_steps, node.encoder_od))
    ids = node.result.identities
    result = DryRun(_read(node, ids["drive"], ids["encoder"]), checked)
    try:
        node.start()
        _sample_pdos(node)
    finally:
        node.bring_down()  # controlword 0x00 until SWITCH ON DISABLED, NMT stop
    fb, enc = node.drive.feedback, node.encoder.feedback
    result.state_after = node.drive.state
    result.pdo_samples = fb.samples
    if fb.samples and enc.samples:  # positions: the PDOs' are the freshest
        r = result.reading  # the statusword stays the one found, before the PDOs ran
        result.reading = Reading(r.drive, r.encoder, r.statusword, math.degrees(fb.position_rad),
                                 math.degrees(enc.position_rad))  # fmt: skip
    return result


def _sample_pdos(node: ControllerNode) -> None:
    """SYNCs (no RPDO) until both devices' TPDOs are in, at most FEEDBACK_SYNCS."""
    clocks, link = node.clocks, node.link
    wait = node.period_ns if clocks.realtime else int(node.cfg.can.feedback_timeout_s * 1e9)
    for _ in range(FEEDBACK_SYNCS):
        t = link.exchange(wait)
        if node.drive.feedback.samples and node.encoder.feedback.samples:
            return
        clocks.pace(t)


def _identity(node: int, ident: DeviceIdentity | None) -> dict[str, Any]:
    out: dict[str, Any] = {"node": node}
    if ident is not None:
        raw = asdict(ident)
        for key in ("device_type", "vendor_id", "product_code", "revision", "serial"):
            if raw[key] is not None:
                raw[key] = f"0x{raw[key]:08X}"
        out.update(raw)
    return out


def run_plan(
    cfg: Config, spec: BusSpec, kind: BusKind, reading: Reading | None = None
) -> dict[str, Any]:
    """What a run of ``cfg`` on ``spec`` will do, JSON-ready (angles in degrees, absolute
    link angles; currents in ‰ of rated)."""
    c, s, sc = cfg.can, cfg.safety, cfg.scenario
    drive, encoder = _identity(c.drive_node, None), _identity(c.encoder_node, None)
    if reading is not None:
        drive = {**_identity(c.drive_node, reading.drive), "state": reading.state.value,
                 "statusword": f"0x{reading.statusword:04X}", "position_deg": reading.motor_deg}
        encoder = {**_identity(c.encoder_node, reading.encoder),
                   "position_deg": reading.link_deg}  # fmt: skip
    return {
        "bus": str(spec),
        "bus_kind": kind.kind,
        "hardware": kind.hardware,
        "nodes": {"drive": drive, "encoder": encoder, "controller_heartbeat": c.controller_node},
        "controller": {"kind": cfg.controller.kind, "period_s": cfg.controller.period_s},
        "limits": {
            "current_limit_permille": s.current_limit_permille,  # also written to 0x6073
            "link_min_deg": s.link_min_deg,
            "link_max_deg": s.link_max_deg,
            "max_deflection_deg": s.max_deflection_deg,
            "max_link_speed_dps": s.max_link_speed_dps,
            "heartbeat_timeout_ms": c.heartbeat_timeout_ms,  # 0x1016: the drive watches us
        },
        "trajectory": {
            "kind": sc.trajectory, "start_deg": sc.start_deg, "target_deg": sc.target_deg,
            "step_time_s": sc.step_time_s, "ramp_speed_dps": sc.ramp_speed_dps,
            "sine_frequency_hz": sc.sine_frequency_hz, "file": sc.file,
        },
        "duration_s": sc.duration_s,
    }
