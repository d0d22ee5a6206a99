"""Print every frame on a python-can bus in ``candump -L`` format until SIGTERM.

Usage: python listen.py INTERFACE CHANNEL. Used by the two-process tests where there is no
``candump`` (udp_multicast). Two lines go to stderr: ``ready`` once the bus is open, the
multicast group joined and the receive buffer enlarged (nothing sent after it is missed), and
``dropped N`` at exit: datagrams the kernel discarded because the receive buffer was full.

Why the buffer: a lockstep run sends ~1200 frames in well under a second, and the default
buffer (net.core.rmem_default, 208 KiB) holds ~300 udp_multicast datagrams on lo. A listener
not scheduled for a fraction of a second on a loaded machine loses the rest of the burst,
which ends with the NMT stops the tests wait for. 64 MiB holds every frame of any test here.
"""

from __future__ import annotations

import signal
import socket
import struct
import sys

import can

RCVBUF_BYTES = 64 << 20
SO_RCVBUFFORCE = 33  # Linux: like SO_RCVBUF but above net.core.rmem_max (CAP_NET_ADMIN)
SO_MEMINFO = 55  # Linux: u32[SK_MEMINFO_VARS] of socket memory counters
SK_MEMINFO_VARS, SK_MEMINFO_DROPS = 9, 8


def enlarge_receive_buffer(sock: socket.socket) -> None:
    """As root (the tests' netns) force the size; otherwise take what rmem_max allows."""
    try:
        sock.setsockopt(socket.SOL_SOCKET, SO_RCVBUFFORCE, RCVBUF_BYTES)
    except PermissionError:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)


def drops(sock: socket.socket) -> int:
    """Datagrams the kernel dropped on this socket (receive buffer full)."""
    raw = sock.getsockopt(socket.SOL_SOCKET, SO_MEMINFO, 4 * SK_MEMINFO_VARS)
    return int(struct.unpack(f"{SK_MEMINFO_VARS}I", raw)[SK_MEMINFO_DROPS])


def main() -> None:
    interface, channel = sys.argv[1], sys.argv[2]
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    bus = can.Bus(interface=interface, channel=channel, receive_own_messages=False)
    # a second handle on the bus's socket (dup'd fd): socket options are the socket's own
    sock = socket.fromfd(bus.fileno(), socket.AF_INET, socket.SOCK_DGRAM)
    enlarge_receive_buffer(sock)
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
        print(f"dropped {drops(sock)}", file=sys.stderr, flush=True)
        sock.close()
        bus.shutdown()


if __name__ == "__main__":
    main()
