"""Bus statistics: frames by direction, estimated bus load, errors."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


def frame_bits(dlc: int) -> int:
    """Worst-case bits on the wire of a classic base-format frame with ``dlc`` data bytes.

    44 bits of frame + 8·dlc of data, plus bit stuffing over the 34 + 8·dlc stuffable bits,
    plus 3 bits of interframe space: 50 for a SYNC, 135 for 8 bytes (ARCHITECTURE.md, "CAN
    object map", bus load).
    """
    return 47 + 8 * dlc + (34 + 8 * dlc - 1) // 4


@dataclass
class BusStats:
    bitrate: int
    frames_tx: int = 0
    frames_rx: int = 0
    bits: int = 0
    send_errors: int = 0
    send_retries: int = 0

    def tx(self, dlc: int) -> None:
        self.frames_tx += 1
        self.bits += frame_bits(dlc)

    def rx(self, dlc: int) -> None:
        self.frames_rx += 1
        self.bits += frame_bits(dlc)

    def summary(self, duration_s: float, rx_malformed: int, rx_unknown: int) -> dict[str, Any]:
        load = 100.0 * self.bits / (self.bitrate * duration_s) if duration_s > 0 else 0.0
        return {
            "frames_tx": self.frames_tx,
            "frames_rx": self.frames_rx,
            "bus_load_pct": round(load, 2),
            "bitrate": self.bitrate,
            "send_errors": self.send_errors,
            "send_retries": self.send_retries,
            "rx_malformed": rx_malformed,
            "rx_unknown": rx_unknown,
        }
