"""In-process controller + emulator pairs on a virtual bus (lockstep, one thread)."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator
from typing import Any

import pytest

from sea_hil.config import Config
from sea_hil.runtime.session import InProcessPair, in_process_pair

_names = itertools.count()




@pytest.fixture
def make_pair() -> Iterator[Callable[..., InProcessPair]]:
    """``session.in_process_pair`` on a fresh channel, shut down after the test."""
    pairs: list[InProcessPair] = []

    def make(cfg: Config, **kwargs: Any) -> InProcessPair:
        pair = in_process_pair(cfg, f"rt-test-{next(_names)}", **kwargs)
        pairs.append(pair)
        return pair

    yield make
    for p in pairs:
        p.shutdown()
