"""Fixtures of the record tests: fail any test that leaks a recorder thread."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import pytest


@pytest.fixture(autouse=True)
def no_leaked_recorder_thread() -> Iterator[None]:
    before = set(threading.enumerate())
    yield
    leaked = [
        t
        for t in threading.enumerate()
        if t not in before and t.name == "sea-hil-recorder" and t.is_alive()
    ]
    assert not leaked, f"recorder thread(s) left running: {leaked}"
