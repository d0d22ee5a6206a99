"""Operator tools on a live bus: ``status`` (who is there, in what state) and ``estop``.

Both work beside a running controller: they only listen, or use SDO and NMT.
"""

from __future__ import annotations

import math
import time
from typing import Any

import can

from drivers.cia301.bringup import send_nmt
from drivers.cia301.bus_sdo import BusSdoClient
from drivers.cia301.emcy import EMCY_SIZE
from drivers.cia301.error_codes import error_name
from drivers.cia301.nmt import NmtCommand, NmtState, decode_heartbeat
from drivers.cia402 import Controlword, state_of
from drivers.cia402 import Obj as DriveObj
from drivers.cia402 import load_od as drive_od
from drivers.cia406 import Obj as EncoderObj
from drivers.cia406 import load_od as encoder_od
from drivers.errors import CanOpenError
from drivers.scale import PositionScale
from sea_hil.config import Config
from sea_hil.errors import DeviceError, driver_errors

HEARTBEAT_BASE, EMCY_BASE = 0x700, 0x080


def listen(bus: can.BusABC, seconds: float) -> tuple[dict[int, str], list[dict[str, Any]]]:
    """Heartbeats (node → NMT state name) and EMCYs heard within ``seconds``."""
    nodes: dict[int, str] = {}
    emcys: list[dict[str, Any]] = []
    end = time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0:
        msg = bus.recv(timeout=min(left, 0.05))
        if msg is None or msg.is_extended_id or msg.is_error_frame:
            continue
        cid = msg.arbitration_id
        if HEARTBEAT_BASE < cid <= HEARTBEAT_BASE + 127:
            state = decode_heartbeat(msg.data)
            if state is not None:
                nodes[cid - HEARTBEAT_BASE] = state.name
        elif EMCY_BASE < cid <= EMCY_BASE + 127 and len(msg.data) == EMCY_SIZE:
            code = int.from_bytes(msg.data[0:2], "little")
            emcys.append(
                {
                    "node": cid - EMCY_BASE,
                    "code": f"0x{code:04X}",
                    "name": error_name(code),
                    "error_register": msg.data[2],
                }
            )
    return nodes, emcys


def _read(sdo: BusSdoClient, index: int, sub: int = 0) -> Any:
    try:
        return sdo.read(index, sub)
    except CanOpenError:
        return None


@driver_errors()
def status(cfg: Config, bus: can.BusABC, listen_s: float = 1.0) -> dict[str, Any]:
    """What is on the bus. Raises DeviceError when neither device is seen nor answers SDO."""
    nodes, emcys = listen(bus, listen_s)
    c = cfg.can
    out: dict[str, Any] = {
        "nodes_seen": {str(n): s for n, s in sorted(nodes.items())},
        "emcy": emcys,
    }
    drive = BusSdoClient(bus, c.drive_node, drive_od(c.drive_node), timeout_s=c.sdo_timeout_s)
    word = _read(drive, DriveObj.STATUSWORD)
    err = _read(drive, DriveObj.ERROR_CODE)
    out["drive"] = {
        "node": c.drive_node,
        "nmt": nodes.get(c.drive_node),
        "name": _read(drive, DriveObj.DEVICE_NAME),
        "vendor_id": _read(drive, DriveObj.IDENTITY, 1),
        "product_code": _read(drive, DriveObj.IDENTITY, 2),
        "statusword": None if word is None else f"0x{word:04X}",
        "state": None if word is None else state_of(int(word)).value,
        "error_code": None if err is None else f"0x{err:04X}",
        "error": None if not err else error_name(int(err)),
    }
    enc = BusSdoClient(bus, c.encoder_node, encoder_od(c.encoder_node), timeout_s=c.sdo_timeout_s)
    pos = _read(enc, EncoderObj.POSITION)
    res = _read(enc, EncoderObj.MEASURING_UNITS_PER_REV)
    out["encoder"] = {
        "node": c.encoder_node,
        "nmt": nodes.get(c.encoder_node),
        "name": _read(enc, EncoderObj.DEVICE_NAME),
        "position_increments": pos,
        "increments_per_rev": res,
        "position_deg": None
        if pos is None or not res
        else math.degrees(PositionScale(int(res)).to_rad(int(pos))),
    }
    if not nodes and word is None and pos is None:
        raise DeviceError(
            f"{bus.channel_info}: no CANopen node answered or sent a heartbeat "
            f"within {listen_s:g} s (drive node {c.drive_node}, encoder node "
            f"{c.encoder_node})"
        )
    return out


@driver_errors()
def estop(cfg: Config, bus: can.BusABC) -> dict[str, Any]:
    """Quick stop the drive (SDO write of 0x6040) and NMT-stop every node at once.

    The NMT stop is sent whatever the SDO outcome. Raises DeviceError afterwards when the
    drive did not acknowledge the quick stop.
    """
    c = cfg.can
    drive = BusSdoClient(
        bus, c.drive_node, drive_od(c.drive_node), timeout_s=min(0.2, c.sdo_timeout_s)
    )
    quick_stop: str
    try:
        drive.write(DriveObj.CONTROLWORD, 0, int(Controlword.QUICK_STOP))
        quick_stop = "acknowledged"
    except CanOpenError as exc:
        quick_stop = f"not acknowledged: {exc}"
    finally:
        send_nmt(bus, NmtCommand.STOP, 0)
    out = {
        "quick_stop": quick_stop,
        "nmt_stop": "sent to all nodes",
        "nmt_state_after": NmtState.STOPPED.name,
    }
    if quick_stop != "acknowledged":
        raise DeviceError(
            f"NMT stop sent to all nodes, but the drive's quick stop was {quick_stop}"
        )
    return out
