"""CiA 402 drive state machine as tables (CiA 402-2 §8.1): statusword, controlword, transitions.

Both sides use these tables: the emulated drive turns controlwords into states
(:data:`TRANSITIONS`), the host chooses the controlword that moves the drive one transition
toward a target (:data:`HOST_CONTROLWORD`).
"""

from __future__ import annotations

from enum import Enum, IntEnum, IntFlag


class DriveState(Enum):
    """States of the CiA 402 power state machine (plus UNKNOWN for an undecodable word)."""

    NOT_READY_TO_SWITCH_ON = "NOT READY TO SWITCH ON"
    SWITCH_ON_DISABLED = "SWITCH ON DISABLED"
    READY_TO_SWITCH_ON = "READY TO SWITCH ON"
    SWITCHED_ON = "SWITCHED ON"
    OPERATION_ENABLED = "OPERATION ENABLED"
    QUICK_STOP_ACTIVE = "QUICK STOP ACTIVE"
    FAULT_REACTION_ACTIVE = "FAULT REACTION ACTIVE"
    FAULT = "FAULT"
    UNKNOWN = "UNKNOWN"


class Statusword(IntFlag):
    """Bits of the statusword 0x6041."""

    READY_TO_SWITCH_ON = 0x0001
    SWITCHED_ON = 0x0002
    OPERATION_ENABLED = 0x0004
    FAULT = 0x0008
    VOLTAGE_ENABLED = 0x0010
    QUICK_STOP = 0x0020  # 0 = quick stop active
    SWITCH_ON_DISABLED = 0x0040
    WARNING = 0x0080
    REMOTE = 0x0200  # controlword is processed
    TARGET_REACHED = 0x0400
    INTERNAL_LIMIT_ACTIVE = 0x0800  # target torque clamped (0x6073)
    DRIVE_FOLLOWS_COMMAND = 0x1000  # cyclic synchronous modes: target torque is used


#: ``(mask, value, state)``: the statusword decoding table of CiA 402.
STATUSWORD_PATTERNS: tuple[tuple[int, int, DriveState], ...] = (
    (0x004F, 0x0000, DriveState.NOT_READY_TO_SWITCH_ON),
    (0x004F, 0x0040, DriveState.SWITCH_ON_DISABLED),
    (0x006F, 0x0021, DriveState.READY_TO_SWITCH_ON),
    (0x006F, 0x0023, DriveState.SWITCHED_ON),
    (0x006F, 0x0027, DriveState.OPERATION_ENABLED),
    (0x006F, 0x0007, DriveState.QUICK_STOP_ACTIVE),
    (0x004F, 0x000F, DriveState.FAULT_REACTION_ACTIVE),
    (0x004F, 0x0008, DriveState.FAULT),
)

#: Statusword state bits the emulated drive reports in each state (profile bits added apart).
STATE_STATUSWORD: dict[DriveState, int] = {
    DriveState.NOT_READY_TO_SWITCH_ON: 0x0000,
    DriveState.SWITCH_ON_DISABLED: 0x0040,
    DriveState.READY_TO_SWITCH_ON: 0x0031,
    DriveState.SWITCHED_ON: 0x0033,
    DriveState.OPERATION_ENABLED: 0x0037,
    DriveState.QUICK_STOP_ACTIVE: 0x0017,
    DriveState.FAULT_REACTION_ACTIVE: 0x001F,
    DriveState.FAULT: 0x0008,
}


def state_of(statusword: int) -> DriveState:
    """Drive state encoded in a statusword."""
    for mask, value, state in STATUSWORD_PATTERNS:
        if statusword & mask == value:
            return state
    return DriveState.UNKNOWN


class Controlword(IntEnum):
    """Controlword 0x6040 values of the device control commands."""

    DISABLE_VOLTAGE = 0x0000
    QUICK_STOP = 0x0002
    SHUTDOWN = 0x0006
    SWITCH_ON = 0x0007  # also "disable operation" from OPERATION ENABLED
    ENABLE_OPERATION = 0x000F
    FAULT_RESET = 0x0080  # acts on the rising edge of bit 7


FAULT_RESET_BIT = 0x0080
HALT_BIT = 0x0100  # controlword bit 8: halt (reaction 0x605D), in OPERATION ENABLED


class Command(Enum):
    """Device control command decoded from controlword bits 0..3 (bit 7 = 0)."""

    DISABLE_VOLTAGE = "disable voltage"  # xxxx xx0x
    QUICK_STOP = "quick stop"  # xxxx x01x
    SHUTDOWN = "shutdown"  # xxxx x110
    SWITCH_ON = "switch on / disable operation"  # xxxx 0111
    ENABLE_OPERATION = "enable operation"  # xxxx 1111


def command_of(controlword: int) -> Command:
    """Device control command of a controlword (fault reset, bit 7, is handled apart)."""
    if not controlword & 0x0002:
        return Command.DISABLE_VOLTAGE
    if not controlword & 0x0004:
        return Command.QUICK_STOP
    if not controlword & 0x0001:
        return Command.SHUTDOWN
    if not controlword & 0x0008:
        return Command.SWITCH_ON
    return Command.ENABLE_OPERATION


S = DriveState
#: ``(state, command) -> (next state, CiA 402 transition number)``. Fault reset (15) is a
#: rising edge of bit 7 in FAULT; 0, 1, 13, 14 and the automatic end of a quick stop (12)
#: are not commanded. READY TO SWITCH ON + enable operation goes straight through SWITCHED
#: ON (3 and 4 in one evaluation), which CiA 402 allows.
TRANSITIONS: dict[tuple[DriveState, Command], tuple[DriveState, int]] = {
    (S.SWITCH_ON_DISABLED, Command.SHUTDOWN): (S.READY_TO_SWITCH_ON, 2),
    (S.READY_TO_SWITCH_ON, Command.SWITCH_ON): (S.SWITCHED_ON, 3),
    (S.READY_TO_SWITCH_ON, Command.ENABLE_OPERATION): (S.OPERATION_ENABLED, 4),
    (S.SWITCHED_ON, Command.ENABLE_OPERATION): (S.OPERATION_ENABLED, 4),
    (S.OPERATION_ENABLED, Command.SWITCH_ON): (S.SWITCHED_ON, 5),
    (S.SWITCHED_ON, Command.SHUTDOWN): (S.READY_TO_SWITCH_ON, 6),
    (S.READY_TO_SWITCH_ON, Command.DISABLE_VOLTAGE): (S.SWITCH_ON_DISABLED, 7),
    (S.READY_TO_SWITCH_ON, Command.QUICK_STOP): (S.SWITCH_ON_DISABLED, 7),
    (S.OPERATION_ENABLED, Command.SHUTDOWN): (S.READY_TO_SWITCH_ON, 8),
    (S.OPERATION_ENABLED, Command.DISABLE_VOLTAGE): (S.SWITCH_ON_DISABLED, 9),
    (S.SWITCHED_ON, Command.DISABLE_VOLTAGE): (S.SWITCH_ON_DISABLED, 10),
    (S.SWITCHED_ON, Command.QUICK_STOP): (S.SWITCH_ON_DISABLED, 10),
    (S.OPERATION_ENABLED, Command.QUICK_STOP): (S.QUICK_STOP_ACTIVE, 11),
    (S.QUICK_STOP_ACTIVE, Command.DISABLE_VOLTAGE): (S.SWITCH_ON_DISABLED, 12),
    (S.QUICK_STOP_ACTIVE, Command.ENABLE_OPERATION): (S.OPERATION_ENABLED, 16),
}

#: Quick stop option codes (0x605A) that end QUICK STOP ACTIVE by themselves in SWITCH ON
#: DISABLED (0..4); 5..8 stay in QUICK STOP ACTIVE and allow transition 16.
QUICK_STOP_ENDS_DISABLED = frozenset(range(5))


class DriveTarget(Enum):
    """What the host wants the drive to be."""

    DISABLED = "disabled"  # SWITCH ON DISABLED
    ENABLED = "enabled"  # OPERATION ENABLED
    QUICK_STOP = "quick stop"  # QUICK STOP ACTIVE (or SWITCH ON DISABLED if not enabled)
    FAULT_RESET = "fault reset"  # leave FAULT, then stay in SWITCH ON DISABLED


#: Controlword the host sends in ``state`` to move toward ``target``, one transition per cycle.
#: Re-enabling after a quick stop goes through SWITCH ON DISABLED (never transition 16), and
#: a fault is never reset unless FAULT_RESET is requested (edge handled by the host).
_TO_ENABLED: dict[DriveState, int] = {
    S.SWITCH_ON_DISABLED: Controlword.SHUTDOWN,
    S.READY_TO_SWITCH_ON: Controlword.SWITCH_ON,
    S.SWITCHED_ON: Controlword.ENABLE_OPERATION,
    S.OPERATION_ENABLED: Controlword.ENABLE_OPERATION,
}
HOST_CONTROLWORD: dict[DriveTarget, dict[DriveState, int]] = {
    DriveTarget.ENABLED: _TO_ENABLED,
    DriveTarget.DISABLED: {},
    DriveTarget.QUICK_STOP: {state: Controlword.QUICK_STOP for state in DriveState},
    DriveTarget.FAULT_RESET: {},
}
HOST_DEFAULT_CONTROLWORD = Controlword.DISABLE_VOLTAGE  # for any state not in the table

#: States in which a target counts as reached.
TARGET_REACHED: dict[DriveTarget, frozenset[DriveState]] = {
    DriveTarget.ENABLED: frozenset({S.OPERATION_ENABLED}),
    DriveTarget.DISABLED: frozenset({S.SWITCH_ON_DISABLED}),
    DriveTarget.QUICK_STOP: frozenset({S.QUICK_STOP_ACTIVE, S.SWITCH_ON_DISABLED}),
    DriveTarget.FAULT_RESET: frozenset({S.SWITCH_ON_DISABLED}),
}
