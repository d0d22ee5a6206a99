"""The recorder's one exception.

::

    SeaHilError
    └── RecordError(OSError)   an MCAP log cannot be written or read

It lives here rather than in ``sea_hil.errors`` so that the record layer stays
self-contained; it is still a ``SeaHilError`` and an ``OSError``.
"""

from __future__ import annotations

from sea_hil.errors import SeaHilError


class RecordError(SeaHilError, OSError):
    """An MCAP log cannot be created, written, finished or read (the message names the file)."""
