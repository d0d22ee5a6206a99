"""Print every frame on a python-can bus in ``candump -L`` format until SIGTERM.

Usage: python listen.py INTERFACE CHANNEL. The first line, ``ready``, goes to stderr once the
bus is open. Used by the two-process tests where there is no ``candump`` (udp_multicast).
"""

from __future__ import annotations

import signal
import sys

import can


def main() -> None:
    interface, channel = sys.argv[1], sys.argv[2]
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    bus = can.Bus(interface=interface, channel=channel, receive_own_messages=False)
    print("ready", file=sys.stderr, flush=True)
    try:
        while not stop:
            msg = bus.recv(timeout=0.05)
            if msg is None:
                continue
            ident = (
                f"{msg.arbitration_id:08X}" if msg.is_extended_id else f"{msg.arbitration_id:03X}"
            )
            print(
                f"({msg.timestamp:.6f}) {channel} {ident}#{bytes(msg.data).hex().upper()}",
                flush=True,
            )
    finally:
        bus.shutdown()


if __name__ == "__main__":
    main()
