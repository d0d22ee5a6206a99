"""A private network namespace for the two-process parts (root, iproute2)."""

from __future__ import annotations

import contextlib
import itertools
import os
import subprocess
from collections.abc import Iterator

_names = itertools.count()


@contextlib.contextmanager
def netns() -> Iterator[str]:
    """A private network namespace with only ``lo`` and a multicast route on it."""
    name = f"seahil-bench-{os.getpid()}-{next(_names)}"
    subprocess.run(["ip", "netns", "add", name], check=True)
    try:
        subprocess.run(["ip", "-n", name, "link", "set", "lo", "up"], check=True)
        subprocess.run(["ip", "-n", name, "route", "add", "239.0.0.0/8", "dev", "lo"], check=True)
        yield name
    finally:
        subprocess.run(["ip", "netns", "del", name], check=False)
