"""Emergency error codes (CiA 301 Table 21, CiA 402 §8.5 / Annex) and the error register.

Lookup is exact first, then by error class (``code & 0xFF00``, then ``code & 0xF000``), so a
device-specific sub-code still gets a readable name.
"""

from __future__ import annotations

from enum import IntEnum, IntFlag


class ErrorCode(IntEnum):
    """Error codes the sea-hil devices raise or the host names explicitly."""

    NO_ERROR = 0x0000
    GENERIC = 0x1000
    CONTINUOUS_OVER_CURRENT = 0x2310
    SHORT_CIRCUIT = 0x2320
    DC_LINK_OVER_VOLTAGE = 0x3210
    DC_LINK_UNDER_VOLTAGE = 0x3220
    EXCESS_TEMPERATURE_DEVICE = 0x4210
    EXCESS_TEMPERATURE_DRIVE = 0x4310
    DATA_STORAGE = 0x5530
    SENSOR = 0x7300
    HEARTBEAT = 0x8130
    PDO_LENGTH = 0x8210
    PDO_LENGTH_EXCEEDED = 0x8220
    FOLLOWING_ERROR = 0x8611
    MANUFACTURER = 0xFF00


#: Names of error codes and error classes.
ERROR_CODE_NAMES: dict[int, str] = {
    0x0000: "error reset / no error",
    0x1000: "generic error",
    0x2000: "current",
    0x2100: "current, device input side",
    0x2200: "current inside the device",
    0x2300: "current, device output side",
    0x2310: "continuous over current",
    0x2320: "short circuit / earth leakage",
    0x3000: "voltage",
    0x3100: "mains voltage",
    0x3200: "voltage inside the device",
    0x3210: "DC link over-voltage",
    0x3220: "DC link under-voltage",
    0x3300: "output voltage",
    0x4000: "temperature",
    0x4100: "ambient temperature",
    0x4200: "device temperature",
    0x4210: "excess temperature device",
    0x4300: "drive temperature",
    0x4310: "excess temperature drive",
    0x5000: "device hardware",
    0x5500: "data storage",
    0x5530: "data storage error (non-volatile memory)",
    0x6000: "device software",
    0x6100: "internal software",
    0x6200: "user software",
    0x6300: "data set",
    0x6320: "parameter error",
    0x7000: "additional modules",
    0x7100: "power",
    0x7300: "sensor",
    0x7305: "incremental sensor 1 fault",
    0x8000: "monitoring",
    0x8100: "communication",
    0x8110: "CAN overrun (objects lost)",
    0x8120: "CAN in error passive mode",
    0x8130: "heartbeat/life guard error",
    0x8140: "recovered from bus off",
    0x8150: "CAN-ID collision",
    0x8200: "protocol error",
    0x8210: "PDO not processed due to length error",
    0x8220: "PDO length exceeded",
    0x8600: "positioning controller",
    0x8611: "following error",
    0x9000: "external error",
    0xF000: "additional functions",
    0xFF00: "manufacturer specific",
}


class ErrorRegister(IntFlag):
    """Bits of the error register 0x1001 (CiA 301 §7.5.2.2)."""

    GENERIC = 0x01
    CURRENT = 0x02
    VOLTAGE = 0x04
    TEMPERATURE = 0x08
    COMMUNICATION = 0x10
    DEVICE_PROFILE = 0x20
    MANUFACTURER = 0x80


def error_name(code: int) -> str:
    """Readable name of an EMCY error code, falling back to its class."""
    for key in (code, code & 0xFF00, code & 0xF000):
        name = ERROR_CODE_NAMES.get(key)
        if name is not None:
            return name if key == code else f"{name} (0x{code:04X})"
    return f"unknown error 0x{code:04X}"


def error_register_bits(code: int) -> ErrorRegister:
    """Error register bits a device sets while ``code`` is active (generic bit always)."""
    if code == 0:
        return ErrorRegister(0)
    bits = ErrorRegister.GENERIC
    group = code & 0xF000
    if group == 0x2000:
        bits |= ErrorRegister.CURRENT
    elif group == 0x3000:
        bits |= ErrorRegister.VOLTAGE
    elif group == 0x4000:
        bits |= ErrorRegister.TEMPERATURE
    elif code & 0xFF00 in (0x8100, 0x8200):
        bits |= ErrorRegister.COMMUNICATION
    elif group == 0xF000 and code & 0xFF00 == 0xFF00:
        bits |= ErrorRegister.MANUFACTURER
    elif group in (0x7000, 0x8000):
        bits |= ErrorRegister.DEVICE_PROFILE
    return bits
