"""The fault matrix: every fault the bench can meet, over the full CAN stack (in process,
virtual bus, lockstep, fake wall clock), ends in its expected state within its bound, with
the current within its limit and an MCAP log that lost nothing up to the end."""

from __future__ import annotations

from pathlib import Path

import pytest

from sea_hil.safety.watchdog import TripReason
from tools.fault_matrix import MATRIX, MatrixCase, run_case


@pytest.mark.parametrize("case", MATRIX, ids=[c.name for c in MATRIX])
def test_fault_ends_in_its_expected_state(case: MatrixCase, tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    r = run_case(case, f"matrix-{MATRIX.index(case)}", str(path))
    assert r.ok, (r.exit_reason, r.reason, r.detail, r.reaction_cycles, r.peak_current_permille)
    assert r.peak_current_permille <= r.current_limit_permille  # on every cycle
    # the log: every cycle 0..n−1 once and in order, up to and after the fault
    assert r.log_cycles_continuous is True
    assert r.log_events is not None
    if case.expect == "completed":
        assert r.exit_reason == "completed" and r.cycles == 1000
        assert not any(e.startswith("safety fault") for e in r.log_events)
    else:
        reason = TripReason[case.expect]
        assert any(e.startswith(f"safety fault: {reason.value}") for e in r.log_events)
        # after the latch: zero current and quick stop on every cycle
        k = r.latched_cycle
        assert k is not None
        assert r.quiet_after_latch
    if "collision" not in case.name and not case.spec.startswith(("wall", "freeze")):
        assert r.collisions == 0, "a fault that is no contact must not read as one"


def test_named_reactions() -> None:
    """The specifics the table cannot show: the EMCY's name, the failing send, the limits."""
    by = {c.name: c for c in MATRIX}
    r = run_case(by["drive fault EMCY 0x2310"], "matrix-named-emcy")
    assert "continuous over current" in r.detail
    r = run_case(by["TX queue full 10 ms"], "matrix-named-enobufs")
    assert "No buffer space" in r.detail and "0x080" in r.detail
    assert r.send_errors >= 3 and r.send_retries >= 6
    r = run_case(by["ENOBUFS on 5 % of sends"], "matrix-named-retries")
    assert r.send_retries > 50 and r.send_errors == 0  # retried within the cycle
    r = run_case(by["wall at 45°, K_e = 5000"], "matrix-named-wall")
    assert r.collisions >= 1 and r.peak_contact_torque_nm < 250.0
    assert any("collision at" in e["text"] and e["kind"] == "collision" for e in r.events)


def test_a_seeded_fault_run_is_reproducible() -> None:
    case = MatrixCase("loss", "drop=0.02,noise=2,enobufs=0.05,seed=7", "completed", "")
    a = run_case(case, "matrix-repro-a")
    b = run_case(case, "matrix-repro-b")
    assert a.stale_cycles > 5 and a.send_retries > 0
    assert a.digest is not None and a.digest == b.digest
    other = run_case(MatrixCase("loss", "drop=0.02,noise=2,enobufs=0.05,seed=8", "completed", ""),
                     "matrix-repro-c")
    assert other.digest != a.digest
