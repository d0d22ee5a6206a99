"""Suite-wide fixtures: fail any test that leaks a thread; in CI, a skipped vcan test fails.

``SEA_HIL_REQUIRE_VCAN=1`` (set by tools/test.sh for the vcan tier) turns the skip of any test
marked ``vcan`` into a failure, so CI cannot pass with the real-SocketCAN tier switched off.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Iterator

import pytest


@pytest.fixture(autouse=True)
def no_leaked_threads() -> Iterator[None]:
    before = set(threading.enumerate())
    yield
    deadline = time.monotonic() + 2.0
    while True:
        leaked = [t for t in threading.enumerate() if t not in before and t.is_alive()]
        if not leaked or time.monotonic() > deadline:
            break
        time.sleep(0.01)
    assert not leaked, f"test leaked threads: {[t.name for t in leaked]}"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Iterator[None]:
    outcome = yield
    report = outcome.get_result()  # type: ignore[attr-defined]
    if (
        report.skipped
        and os.environ.get("SEA_HIL_REQUIRE_VCAN") == "1"
        and item.get_closest_marker("vcan") is not None
    ):
        report.outcome = "failed"
        report.longrepr = f"vcan tier required (SEA_HIL_REQUIRE_VCAN=1), but: {report.longrepr}"
