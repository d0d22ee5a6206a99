"""The one rule that sorts a received frame for a host or an emulated node (never raises).

Every frame lands in one bucket of :class:`RxStats`: an error frame in ``bus_errors``; a frame
no handler takes in ``unknown`` (it carries this node's id) or ``foreign``; a remote frame to a
handled COB-ID in ``malformed``; otherwise the handler says ``accepted`` or ``malformed``. A
handler that raises is a bug: counted in ``internal_errors``, the 1 kHz loop kept alive.
"""

from __future__ import annotations

from collections.abc import Callable

import can

from drivers.cia301.rx_stats import RxStats

#: Takes a frame's payload and arrival time (ns); True if it used the frame.
Handler = Callable[[bytes | bytearray, int], bool]


def route(
    msg: can.Message,
    t_ns: int,
    stats: RxStats,
    node_id: int,
    handler_for: Callable[[int], Handler | None],
) -> None:
    """Hand ``msg`` (arrived at ``t_ns``) to ``handler_for(cob_id)`` and count the outcome."""
    try:
        if msg.is_error_frame:
            stats.bus_errors += 1
            return
        cob = msg.arbitration_id
        handler = None if msg.is_extended_id else handler_for(cob)
        if handler is None:
            if not msg.is_extended_id and cob & 0x7F == node_id and cob <= 0x7FF:
                stats.unknown += 1
            else:
                stats.foreign += 1
        elif msg.is_remote_frame:
            stats.malformed += 1
        elif handler(msg.data, t_ns):
            stats.accepted += 1
        else:
            stats.malformed += 1
    except Exception:  # a decoder bug must not stop the 1 kHz loop; it is counted
        stats.internal_errors += 1
