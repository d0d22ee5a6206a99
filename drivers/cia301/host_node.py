"""The controller's view of one CANopen node: frames in, decoded state out, never raising.

:meth:`HostNode.receive` is the one public entry of the 1 kHz path. It routes a frame by
COB-ID (rule in :mod:`routing`) to heartbeat, EMCY or one of the node's TPDOs (layouts from the
node's EDS); a profile
subclass fills the one hook :meth:`HostNode._on_tpdo`. Every frame is counted in
:attr:`HostNode.stats`; nothing blocks, nothing reads a clock: ``t_ns`` is passed in.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import can
from canopen.objectdictionary import ObjectDictionary

from drivers.cia301.cob_id import FunctionCode, check_node_id, cob_id
from drivers.cia301.emcy import EMCY_SIZE, EmcyFrame
from drivers.cia301.error_codes import error_name
from drivers.cia301.heartbeat import HeartbeatMonitor, HeartbeatState
from drivers.cia301.nmt import NmtState, decode_heartbeat
from drivers.cia301.pdo_map import PdoLayout, pdo_layouts
from drivers.cia301.routing import Handler, route
from drivers.cia301.rx_stats import RxStats

EMCY_HISTORY = 32  # EMCY events kept in HostNode.emcy_history


@dataclass(frozen=True, slots=True)
class EmcyEvent:
    """One received emergency message, decoded."""

    error_code: int  # CiA 301/402 error code
    error_register: int  # 0x1001 bits at the time
    manufacturer: bytes  # five manufacturer-specific bytes
    t_ns: int  # arrival time, ns (the runtime's clock)

    @property
    def name(self) -> str:
        """Readable name, e.g. ``"heartbeat/life guard error"``."""
        return error_name(self.error_code)


class HostNode(ABC):
    """Host-side state of one node: NMT state, heartbeat, EMCY, and TPDOs via a hook.

    ``heartbeat_timeout_ns`` is the consumer time for the node's heartbeat (0 = not watched).
    """

    def __init__(self, node_id: int, od: ObjectDictionary, heartbeat_timeout_ns: int) -> None:
        self.node_id = check_node_id(node_id)
        self.stats = RxStats()
        self.heartbeat = HeartbeatMonitor(node_id, heartbeat_timeout_ns)
        self.nmt_state: NmtState | None = None  # from the last heartbeat / boot-up
        self.boot_ups = 0  # boot-up messages seen (a reboot behind our back shows here)
        self.active_faults: tuple[EmcyEvent, ...] = ()  # EMCYs since the last error reset
        self.emcy_history: list[EmcyEvent] = []  # the last EMCY_HISTORY events, oldest first
        self.emcy_count = 0
        self.tpdos = tuple(layout for layout in pdo_layouts(od) if layout.is_tpdo)
        self._routes: dict[int, Handler] = {
            cob_id(FunctionCode.HEARTBEAT, node_id): self._on_heartbeat,
            cob_id(FunctionCode.EMCY, node_id): self._on_emcy,
        }
        for slot, layout in enumerate(self.tpdos):
            self._routes[layout.cob_id] = self._tpdo_handler(slot, layout)

    # --- public -------------------------------------------------------------------------------

    def receive(self, msg: can.Message, t_ns: int) -> None:
        """Take one received frame (arrived at ``t_ns``); never raises, counts it in ``stats``."""
        route(msg, t_ns, self.stats, self.node_id, self._routes.get)

    def check_heartbeat(self, t_ns: int) -> HeartbeatState:
        """Heartbeat state of the node at ``t_ns`` (a timeout is detected here)."""
        self.heartbeat.poll(t_ns)
        return self.heartbeat.state

    @property
    def last_fault(self) -> EmcyEvent | None:
        """Most recent active fault, or ``None`` when the node reported no (or reset) errors."""
        return self.active_faults[-1] if self.active_faults else None

    # --- hook ---------------------------------------------------------------------------------

    @abstractmethod
    def _on_tpdo(self, slot: int, values: tuple[int, ...], t_ns: int) -> None:
        """Decoded values of TPDO ``slot`` (index into :attr:`tpdos`), in mapping order."""

    def _on_boot_up(self, t_ns: int) -> None:
        """The node rebooted (boot-up message): what was known about it is void."""
        return None  # default: nothing profile-specific to forget

    # --- handlers -----------------------------------------------------------------------------

    def _tpdo_handler(self, slot: int, layout: PdoLayout) -> Handler:
        size, unpack = layout.size, layout.codec.unpack

        def handle(data: bytes | bytearray, t_ns: int) -> bool:
            if len(data) != size:
                return False
            self._on_tpdo(slot, unpack(data), t_ns)  # any bytes-like, no copy
            return True

        return handle

    def _on_heartbeat(self, data: bytes | bytearray, t_ns: int) -> bool:
        state = decode_heartbeat(data)
        if state is None:
            return False
        if state is NmtState.BOOT_UP:
            self.boot_ups += 1
            self.nmt_state = NmtState.PRE_OPERATIONAL  # boot-up ends in pre-operational
            self._on_boot_up(t_ns)
        else:
            self.nmt_state = state
        self.heartbeat.on_heartbeat(state, t_ns)
        return True

    def _on_emcy(self, data: bytes | bytearray, t_ns: int) -> bool:
        if len(data) != EMCY_SIZE:
            return False
        frame = EmcyFrame.decode(data)
        event = EmcyEvent(frame.error_code, frame.error_register, frame.manufacturer, t_ns)
        self.emcy_count += 1
        self.emcy_history.append(event)
        del self.emcy_history[:-EMCY_HISTORY]
        if frame.is_reset:
            self.active_faults = ()
        else:
            self.active_faults = (*self.active_faults, event)[-EMCY_HISTORY:]
        return True
