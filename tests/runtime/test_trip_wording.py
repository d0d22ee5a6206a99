"""One wording for a trip in every log: the run's events, /sea/events and ``fault_reason``."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from helpers import config, keep_records, traced_sim

from drivers.cia301.error_codes import ErrorCode
from sea_hil.cycle import parse_trip, trip_text
from sea_hil.record.cyclelog import CycleLogger
from sea_hil.record.events import EventKind
from sea_hil.runtime.emulator import PlantEmulator
from sea_hil.runtime.session import InProcessPair
from sea_hil.safety.watchdog import TripReason


@pytest.mark.parametrize("reason", list(TripReason))
def test_a_trip_reads_back_as_written(reason: TripReason) -> None:
    text = trip_text(reason, "detail: with a colon")
    assert text.startswith(f"safety fault: {reason.value}: ")
    assert parse_trip(text) == (reason, "detail: with a colon")


def test_older_logs_wording_still_parses() -> None:
    assert parse_trip("deflection_limit: 12.5° > 10°") == (
        TripReason.DEFLECTION_LIMIT, "12.5° > 10°"
    )
    assert parse_trip("wall contact") is None


def test_the_run_event_and_the_cycle_record_say_the_same(
    make_pair: Callable[..., InProcessPair],
) -> None:
    def inject(emu: PlantEmulator) -> None:
        if emu.stats.syncs == 100:
            emu.inject_fault(int(ErrorCode.CONTINUOUS_OVER_CURRENT))

    pair = make_pair(config(**{"scenario.duration_s": 0.3}))
    pair.emu.on_sync = inject
    records = keep_records(pair.node)
    res = pair.node.execute()
    tripped = next(r for r in records if r.fault_reason is not None)
    assert tripped.fault_reason in [e.text for e in res.events]
    assert res.fault is not None
    assert tripped.fault_reason == trip_text(res.fault.reason, res.fault.detail)


def test_the_offline_recorder_words_it_the_same() -> None:
    """``record_sim`` logs through the same CycleLogger: the sim's trip event is its record's
    ``fault_reason``, once."""
    result = traced_sim(config(**{"safety.max_deflection_deg": 4.0, "scenario.duration_s": 0.8}))
    log = CycleLogger(None)
    for r in result.records:
        log.cycle_events(r)
    tripped = next(r for r in result.records if r.fault_reason is not None)
    trips = [e for e in log.events if e.text.startswith("safety fault")]
    assert [e.text for e in trips] == [tripped.fault_reason]
    assert trips[0].kind is EventKind.TRIP and trips[0].values["cycle"] == tripped.cycle
