"""An emulated CANopen device: NMT slave, SDO server, heartbeats, EMCY and SYNC-driven PDOs.

Frames in, frames out: every public method takes ``t_ns`` and returns the frames the device
sends in response, so a lockstep run is deterministic and the caller does all bus I/O.

- :meth:`DeviceNode.boot` powers the node up: boot-up message, NMT pre-operational.
- :meth:`DeviceNode.receive` handles NMT, SYNC, RPDOs, SDO requests and the heartbeats
  of the nodes it consumes (0x1016).
- :meth:`DeviceNode.tick` produces the heartbeat (0x1017) and detects consumer timeouts.
- :meth:`DeviceNode.inject_fault` raises an error (EMCY) for fault-injection tests.

PDOs are fixed: the EDS mapping is the only one accepted (rules in :mod:`pdo_config`). PDOs
are sent and accepted only in NMT operational. A profile subclass fills the hooks
``_sample`` (TPDO values at SYNC), ``_latch`` (an RPDO arrived), ``_apply_sync`` and the
optional reaction hooks.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import can
from canopen.objectdictionary import ObjectDictionary

from drivers.cia301.cob_id import FunctionCode, check_node_id, cob_id
from drivers.cia301.emcy import EmcyFrame, make_emcy
from drivers.cia301.error_codes import ErrorCode, ErrorRegister, error_register_bits
from drivers.cia301.heartbeat import HeartbeatMonitor, HeartbeatProducer, HeartbeatState
from drivers.cia301.nmt import (
    STATE_AFTER_COMMAND,
    NmtCommand,
    NmtState,
    decode_heartbeat,
    decode_nmt,
    make_heartbeat,
)
from drivers.cia301.object_store import ObjectStore, Value
from drivers.cia301.pdo_config import PdoConfig
from drivers.cia301.pdo_map import PdoLayout, pdo_layouts
from drivers.cia301.routing import Handler, route
from drivers.cia301.rx_stats import RxStats
from drivers.cia301.sdo_codec import AbortCode, SdoAborted
from drivers.cia301.sdo_server import SdoServer
from drivers.cia301.sync import is_sync_payload

MS = 1_000_000  # ns per ms
ERROR_REGISTER = 0x1001
ERROR_HISTORY = 0x1003  # pre-defined error field, kept if the EDS has it (newest in sub 1)
ERROR_CODE_402 = 0x603F  # last error code (CiA 402), kept if the EDS has it
CONSUMER_HEARTBEAT = 0x1016
PRODUCER_HEARTBEAT = 0x1017


class DeviceNode(ABC):
    """Device side of one CANopen node, built from its object dictionary (EDS)."""

    def __init__(self, node_id: int, od: ObjectDictionary) -> None:
        self.node_id = check_node_id(node_id)
        self.store = ObjectStore(od, on_write=self._on_sdo_write)
        self.sdo = SdoServer(self.store)
        self.stats = RxStats()
        self.nmt_state = NmtState.BOOT_UP  # until boot(); a powered-off node ignores frames
        self.powered = False
        layouts = pdo_layouts(od)
        self.rpdos = tuple(layout for layout in layouts if not layout.is_tpdo)
        self.tpdos = tuple(layout for layout in layouts if layout.is_tpdo)
        self.pdo_config = PdoConfig(self.store, layouts)
        self._producer = HeartbeatProducer(node_id, 0, NmtState.PRE_OPERATIONAL)
        self._consumers: dict[int, HeartbeatMonitor] = {}
        self._errors: list[int] = []
        self._outbox: list[can.Message] = []
        self._now_ns = 0
        self._routes: dict[int, Handler] = {
            int(FunctionCode.NMT): self._on_nmt,
            int(FunctionCode.SYNC): self._on_sync_frame,
            cob_id(FunctionCode.SDO_RX, node_id): self._on_sdo,
        }
        for slot, layout in enumerate(self.rpdos):
            self._routes[layout.cob_id] = self._rpdo_handler(slot, layout)

    # --- public -------------------------------------------------------------------------------

    def boot(self, t_ns: int) -> list[can.Message]:
        """Power on (or reset) at ``t_ns``: defaults loaded, boot-up message, pre-operational."""
        self._now_ns = t_ns
        self.powered = True
        self._reset(NmtCommand.RESET_NODE)
        return self._flush()

    def power_off(self) -> None:
        """Cut power: the node goes silent until the next :meth:`boot`."""
        self.powered = False
        self._set_nmt(NmtState.BOOT_UP)

    def receive(self, msg: can.Message, t_ns: int) -> list[can.Message]:
        """Handle one frame received at ``t_ns``; returns the frames to send. Never raises."""
        self._now_ns = t_ns
        if self.powered:
            route(msg, t_ns, self.stats, self.node_id, self._handler_for)
        else:
            self.stats.foreign += 1  # a powered-off node hears nothing
        return self._flush()

    def on_sync(self, t_ns: int) -> list[can.Message]:
        """SYNC at ``t_ns``: apply latched RPDOs, then sample and return the TPDOs."""
        self._now_ns = t_ns
        if self.powered:
            self._sync()
        return self._flush()

    def tick(self, t_ns: int) -> list[can.Message]:
        """Time passes to ``t_ns``: heartbeat production, consumer timeouts, profile timers.

        Call it at least once per heartbeat period (the runtime: once per cycle).
        """
        self._now_ns = t_ns
        if not self.powered:
            return []
        beat = self._producer.poll(t_ns)
        if beat is not None:
            self._outbox.append(beat)
        lost = [node for node, mon in self._consumers.items() if mon.poll(t_ns)]
        if lost:
            self._raise_error(ErrorCode.HEARTBEAT)
            self._on_heartbeat_lost(lost)
        self._on_tick(t_ns)
        return self._flush()

    def inject_fault(self, error_code: int, t_ns: int | None = None) -> list[can.Message]:
        """Raise an error as if the device detected it: EMCY, error register, profile reaction."""
        if t_ns is not None:
            self._now_ns = t_ns
        if self.powered and error_code & 0xFF00:
            self._raise_error(error_code)
            self._on_fault(error_code)
        return self._flush()

    @property
    def active_errors(self) -> tuple[int, ...]:
        """Error codes currently active, oldest first."""
        return tuple(self._errors)

    def pdo_valid(self, layout: PdoLayout) -> bool:
        """True if ``layout`` is currently enabled (COB-ID valid, mapping set)."""
        return self.pdo_config.valid(layout)

    # --- hooks --------------------------------------------------------------------------------

    @abstractmethod
    def _sample(self, slot: int) -> tuple[int, ...]:
        """Values of TPDO ``slot`` (index into :attr:`tpdos`) sampled at this SYNC."""

    # Optional hooks: the defaults do nothing.

    def _latch(self, slot: int, values: tuple[int, ...]) -> None:
        """RPDO ``slot`` arrived with ``values``; keep them for the next SYNC."""
        return None

    def _apply_sync(self, operational: bool) -> None:
        """At SYNC, before sampling: apply what was latched (``operational``: PDOs active)."""
        return None

    def _on_object_write(self, index: int, subindex: int, value: Value) -> None:
        """A profile object was written over SDO (value already stored); raise to refuse."""
        return None

    def _on_fault(self, error_code: int) -> None:
        """Profile reaction to an injected fault (the EMCY is already queued)."""
        return None

    def _on_heartbeat_lost(self, node_ids: list[int]) -> None:
        """Profile reaction to the loss of consumed heartbeats (after EMCY 0x8130)."""
        return None

    def _on_tick(self, t_ns: int) -> None:
        """Profile timers (automatic state transitions)."""
        return None

    def _on_reset(self) -> None:
        """Application reset (NMT reset node, power-on), after the defaults are loaded."""
        return None

    def _on_nmt_change(self, old: NmtState, new: NmtState) -> None:
        """NMT state changed."""
        return None

    # --- errors (EMCY) --------------------------------------------------------------------------

    def _raise_error(self, error_code: int) -> None:
        if error_code in self._errors:
            return
        self._errors.append(error_code)
        self._record_history(error_code)
        register = self._update_error_objects()
        self._emit_emcy(EmcyFrame(error_code, register))

    def _clear_error(self, error_code: int) -> None:
        if error_code not in self._errors:
            return
        self._errors.remove(error_code)
        register = self._update_error_objects()
        if not self._errors:
            self._emit_emcy(EmcyFrame(ErrorCode.NO_ERROR, register))

    def _record_history(self, error_code: int) -> None:
        if (ERROR_HISTORY, 1) not in self.store:
            return
        depth = 1
        while (ERROR_HISTORY, depth + 1) in self.store:
            depth += 1
        for sub in range(depth, 1, -1):
            self.store.set(ERROR_HISTORY, sub, self.store.get(ERROR_HISTORY, sub - 1))
        self.store.set(ERROR_HISTORY, 1, error_code)
        count = self.store.get_int(ERROR_HISTORY, 0)
        self.store.set(ERROR_HISTORY, 0, min(count + 1, depth))

    def _update_error_objects(self) -> int:
        register = ErrorRegister(0)
        for code in self._errors:
            register |= error_register_bits(code)
        self.store.set(ERROR_REGISTER, 0, int(register))
        if (ERROR_CODE_402, 0) in self.store:
            self.store.set(ERROR_CODE_402, 0, self._errors[-1] if self._errors else 0)
        return int(register)

    def _emit_emcy(self, frame: EmcyFrame) -> None:
        if self.nmt_state in (NmtState.PRE_OPERATIONAL, NmtState.OPERATIONAL):
            self._outbox.append(make_emcy(self.node_id, frame))

    # --- routing ------------------------------------------------------------------------------

    def _flush(self) -> list[can.Message]:
        out, self._outbox = self._outbox, []
        return out

    def _handler_for(self, cob: int) -> Handler | None:
        """Handler of a base-format COB-ID: a route, or the heartbeat of a consumed node."""
        handler = self._routes.get(cob)
        if handler is None and cob & 0x780 == FunctionCode.HEARTBEAT:
            node = cob & 0x7F
            if node in self._consumers:
                return self._on_consumed_heartbeat(node)
        return handler

    def _on_nmt(self, data: bytes | bytearray, t_ns: int) -> bool:
        request = decode_nmt(data)
        if request is None:
            return False
        if request.addresses(self.node_id):
            if request.command in (NmtCommand.RESET_NODE, NmtCommand.RESET_COMMUNICATION):
                self._reset(request.command)
            else:
                self._set_nmt(STATE_AFTER_COMMAND[request.command])
        return True

    def _on_sync_frame(self, data: bytes | bytearray, t_ns: int) -> bool:
        if not is_sync_payload(data):
            return False
        self._sync()
        return True

    def _on_sdo(self, data: bytes | bytearray, t_ns: int) -> bool:
        if self.nmt_state not in (NmtState.PRE_OPERATIONAL, NmtState.OPERATIONAL):
            return False
        if len(data) != 8:
            return False
        response = self.sdo.handle(data)
        if response is not None:
            sdo_tx = cob_id(FunctionCode.SDO_TX, self.node_id)
            self._outbox.insert(0, can.Message(arbitration_id=sdo_tx, is_extended_id=False,
                                               data=response))
        return True

    def _rpdo_handler(self, slot: int, layout: PdoLayout) -> Handler:
        size, unpack = layout.size, layout.codec.unpack

        def handle(data: bytes | bytearray, t_ns: int) -> bool:
            if self.nmt_state is not NmtState.OPERATIONAL or not self.pdo_valid(layout):
                return False
            if len(data) != size:
                self._raise_error(
                    ErrorCode.PDO_LENGTH if len(data) < size else ErrorCode.PDO_LENGTH_EXCEEDED
                )
                return False
            self._clear_error(ErrorCode.PDO_LENGTH)
            self._clear_error(ErrorCode.PDO_LENGTH_EXCEEDED)
            self._latch(slot, unpack(bytes(data)))
            return True

        return handle

    def _on_consumed_heartbeat(self, node_id: int) -> Handler:
        def handle(data: bytes | bytearray, t_ns: int) -> bool:
            state = decode_heartbeat(data)
            if state is None:
                return False
            if self._consumers[node_id].on_heartbeat(state, t_ns) and not any(
                mon.state is HeartbeatState.TIMED_OUT for mon in self._consumers.values()
            ):
                self._clear_error(ErrorCode.HEARTBEAT)
            return True

        return handle

    # --- SYNC, NMT, reset ------------------------------------------------------------------------

    def _sync(self) -> None:
        operational = self.nmt_state is NmtState.OPERATIONAL
        self._apply_sync(operational)
        if not operational:
            return
        for slot, layout in enumerate(self.tpdos):
            if self.pdo_valid(layout):
                data = layout.codec.pack(*self._sample(slot))
                self._outbox.append(
                    can.Message(arbitration_id=layout.cob_id, is_extended_id=False, data=data)
                )

    def _set_nmt(self, state: NmtState) -> None:
        old, self.nmt_state = self.nmt_state, state
        self._producer.state = state
        if old is not state:
            self._on_nmt_change(old, state)

    def _reset(self, command: NmtCommand) -> None:
        if command is NmtCommand.RESET_NODE:
            self.store.reset()
            self._errors.clear()
            self._on_reset()
        else:
            self.store.reset(0x1000, 0x1FFF)
            self._update_error_objects()
        self.sdo.reset()
        self.pdo_config.reload()
        self._load_consumers()
        self._outbox.append(make_heartbeat(self.node_id, NmtState.BOOT_UP))
        self._set_nmt(NmtState.PRE_OPERATIONAL)
        has_producer = (PRODUCER_HEARTBEAT, 0) in self.store
        period_ms = self.store.get_int(PRODUCER_HEARTBEAT) if has_producer else 0
        self._producer.restart(period_ms * MS, self._now_ns)

    # --- object writes ------------------------------------------------------------------------

    def _on_sdo_write(self, index: int, subindex: int, value: Value) -> None:
        if index == PRODUCER_HEARTBEAT and isinstance(value, int):
            self._producer.restart(value * MS, self._now_ns)
        elif index == CONSUMER_HEARTBEAT and subindex > 0:
            self._load_consumers()
        elif index == ERROR_HISTORY and subindex == 0:
            for sub in range(1, 255):
                if (ERROR_HISTORY, sub) not in self.store:
                    break
                self.store.set(ERROR_HISTORY, sub, 0)
        elif self.pdo_config.layout_of(index) is not None:
            self.pdo_config.on_write(index, subindex, value)
        else:
            self._on_object_write(index, subindex, value)

    def _load_consumers(self) -> None:
        consumers: dict[int, HeartbeatMonitor] = {}
        has_consumer = (CONSUMER_HEARTBEAT, 0) in self.store
        count = self.store.get_int(CONSUMER_HEARTBEAT, 0) if has_consumer else 0
        for sub in range(1, count + 1):
            entry = self.store.get_int(CONSUMER_HEARTBEAT, sub)
            node, time_ms = (entry >> 16) & 0xFF, entry & 0xFFFF
            if not (1 <= node <= 127 and time_ms):
                continue
            if node in consumers:
                raise SdoAborted(AbortCode.PARAMETER_INCOMPATIBLE, CONSUMER_HEARTBEAT, sub)
            consumers[node] = HeartbeatMonitor(node, time_ms * MS)
        self._consumers = consumers
        self._clear_error(ErrorCode.HEARTBEAT)  # new monitors start again at a first heartbeat
