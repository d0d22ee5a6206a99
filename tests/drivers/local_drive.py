"""A drive we did not describe: canopen's ``LocalNode`` serving a third-party-style EDS, with a
minimal CiA 402 state machine and process data, for the foreign-drive tests.

canopen's ``LocalNode`` answers SDO from the EDS (and its data store) and handles NMT and the
heartbeat producer 0x1017. On top, by hand from the mapping the master wrote over SDO:

- every RPDO the master enabled is decoded; a controlword 0x6040 walks the state machine
  (SWITCH ON DISABLED → READY TO SWITCH ON → SWITCHED ON → OPERATION ENABLED and back), a
  target torque 0x6071 is kept;
- a write of 0x6060 shows in 0x6061 if 0x6502 lists the mode, else it is refused (0x06090030);
- each SYNC is answered, in OPERATIONAL, by every enabled synchronous TPDO (by slot order),
  with statusword, torque actual (= the target torque), position and velocity actual.
"""

from __future__ import annotations

import struct
import threading

import canopen
from canopen.objectdictionary import ODVariable
from canopen.sdo import SdoAbortedError

SYNC = 0x080
INVALID = 0x8000_0000
STATUSWORD = {"SWITCH ON DISABLED": 0x0240, "READY TO SWITCH ON": 0x0221,
              "SWITCHED ON": 0x0223, "OPERATION ENABLED": 0x0227}  # fmt: skip
MODE_BITS = {1: 0, 3: 2, 6: 5, 8: 7, 9: 8, 10: 9}  # 0x6060 mode → 0x6502 bit (CiA 402)
_FORMAT = {(8, True): "b", (8, False): "B", (16, True): "h", (16, False): "H",
           (32, True): "i", (32, False): "I"}  # fmt: skip


def next_state(state: str, controlword: int) -> str:
    """The CiA 402 transition a controlword asks for (minimal: no fault, no quick stop)."""
    if not controlword & 0x02 or controlword & 0x06 == 0x02:  # disable voltage / quick stop
        return "SWITCH ON DISABLED"
    command = controlword & 0x0F
    if command in (0x06, 0x0E):  # shutdown
        return "READY TO SWITCH ON"
    if command == 0x07 and state != "SWITCH ON DISABLED":  # switch on / disable operation
        return "SWITCHED ON"
    if command == 0x0F and state != "SWITCH ON DISABLED":  # enable operation
        return "OPERATION ENABLED"
    return state


class LocalDrive:
    """``LocalNode(node_id, eds)`` on ``network`` with the behaviour of the module docstring."""

    def __init__(self, network: canopen.Network, node_id: int, eds: str) -> None:
        self.network = network
        self.node = canopen.LocalNode(node_id, eds)
        self.od = self.node.object_dictionary
        self.lock = threading.Lock()
        self.state = "SWITCH ON DISABLED"
        self.states_seen = [self.state]
        self.target_torque = 0
        self.position = 1000
        self.rpdos_received = 0
        self.syncs_answered = 0
        self.node.add_write_callback(self._on_sdo_write)
        network.add_node(self.node)
        network.subscribe(SYNC, self._on_sync)
        for comm in self._slots(0x1400):
            network.subscribe(self._stored(comm, 1) & 0x7FF, self._on_rpdo)

    # --- the dictionary as the master configured it ---------------------------------------
    def _slots(self, first: int) -> list[int]:
        return [i for i in range(first, first + 0x200) if i in self.od]

    def _stored(self, index: int, sub: int) -> int:
        var = self.od.get_variable(index, sub)
        assert isinstance(var, ODVariable)
        value = var.decode_raw(self.node.get_data(index, sub))
        assert isinstance(value, int)
        return value

    def _mapping(self, comm: int) -> list[ODVariable]:
        count = self._stored(comm + 0x200, 0)
        out = []
        for sub in range(1, count + 1):
            entry = self._stored(comm + 0x200, sub)
            var = self.od.get_variable(entry >> 16, (entry >> 8) & 0xFF)
            assert isinstance(var, ODVariable)
            out.append(var)
        return out

    @staticmethod
    def _codec(variables: list[ODVariable]) -> struct.Struct:
        fmt = "".join(_FORMAT[(len(v), v.data_type in (2, 3, 4))] for v in variables)
        return struct.Struct("<" + fmt)

    # --- process data ---------------------------------------------------------------------
    def _value(self, var: ODVariable) -> int:
        produced = {0x6041: STATUSWORD[self.state], 0x6077: self.target_torque,
                    0x6078: self.target_torque, 0x6064: self.position, 0x606C: 0}  # fmt: skip
        if var.index in produced:
            return produced[var.index]
        value = var.decode_raw(self.node.get_data(var.index, var.subindex))
        assert isinstance(value, int)
        return value

    def _on_sdo_write(self, index: int, subindex: int, od: object, data: bytes) -> None:
        if index == 0x6060:
            mode = int.from_bytes(data, "little", signed=True)
            supported = self._stored(0x6502, 0)
            if mode not in MODE_BITS or not supported >> MODE_BITS[mode] & 1:
                raise SdoAbortedError(0x06090030)
            self.node.data_store.setdefault(0x6061, {})[0] = bytes(data)

    def _on_rpdo(self, can_id: int, data: bytearray, timestamp: float) -> None:
        with self.lock:
            for comm in self._slots(0x1400):
                cob = self._stored(comm, 1)
                if cob & INVALID or cob & 0x7FF != can_id:
                    continue
                variables = self._mapping(comm)
                codec = self._codec(variables)
                if len(data) != codec.size:
                    return
                self.rpdos_received += 1
                for var, value in zip(variables, codec.unpack(bytes(data)), strict=True):
                    if var.index == 0x6040:
                        self.state = next_state(self.state, value)
                        if self.state != self.states_seen[-1]:
                            self.states_seen.append(self.state)
                    elif var.index == 0x6071:
                        self.target_torque = value

    def _on_sync(self, can_id: int, data: bytearray, timestamp: float) -> None:
        if self.node.nmt.state != "OPERATIONAL":
            return
        with self.lock:
            self.position += 7
            frames = []
            for comm in self._slots(0x1800):
                cob = self._stored(comm, 1)
                if cob & INVALID or self._stored(comm, 2) != 1:
                    continue
                variables = self._mapping(comm)
                payload = self._codec(variables).pack(*(self._value(v) for v in variables))
                frames.append((cob & 0x7FF, payload))
            self.syncs_answered += 1
        for cob, payload in frames:
            self.network.send_message(cob, payload)
