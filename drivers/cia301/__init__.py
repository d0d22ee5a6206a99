"""CiA 301 building blocks shared by the device profiles.

Codecs (pure): :mod:`cob_id`, :mod:`nmt`, :mod:`sync`, :mod:`emcy`, :mod:`error_codes`,
:mod:`sdo_codec`, :mod:`pdo_map` (layouts read from an EDS or planned from the objects
wanted). State machines (pure, ``t_ns`` passed in):
:mod:`heartbeat`, :mod:`sdo_client`, :mod:`sdo_server`. Node bases: :mod:`host_node`
(controller's view), :mod:`device_node` (emulated device) on an :mod:`object_store`; both sort
received frames by one rule, :mod:`routing`.
Bus I/O (bring-up only, may block): :mod:`bus_sdo`, :mod:`bringup` (with the expected
0x1018 of a node in :mod:`identity`), :mod:`bus_io`.
Files: :mod:`dictionary` (EDS/DCF → object dictionary).
"""

from drivers.cia301.bringup import DeviceIdentity, SdoExpect, SdoWrite, run_steps, send_nmt
from drivers.cia301.bus_io import drain, send_all
from drivers.cia301.bus_sdo import BusSdoClient
from drivers.cia301.emcy import EmcyFrame
from drivers.cia301.error_codes import ErrorCode, ErrorRegister, error_name
from drivers.cia301.heartbeat import HeartbeatMonitor, HeartbeatProducer, HeartbeatState
from drivers.cia301.host_node import EmcyEvent, HostNode
from drivers.cia301.nmt import NmtCommand, NmtState, make_heartbeat, make_nmt
from drivers.cia301.rx_stats import RxStats
from drivers.cia301.sdo_codec import AbortCode, SdoAborted
from drivers.cia301.sync import make_sync

__all__ = [
    "AbortCode",
    "BusSdoClient",
    "DeviceIdentity",
    "EmcyEvent",
    "EmcyFrame",
    "ErrorCode",
    "ErrorRegister",
    "HeartbeatMonitor",
    "HeartbeatProducer",
    "HeartbeatState",
    "HostNode",
    "NmtCommand",
    "NmtState",
    "RxStats",
    "SdoAborted",
    "SdoExpect",
    "SdoWrite",
    "drain",
    "error_name",
    "make_heartbeat",
    "make_nmt",
    "make_sync",
    "run_steps",
    "send_all",
    "send_nmt",
]
