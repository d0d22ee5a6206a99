"""Emulated SEA drive: the CiA 402 device the controller talks to, without any physics.

It takes θ, θ̇ and the measured current from a :class:`DrivePlant` and hands the limited
torque command back. At each SYNC it first applies the RPDO latched since the previous SYNC
(controlword → state machine, target torque), then samples the plant into TPDO1/TPDO2.

- The state machine is evaluated when the controlword changes (RPDO at SYNC, or an SDO write
  of 0x6040, applied at once). A rising edge of bit 7 resets a fault whose cause is gone.
- Torque handed to the plant: 0x6071 clamped to ±min(0x6072, 0x6073) (1 ‰ torque = 1 ‰
  current) in OPERATION ENABLED with mode 10 and NMT operational; 0 otherwise, except while
  a stop reaction ramps the torque down (:mod:`reactions`: quick stop 0x605A, shutdown
  0x605B, disable operation 0x605C, halt 0x605D = controlword bit 8, fault reaction 0x605E).
  During a ramp the target torque is ignored; the state change follows its end.
- A fault (``inject_fault``) goes through FAULT REACTION ACTIVE to FAULT: at the next SYNC or
  tick, or at the end of the 0x605E ramp. Losing the controller's heartbeat (0x1016) sends
  EMCY 0x8130, applies 0x6007 (bring-up sets 3 = quick stop) and then 0x1029:01.
"""

from __future__ import annotations

from typing import Protocol

from drivers.cia301.device_node import DeviceNode
from drivers.cia301.error_codes import ErrorCode
from drivers.cia301.integers import saturate_i16, saturate_i32, wrap_i32
from drivers.cia301.nmt import NmtState
from drivers.cia301.object_store import Value
from drivers.cia301.sdo_codec import AbortCode, SdoAborted
from drivers.cia402.objects import (
    DEFAULT_INCREMENTS_PER_REV,
    DEFAULT_NODE_ID,
    MODE_CST,
    SUPPORTED_MODES,
    AbortConnectionOption,
    ErrorBehaviour,
    Obj,
    load_od,
)
from drivers.cia402.reactions import (
    SYNC_LOST_CYCLES,
    TorqueRamp,
    cycle_ns,
    ramp_step_permille,
    ramps,
)
from drivers.cia402.state_machine import (
    FAULT_RESET_BIT,
    HALT_BIT,
    QUICK_STOP_ENDS_DISABLED,
    STATE_STATUSWORD,
    TRANSITIONS,
    Command,
    DriveState,
    Statusword,
    command_of,
)
from drivers.scale import PositionScale

#: Transitions whose state change waits for the end of a torque ramp, and their option object.
DEFERRED_BY_OPTION: dict[int, int] = {
    5: Obj.DISABLE_OPERATION_OPTION,
    8: Obj.SHUTDOWN_OPTION,
}
DEFERRED_OPTIONS = frozenset(DEFERRED_BY_OPTION.values())


class DrivePlant(Protocol):
    """What the drive measures and actuates (provided by the runtime/emulator)."""

    def motor_position_rad(self) -> float: ...  # θ, rad

    def motor_velocity_rad_s(self) -> float: ...  # θ̇, rad/s

    def current_permille(self) -> float: ...  # measured motor current, ‰ of rated

    def set_target_torque_permille(self, permille: float) -> None: ...  # limited command


class EmulatedDrive(DeviceNode):
    """The SEA drive as a CiA 402 device on the bus (frames in, frames out)."""

    def __init__(
        self,
        plant: DrivePlant,
        node_id: int = DEFAULT_NODE_ID,
        *,
        increments_per_rev: int = DEFAULT_INCREMENTS_PER_REV,
        rated_torque_mnm: int | None = None,
    ) -> None:
        self.plant = plant
        self.scale = PositionScale(increments_per_rev)  # 0x608F, fixed
        self.rated_torque_mnm = rated_torque_mnm  # 0x6076 after a reset; None: the EDS default
        self._ramp: TorqueRamp | None = None  # a stop reaction in progress
        self._halted = False  # controlword bit 8
        self.state = DriveState.SWITCH_ON_DISABLED
        self.applied_torque_permille = 0.0  # last value handed to the plant
        self._last_controlword = 0
        self._latched: tuple[int, int] | None = None  # (controlword, target torque) from RPDO
        self._limited = False
        self._fault_causes: set[int] = set()
        self._injected: set[int] = set()
        super().__init__(node_id, load_od(node_id))

    @property
    def powering(self) -> bool:
        """The drive powers the motor: OPERATION ENABLED, QUICK STOP ACTIVE, or a stop ramp."""
        powered_states = (DriveState.OPERATION_ENABLED, DriveState.QUICK_STOP_ACTIVE)
        return self.state in powered_states or self._ramp is not None

    # --- hooks: reset, NMT, SYNC ------------------------------------------------------------

    def _on_reset(self) -> None:
        self.store.set(Obj.POSITION_ENCODER_RESOLUTION, 1, self.scale.increments_per_rev)
        self.store.set(Obj.POSITION_ENCODER_RESOLUTION, 2, 1)
        if self.rated_torque_mnm is not None:
            self.store.set(Obj.RATED_TORQUE, 0, self.rated_torque_mnm)
        self.state = DriveState.SWITCH_ON_DISABLED  # power-on self test is instant (0, 1)
        self._last_controlword = 0
        self._ramp = None
        self._halted = False
        self._latched = None
        self._fault_causes.clear()
        self._injected.clear()
        self._publish()

    def _on_nmt_change(self, old: NmtState, new: NmtState) -> None:
        if new is not NmtState.OPERATIONAL:
            self._latched = None
        self._publish()  # torque 0 unless operational (also when powered off)

    def _latch(self, slot: int, values: tuple[int, ...]) -> None:
        controlword, torque = values
        self._latched = (controlword, torque)

    def _apply_sync(self, operational: bool) -> None:
        self._advance(sync=True)
        if operational and self._latched is not None:
            controlword, torque = self._latched
            self._latched = None
            self.store.set(Obj.TARGET_TORQUE, 0, torque)
            self.store.set(Obj.CONTROLWORD, 0, controlword)
            self._apply_controlword(controlword)
        self._publish()

    def _sample(self, slot: int) -> tuple[int, ...]:
        plant = self.plant
        if slot == 0:
            current = saturate_i16(plant.current_permille())
            position = wrap_i32(self.scale.counts(plant.motor_position_rad()))
            self.store.set(Obj.CURRENT_ACTUAL, 0, current)
            self.store.set(Obj.TORQUE_ACTUAL, 0, current)  # 1 ‰ torque = 1 ‰ current
            self.store.set(Obj.POSITION_ACTUAL, 0, position)
            return (self.store.get_int(Obj.STATUSWORD), current, position)
        velocity = saturate_i32(self.scale.counts(plant.motor_velocity_rad_s()))
        self.store.set(Obj.VELOCITY_ACTUAL, 0, velocity)
        return (velocity,)

    def _on_tick(self, t_ns: int) -> None:
        if self._advance(sync=False):
            self._publish()

    # --- hooks: faults ----------------------------------------------------------------------

    def _on_fault(self, error_code: int) -> None:
        self._injected.add(error_code)
        self._enter_fault(error_code)

    def _on_heartbeat_lost(self, node_ids: list[int]) -> None:
        option = self.store.get_int(Obj.ABORT_CONNECTION_OPTION)
        if option == AbortConnectionOption.FAULT:
            self._enter_fault(ErrorCode.HEARTBEAT)
        elif option == AbortConnectionOption.DISABLE_VOLTAGE:
            self._command(Command.DISABLE_VOLTAGE)
        elif option == AbortConnectionOption.QUICK_STOP:
            self._command(Command.QUICK_STOP)
        if (Obj.ERROR_BEHAVIOUR, 1) in self.store and self.nmt_state is NmtState.OPERATIONAL:
            behaviour = self.store.get_int(Obj.ERROR_BEHAVIOUR, 1)
            if behaviour == ErrorBehaviour.PRE_OPERATIONAL:
                self._set_nmt(NmtState.PRE_OPERATIONAL)
            elif behaviour == ErrorBehaviour.STOPPED:
                self._set_nmt(NmtState.STOPPED)
        self._publish()

    def _enter_fault(self, error_code: int) -> None:
        self._fault_causes.add(error_code)
        if self.state not in (DriveState.FAULT, DriveState.FAULT_REACTION_ACTIVE):
            self.state = DriveState.FAULT_REACTION_ACTIVE  # transition 13
            self._start_ramp(Obj.FAULT_REACTION_OPTION, DriveState.FAULT)
        self._publish()

    # --- SDO writes of profile objects ------------------------------------------------------

    def _on_object_write(self, index: int, subindex: int, value: Value) -> None:
        if not isinstance(value, int):
            return
        if index == Obj.MODES_OF_OPERATION:
            if value not in SUPPORTED_MODES:
                raise SdoAborted(AbortCode.INVALID_VALUE, index, subindex)
            self.store.set(Obj.MODES_OF_OPERATION_DISPLAY, 0, value)
        elif index == Obj.CONTROLWORD:
            self._apply_controlword(value)
        self._publish()

    # --- state machine ----------------------------------------------------------------------

    def _apply_controlword(self, controlword: int) -> None:
        previous, self._last_controlword = self._last_controlword, controlword
        if self.state is DriveState.FAULT:
            if controlword & FAULT_RESET_BIT and not previous & FAULT_RESET_BIT:
                self._fault_reset()
            return
        if controlword == previous or controlword & FAULT_RESET_BIT:
            return
        self._set_halt(bool(controlword & HALT_BIT))
        self._command(command_of(controlword))

    def _command(self, command: Command) -> None:
        step = TRANSITIONS.get((self.state, command))
        if step is None:
            return
        new_state, transition = step
        quick_stop_option = self.store.get_int(Obj.QUICK_STOP_OPTION)
        if transition == 16 and quick_stop_option in QUICK_STOP_ENDS_DISABLED:
            return
        option_object = DEFERRED_BY_OPTION.get(transition)
        if option_object is not None:  # 5, 8: the state changes at the end of the ramp
            if self._ramp is None or self._ramp.end_state is not new_state:
                self._start_ramp(option_object, new_state)
            return
        self._ramp = None
        self.state = new_state
        if transition == 11:
            end = DriveState.SWITCH_ON_DISABLED if quick_stop_option < 5 else None
            self._start_ramp(Obj.QUICK_STOP_OPTION, end)

    def _set_halt(self, halted: bool) -> None:
        """Controlword bit 8 in OPERATION ENABLED: ramp per 0x605D; cleared: follow 0x6071."""
        was, self._halted = self._halted, halted
        if self.state is not DriveState.OPERATION_ENABLED or halted is was:
            return
        if halted and self._ramp is None:
            self._start_ramp(Obj.HALT_OPTION, None)
        elif not halted and self._ramp is not None and self._ramp.end_state is None:
            self._ramp = None

    def _start_ramp(self, option_object: int, end_state: DriveState | None) -> None:
        """Start the reaction of ``option_object`` from the torque applied now (or none)."""
        torque = self.applied_torque_permille
        option = self.store.get_int(option_object)
        if not torque or not ramps(option_object, option):
            self._ramp = None
            if end_state is not None and option_object in DEFERRED_OPTIONS:
                self.state = end_state  # disable drive function: at once
            return
        step = ramp_step_permille(
            self.store.get_int(Obj.TORQUE_SLOPE), self.store.get_int(Obj.CYCLE_PERIOD)
        )
        self._ramp = TorqueRamp(torque, step, end_state)
        self._step_ramp()

    def _step_ramp(self, steps: int = 1) -> bool:
        """Ramp steps; at zero the ramp ends in its state. True (torque changed) if it ran."""
        ramp = self._ramp
        if ramp is None:
            return False
        ramp.stepped_ns = self._now_ns
        if any(ramp.step() for _ in range(steps)):
            self._ramp = None
            if ramp.end_state is not None:
                self.state = ramp.end_state
        return True

    def _fault_reset(self) -> None:
        for code in sorted(self._injected):
            self._clear_error(code)
        self._injected.clear()
        self._fault_causes = {code for code in self._fault_causes if code in self.active_errors}
        if not self._fault_causes:
            self.state = DriveState.SWITCH_ON_DISABLED  # transition 15

    def _advance(self, sync: bool) -> bool:
        """Automatic transitions (14, end of quick stop) and ramp steps (at SYNC, on the
        drive's clock without SYNCs, at once when not operational); True if anything changed."""
        ramp = self._ramp
        if ramp is not None:
            if self.nmt_state is not NmtState.OPERATIONAL or not self.powered:
                ramp.torque_permille = 0.0  # no torque outside operational: ramp done
            elif not sync:  # no SYNC for SYNC_LOST_CYCLES periods: the drive's own clock
                period_ns = cycle_ns(self.store.get_int(Obj.CYCLE_PERIOD))
                elapsed = (self._now_ns - ramp.stepped_ns) // period_ns
                return elapsed >= SYNC_LOST_CYCLES and self._step_ramp(elapsed)
            return self._step_ramp()
        if self.state is DriveState.FAULT_REACTION_ACTIVE:
            self.state = DriveState.FAULT
            return True
        quick_stop_option = self.store.get_int(Obj.QUICK_STOP_OPTION)
        if self.state is DriveState.QUICK_STOP_ACTIVE and (
            quick_stop_option in QUICK_STOP_ENDS_DISABLED
        ):
            self.state = DriveState.SWITCH_ON_DISABLED
            return True
        return False

    # --- outputs ----------------------------------------------------------------------------

    def _torque_command(self) -> float:
        self._limited = False
        live = (
            self.powered
            and self.nmt_state is NmtState.OPERATIONAL
            and self.store.get_int(Obj.MODES_OF_OPERATION_DISPLAY) == MODE_CST
        )
        if not live:
            return 0.0
        if self._ramp is not None:
            return self._ramp.torque_permille
        if self.state is not DriveState.OPERATION_ENABLED or self._halted:
            return 0.0
        target = self.store.get_int(Obj.TARGET_TORQUE)
        limit = min(self.store.get_int(Obj.MAX_TORQUE), self.store.get_int(Obj.MAX_CURRENT))
        self._limited = abs(target) > limit
        return float(max(-limit, min(limit, target)))

    def _publish(self) -> None:
        """Hand the torque to the plant and refresh the statusword object."""
        torque = self._torque_command()
        self.plant.set_target_torque_permille(torque)
        self.applied_torque_permille = torque
        word = STATE_STATUSWORD[self.state] | Statusword.REMOTE
        if self._limited:
            word |= Statusword.INTERNAL_LIMIT_ACTIVE
        if torque or (
            self.state is DriveState.OPERATION_ENABLED
            and self.store.get_int(Obj.MODES_OF_OPERATION_DISPLAY) == MODE_CST
        ):
            word |= Statusword.DRIVE_FOLLOWS_COMMAND
        self.store.set(Obj.STATUSWORD, 0, int(word))
