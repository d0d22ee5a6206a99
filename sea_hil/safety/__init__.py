"""Safety layer applied to every command before it reaches the drive (stdlib only)."""

from sea_hil.safety.guard import Guard, Health, SafeCommand, SafetyStatus
from sea_hil.safety.limiter import CurrentLimiter, LimitedCurrent
from sea_hil.safety.watchdog import TripReason, Watchdog

__all__ = [
    "CurrentLimiter",
    "Guard",
    "Health",
    "LimitedCurrent",
    "SafeCommand",
    "SafetyStatus",
    "TripReason",
    "Watchdog",
]
