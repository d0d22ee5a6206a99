"""The controller's view of the SEA drive: feedback in, controlword and torque out.

Per cycle (the runtime owns the bus and the clock)::

    bus.send(make_sync())
    for msg in frames received since: host.receive(msg, t_ns)   # TPDOs, EMCY, heartbeat
    fb = host.feedback                                           # check fb.t_ns for staleness
    step = host.step(t_ns)                                       # state machine, heartbeat
    bus.send(host.make_rpdo(torque_permille))                    # controlword + torque

Nothing here blocks, raises on bad input, or reads a clock.
"""

from __future__ import annotations

from dataclasses import dataclass

import can

from drivers.cia301.heartbeat import HeartbeatState
from drivers.cia301.host_node import EmcyEvent, HostNode
from drivers.cia301.integers import saturate_i16
from drivers.cia301.pdo_map import pdo_layout
from drivers.cia402.objects import DEFAULT_INCREMENTS_PER_REV, DEFAULT_NODE_ID, Obj, load_od
from drivers.cia402.pdo import RPDO1
from drivers.cia402.state_machine import (
    FAULT_RESET_BIT,
    HOST_CONTROLWORD,
    HOST_DEFAULT_CONTROLWORD,
    TARGET_REACHED,
    Controlword,
    DriveState,
    DriveTarget,
    state_of,
)
from drivers.scale import PositionScale

MS = 1_000_000  # ns


@dataclass(frozen=True, slots=True)
class DriveFeedback:
    """Latest decoded drive feedback. ``t_ns`` is -1 until the first TPDO arrives."""

    statusword: int  # 0x6041
    state: DriveState
    current_actual_permille: int  # 0x6078, ‰ of rated current
    position_actual_inc: int  # 0x6064
    velocity_actual_inc_s: int  # 0x606C
    position_rad: float  # motor angle θ, rad
    velocity_rad_s: float  # motor velocity, rad/s
    t_ns: int  # arrival of the last TPDO1 (statusword, current, position)
    velocity_t_ns: int  # arrival of the last TPDO2 (velocity)
    samples: int  # TPDO1 frames received so far


@dataclass(frozen=True, slots=True)
class DriveStep:
    """Outcome of one :meth:`DriveHost.step`: the controlword chosen, and why."""

    controlword: int  # goes out in the next RPDO
    state: DriveState  # from the latest statusword
    target: DriveTarget
    reached: bool  # state is the target's
    waited_ns: int  # time in the current state without reaching the target
    timed_out: bool  # waited_ns > transition timeout: the drive does not follow
    interrupted: bool  # the drive left OPERATION ENABLED by itself; held until re-requested
    heartbeat: HeartbeatState
    fault: EmcyEvent | None  # latest active EMCY, None after an error reset


class DriveHost(HostNode):
    """Host side of the CiA 402 drive (cyclic synchronous torque).

    ``increments_per_rev`` converts 0x6064/0x606C to rad; ``heartbeat_timeout_ns`` is the
    consumer time for the drive's heartbeat; ``transition_timeout_ns`` is how long one state
    may last while the target is not reached before :attr:`DriveStep.timed_out` is set.
    """

    def __init__(
        self,
        node_id: int = DEFAULT_NODE_ID,
        *,
        increments_per_rev: int = DEFAULT_INCREMENTS_PER_REV,
        heartbeat_timeout_ns: int = 50 * MS,
        transition_timeout_ns: int = 100 * MS,
    ) -> None:
        super().__init__(node_id, load_od(node_id), heartbeat_timeout_ns)
        self.scale = PositionScale(increments_per_rev)  # 0x6064/0x606C ↔ rad
        self.transition_timeout_ns = transition_timeout_ns
        self.rpdo_cob_id = pdo_layout(load_od(node_id), Obj.RPDO1_COMM).cob_id
        self._pack = RPDO1.codec.pack
        self._statusword = 0
        self._state = DriveState.UNKNOWN
        self._current = 0
        self._position = 0
        self._velocity = 0
        self._t_ns = -1
        self._velocity_t_ns = -1
        self._samples = 0
        self._feedback: DriveFeedback | None = None  # snapshot of the above, built on demand
        self._target = DriveTarget.DISABLED
        self._controlword = int(Controlword.DISABLE_VOLTAGE)
        self._reset_edge_sent = False
        self._was_enabled = False
        self._interrupted = False
        self._wait_since_ns: int | None = None
        self._wait_state = DriveState.UNKNOWN

    # --- feedback ---------------------------------------------------------------------------

    @property
    def feedback(self) -> DriveFeedback:
        """Latest feedback (values as of their ``t_ns``).

        One snapshot per received TPDO, however often it is read (the loop polls it).
        """
        if self._feedback is None:
            self._feedback = DriveFeedback(
                self._statusword,
                self._state,
                self._current,
                self._position,
                self._velocity,
                self.scale.to_rad(self._position),
                self.scale.to_rad(self._velocity),
                self._t_ns,
                self._velocity_t_ns,
                self._samples,
            )
        return self._feedback

    @property
    def state(self) -> DriveState:
        """Drive state from the latest statusword (UNKNOWN before the first TPDO1)."""
        return self._state

    def _on_boot_up(self, t_ns: int) -> None:
        self._statusword, self._state = 0, DriveState.UNKNOWN
        self._feedback = None

    def _on_tpdo(self, slot: int, values: tuple[int, ...], t_ns: int) -> None:
        if slot == 0:
            self._statusword, self._current, self._position = values
            self._state = state_of(self._statusword)
            self._t_ns = t_ns
            self._samples += 1
        else:
            (self._velocity,) = values
            self._velocity_t_ns = t_ns
        self._feedback = None

    # --- state machine ----------------------------------------------------------------------

    @property
    def target(self) -> DriveTarget:
        """The requested target state."""
        return self._target

    @property
    def controlword(self) -> int:
        """Controlword chosen by the last :meth:`step` (sent by :meth:`make_rpdo`)."""
        return self._controlword

    def request(self, target: DriveTarget) -> None:
        """Ask for ``target``; :meth:`step` moves there one transition per cycle.

        Requesting again re-arms the host after an interruption (see :meth:`step`) and, for
        FAULT_RESET, makes a new rising edge of the fault-reset bit.
        """
        if target is not self._target or target is DriveTarget.FAULT_RESET:
            self._wait_since_ns = None
        self._interrupted = False
        self._was_enabled = False
        if target is DriveTarget.FAULT_RESET:
            self._reset_edge_sent = False
        self._target = target

    def step(self, t_ns: int) -> DriveStep:
        """Choose the next controlword from the latest state; check heartbeat and timeouts.

        If the drive leaves OPERATION ENABLED by itself while ENABLED is requested (fault,
        quick stop on a lost heartbeat), the host does not climb back: it holds the quick-stop
        controlword and reports ``interrupted`` until :meth:`request` is called again.
        """
        heartbeat = self.check_heartbeat(t_ns)
        state, target = self._state, self._target
        if target is DriveTarget.ENABLED:
            if state is DriveState.OPERATION_ENABLED:
                self._was_enabled = True
            elif self._was_enabled:
                self._interrupted = True
        if self._interrupted:
            self._controlword = int(Controlword.QUICK_STOP)
        else:
            self._controlword = self._choose(state, target)
        reached = state in TARGET_REACHED[target] and not self._interrupted
        if reached:
            self._wait_since_ns = None
            waited = 0
        else:
            if self._wait_since_ns is None or state is not self._wait_state:
                self._wait_since_ns, self._wait_state = t_ns, state
            waited = t_ns - self._wait_since_ns
        return DriveStep(
            self._controlword,
            state,
            target,
            reached,
            waited,
            waited > self.transition_timeout_ns,
            self._interrupted,
            heartbeat,
            self.last_fault,
        )

    def _choose(self, state: DriveState, target: DriveTarget) -> int:
        if target is DriveTarget.FAULT_RESET and state is DriveState.FAULT:
            if self._reset_edge_sent:
                return int(Controlword.FAULT_RESET)  # hold; a new request re-arms the edge
            if self._controlword & FAULT_RESET_BIT:
                return int(Controlword.DISABLE_VOLTAGE)  # drop bit 7 first to make an edge
            self._reset_edge_sent = True
            return int(Controlword.FAULT_RESET)
        return int(HOST_CONTROLWORD[target].get(state, HOST_DEFAULT_CONTROLWORD))

    # --- command ----------------------------------------------------------------------------

    def make_rpdo(self, target_torque_permille: float) -> can.Message:
        """RPDO1 with the current controlword and the torque (‰ of rated, nearest integer,
        saturated to INTEGER16, NaN → 0)."""
        torque = saturate_i16(target_torque_permille)
        return can.Message(
            arbitration_id=self.rpdo_cob_id,
            is_extended_id=False,
            data=self._pack(self._controlword, torque),
        )
