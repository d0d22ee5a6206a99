"""``jitter=replay:PATH.mcap``: the wake-up errors of a recorded real-time run, into the plan.

The errors are ``/sea/timing``'s ``period_error_us`` of every cycle, in order (µs → ns); the
sample schedule (``sea_hil.sampling``) replays them cyclically, clipped to ±0.45·T. Stalls
of the recording (its skipped cycles) are not in the errors: add ``stall=`` items for them.
"""

from __future__ import annotations

from dataclasses import replace

from sea_hil.config import FaultsConfig
from sea_hil.errors import UsageError
from sea_hil.injection import Injection, InjectionPlan, Jitter
from sea_hil.record.errors import RecordError
from sea_hil.record.reader import read_messages


def wake_errors_ns(path: str) -> tuple[int, ...]:
    """The ``/sea/timing`` wake-up errors of the log at ``path``, ns. Raises UsageError when
    it cannot be read or has none."""
    try:
        errors = tuple(round(float(m.data["period_error_us"]) * 1e3)
                       for m in read_messages(path, "/sea/timing"))  # fmt: skip
    except (OSError, RecordError, KeyError, ValueError) as exc:
        raise UsageError(f"jitter=replay:{path}: cannot read its /sea/timing: {exc}") from exc
    if not errors:
        raise UsageError(f"jitter=replay:{path}: the log has no /sea/timing records "
                         "(record a real-time run with --out)")  # fmt: skip
    return errors


def read_replays(faults: FaultsConfig) -> None:
    """Read the errors of every ``jitter=replay:`` item into ``faults.plan`` (once)."""
    plan = faults.plan
    if not any(isinstance(f.value, Jitter) and f.value.distribution == "replay"
               for f in plan.items):  # fmt: skip
        return
    items: list[Injection] = []
    for f in plan.items:
        j = f.value
        if isinstance(j, Jitter) and j.distribution == "replay" and not j.errors_ns:
            f = replace(f, value=replace(j, errors_ns=wake_errors_ns(j.path)))
        items.append(f)
    # the plan is FaultsConfig's cached property: the resolved plan replaces the parsed one
    vars(faults)["plan"] = InjectionPlan(tuple(items), plan.seed)
