#!/usr/bin/env python3
"""Run the fault matrix (and the wall-contact comparison) and write them as markdown.

Usage: .venv/bin/python tools/fault_matrix.py [--out FILE.md] [--readme] [--no-walls]

Every row of ``MATRIX`` (below) runs over the full CAN stack in one process (virtual bus,
lockstep, a fake wall clock), with an MCAP log that is read back; the wall table runs ``sim``
for RRC and L1-RRC, with and without the collision reaction, and checks that the CAN run
equals the sim bit for bit. ``--readme`` replaces the section between the
``<!-- fault-matrix:begin -->`` and ``<!-- fault-matrix:end -->`` markers of README.md.
Deterministic: two runs write the same tables. Exit status 1 if a row misses its bound.
``tests/safety/test_fault_matrix.py`` asserts the same rows (``run_case``).
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sea_hil.config import Config, load_config, override
from sea_hil.cycle import CycleRecord
from sea_hil.record.reader import LogReader
from sea_hil.record.recorder import Recorder
from sea_hil.runtime.clock import SteppedClocks
from sea_hil.runtime.controller import RunOptions, RunResult
from sea_hil.runtime.emulator import PlantEmulator
from sea_hil.runtime.session import in_process_pair
from sea_hil.sim import simulate


@dataclass(frozen=True)
class MatrixCase:
    """One row of the fault matrix: a fault, the reaction it must get and its bound."""

    name: str
    spec: str  # the fault spec ("" for the baseline)
    expect: str  # "completed" (recovered or tolerated) or a TripReason name (latched)
    bound: str  # the bound, in words
    max_cycles: int | None = None  # latched: at most this many cycles after the onset
    overrides: tuple[tuple[str, float | str | bool], ...] = ()  # config keys for this case
    onset_s: float | None = None  # when the fault starts (default: its spec's start)


MATRIX_DURATION_S = 1.0
MATRIX: tuple[MatrixCase, ...] = (
    MatrixCase("baseline", "", "completed", "no fault, no collision"),
    MatrixCase(
        "TPDO loss 1 %", "drop=0.01", "completed", "no latch: never 3 stale cycles in a row"
    ),
    MatrixCase("TPDO burst 2 ms", "drop=1@0.5+0.002", "completed", "2 stale cycles, then fresh"),
    MatrixCase(
        "TPDO burst 10 ms", "drop=1@0.5+0.01", "STALE_FEEDBACK", "latched on the 3rd stale cycle", 3
    ),
    MatrixCase(
        "TPDO delay 1 period, 2 ms",
        "delay=1@0.5+0.002",
        "completed",
        "a late sample costs a stale cycle, then fresh",
    ),
    MatrixCase(
        "TPDO delay 5 periods", "delay=5@0.5", "STALE_FEEDBACK", "latched on the 3rd stale cycle", 3
    ),
    MatrixCase(
        "link encoder frozen",
        "freeze=link@0.1",
        "FEEDBACK_FROZEN",
        "latched once q is bit-identical ≥ 20 cycles while θ moved ≥ 3°",
        60,
    ),
    MatrixCase(
        "motor position frozen",
        "freeze=motor@0.1",
        "FEEDBACK_FROZEN",
        "latched once θ is bit-identical ≥ 20 cycles while q moved ≥ 3°",
        60,
    ),
    MatrixCase(
        "link encoder noise σ = 3 inc", "noise=3", "completed", "no fault, no false collision"
    ),
    MatrixCase(
        "drive fault EMCY 0x2310",
        "emcy=0x2310@0.5",
        "DRIVE_FAULT",
        "latched within 2 cycles, named",
        2,
    ),
    MatrixCase(
        "drive heartbeat stops",
        "hbstop=drive@0.5",
        "DRIVE_HEARTBEAT_LOST",
        "latched within the 300 ms consumer time + one 100 ms period",
        400,
    ),
    MatrixCase(
        "encoder heartbeat stops",
        "hbstop=encoder@0.5",
        "ENCODER_HEARTBEAT_LOST",
        "latched within the 300 ms consumer time + one 100 ms period",
        400,
    ),
    MatrixCase(
        "drive heartbeat gap 150 ms",
        "hbstop=drive@0.5+0.15",
        "completed",
        "a gap shorter than the consumer time is tolerated",
    ),
    MatrixCase(
        "wall at 45°, K_e = 5000",
        "wall=45:5000",
        "completed",
        "collision logged, |I| ≤ limit, contact torque bounded",
    ),
    MatrixCase(
        "wall at 45°, reaction stop",
        "wall=45:5000",
        "COLLISION",
        "latched within 10 cycles of the first contact",
        10,
        (("collision.reaction", "stop"),),
    ),
    MatrixCase(
        "load 1.5 → 3 kg at 0.7 s", "load=3.0@0.7", "completed", "no fault, no false collision"
    ),
    MatrixCase(
        "ENOBUFS on 5 % of sends", "enobufs=0.05", "completed", "retried within the cycle, no latch"
    ),
    MatrixCase(
        "TX queue full 10 ms",
        "enobufs=1@0.5+0.01",
        "BUS_ERROR",
        "latched after 3 cycles of failed sends",
        3,
    ),
    MatrixCase(
        "receive path raises (bus off)", "rxerror@0.5", "BUS_ERROR", "latched in the same cycle", 1
    ),
)


@dataclass
class CaseResult:
    case: MatrixCase
    exit_reason: str
    reason: str | None  # the latched TripReason name, None when none
    detail: str
    cycles: int
    onset_cycle: int | None
    latched_cycle: int | None
    peak_current_permille: float
    current_limit_permille: float
    peak_contact_torque_nm: float
    stale_cycles: int
    max_stale_run: int
    collisions: int
    events: list[dict[str, Any]]  # the run's events (record.events.Event.to_json)
    send_retries: int
    send_errors: int
    quiet_after_latch: bool  # zero current and quick stop on every cycle from the latch on
    digest: str | None  # of every cycle's record (sim.CycleTally): equal runs, equal digests
    log_cycles_continuous: bool | None = None  # checked when a log was written
    log_events: list[str] | None = None
    contact_torque_nm: list[float] = field(default_factory=list, repr=False)  # plant, per cycle

    @property
    def reaction_cycles(self) -> int | None:
        if self.latched_cycle is None or self.onset_cycle is None:
            return None
        return self.latched_cycle - self.onset_cycle

    @property
    def ok(self) -> bool:
        """The expected outcome, within its bound, with the current within its limit."""
        c = self.case
        within = self.peak_current_permille <= self.current_limit_permille
        if c.expect == "completed":
            return self.exit_reason == "completed" and self.reason is None and within
        if self.reason != c.expect or not within:
            return False
        return c.max_cycles is None or (
            self.reaction_cycles is not None and 0 <= self.reaction_cycles <= c.max_cycles
        )


def case_config(case: MatrixCase, base: Config | None = None) -> Config:
    """The configuration of one row: ``base`` (default: the defaults) with its fault spec."""
    cfg = base if base is not None else load_config(None)
    keys: dict[str, Any] = {
        "scenario.duration_s": MATRIX_DURATION_S,
        "can.feedback_timeout_s": 0.003,  # lockstep: a lost TPDO costs 3 ms (fake) of waiting
        "faults.spec": case.spec,
    }
    keys.update(dict(case.overrides))
    return override(cfg, f"fault matrix: {case.name}", **keys)


def run_case(
    case: MatrixCase, channel: str, log_path: str | None = None, base: Config | None = None
) -> CaseResult:
    """One matrix row, in process on a ``virtual`` bus, lockstep, with a fake wall clock
    (1 ms per wait), so heartbeats and timeouts are as reproducible as the control data."""
    cfg = case_config(case, base)
    watch = _Watch()
    res, contact = _run_pair(cfg, channel, log_path, watch)
    out = _case_result(case, cfg, res, contact, watch)
    if log_path:
        out.log_cycles_continuous, out.log_events = _check_log(log_path, res.cycles)
    return out


class _Watch:
    """The row's figures from each record as it is made (no record is kept)."""

    def __init__(self) -> None:
        self.stale = self.run = self.best_run = 0
        self.latched: int | None = None
        self.peak_current = 0.0
        self.quiet_after_latch = True

    def __call__(self, r: CycleRecord) -> None:
        self.run = self.run + 1 if not r.fresh else 0
        self.stale += not r.fresh
        self.best_run = max(self.best_run, self.run)
        self.peak_current = max(self.peak_current, abs(r.safe.current_permille))
        if self.latched is None and r.safe.quick_stop:
            self.latched = r.cycle
        if self.latched is not None:
            self.quiet_after_latch &= r.safe.current_permille == 0.0 and r.safe.quick_stop


def _run_pair(cfg: Config, channel: str, log_path: str | None,
              watch: _Watch) -> tuple[RunResult, list[float]]:  # fmt: skip
    """The run, and the plant's contact torque (N·m) at each SYNC of it."""
    recorder = Recorder(log_path, overwrite=True, block=True) if log_path else None
    contact: list[float] = []

    def watch_contact(emu: PlantEmulator) -> None:
        def on_sync(e: PlantEmulator) -> None:
            if e.running:
                contact.append(e.plant.contact_torque_nm())

        emu.on_sync = on_sync

    try:
        clocks = SteppedClocks(round(cfg.controller.period_s * 1e9), step_ns=1_000_000)
        options = RunOptions(recorder=recorder, on_cycle=watch)
        pair = in_process_pair(cfg, channel, clocks=clocks, options=options,
                               on_emulator=watch_contact)  # fmt: skip
        try:
            res = pair.node.execute()
        finally:
            pair.shutdown()
    finally:
        if recorder is not None:
            recorder.close()
    return res, contact


def _onset_cycle(case: MatrixCase, cfg: Config, contact: list[float]) -> int | None:
    """The cycle the fault starts: its spec's start, or a wall's first contact."""
    plan = cfg.faults.plan
    onset_s = case.onset_s
    if onset_s is None:
        starts = [f.start_s or 0.0 for f in plan.items]
        onset_s = min(starts) if starts else None
    onset = None if onset_s is None else round(onset_s / cfg.controller.period_s)
    if plan.wall is not None:
        onset = next((k for k, c in enumerate(contact) if c > 0.0), onset)
    return onset


def _case_result(
    case: MatrixCase, cfg: Config, res: RunResult, contact: list[float], watch: _Watch
) -> CaseResult:
    events = [e.to_json() for e in res.events]
    return CaseResult(
        case=case,
        exit_reason=res.exit_reason,
        reason=None if res.fault is None else res.fault.reason.name,
        detail="" if res.fault is None else res.fault.detail,
        cycles=res.cycles,
        onset_cycle=_onset_cycle(case, cfg, contact),
        latched_cycle=watch.latched,
        peak_current_permille=watch.peak_current,
        current_limit_permille=cfg.safety.current_limit_permille,
        peak_contact_torque_nm=max(contact, default=0.0),
        stale_cycles=watch.stale,
        max_stale_run=watch.best_run,
        collisions=sum(1 for e in events
                       if e["kind"] == "collision" and e["values"].get("state") == "contact"),
        events=events,
        send_retries=res.bus.send_retries,
        send_errors=res.bus.send_errors,
        quiet_after_latch=watch.quiet_after_latch,
        digest=res.tally.digest,
        contact_torque_nm=contact,
    )


def _check_log(path: str, cycles: int) -> tuple[bool, list[str]]:
    """The log holds every cycle 0..n−1 once, in order, and the events."""
    with LogReader(path) as log:
        seen = [int(m.data["cycle"]) for m in log.messages("/sea/state")]
        events = [str(m.data.get("message", "")) for m in log.messages("/sea/events")]
    return seen == list(range(cycles)), events


def matrix_markdown(results: Iterable[CaseResult]) -> str:
    """The matrix as a markdown table (README)."""
    rows = [
        "| fault | spec | expected | outcome | reaction | bound | peak \\|I\\| / limit ‰ | log |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        c = r.case
        expected = "recovers" if c.expect == "completed" else f"latch {c.expect.lower()}"
        if r.reason is None:
            outcome = r.exit_reason
            extra = []
            if r.stale_cycles:
                extra.append(f"{r.stale_cycles} stale")
            if r.collisions:
                extra.append(
                    f"{r.collisions} collision{'s' if r.collisions > 1 else ''}, "
                    f"contact ≤ {r.peak_contact_torque_nm:.0f} N·m"
                )
            if r.send_retries:
                extra.append(f"{r.send_retries} retries, {r.send_errors} lost")
            if extra:
                outcome += f" ({', '.join(extra)})"
            reaction = "—"
        else:
            outcome = f"latched {r.reason.lower()}"
            rc = r.reaction_cycles
            reaction = "—" if rc is None else f"{rc} cycles after onset"
            if c.spec.startswith("wall"):
                outcome += f" (contact ≤ {r.peak_contact_torque_nm:.0f} N·m)"
        log = (
            "—"
            if r.log_cycles_continuous is None
            else ("continuous" if r.log_cycles_continuous else "GAP")
        )
        mark = "" if r.ok else " **FAIL**"
        cells = (
            c.name,
            f"`{c.spec or '—'}`",
            expected,
            outcome + mark,
            reaction,
            c.bound,
            f"{r.peak_current_permille:.0f} / {r.current_limit_permille:.0f}",
            log,
        )
        rows.append("| " + " | ".join(x.replace("|", "\\|") for x in cells) + " |")
    return "\n".join(rows) + "\n"


# --------------------------------------------------------------------------- the tables

ROOT = Path(__file__).resolve().parent.parent
BEGIN, END = "<!-- fault-matrix:begin -->", "<!-- fault-matrix:end -->"
STIFFNESSES = (100.0, 1000.0, 5000.0)
NO_LIMITS = {
    "safety.max_deflection_deg": 170.0,
    "safety.max_link_speed_dps": 1e6,
    "safety.drive_rated_max_permille": 1e6,
    "safety.current_limit_permille": 1e6,
    "safety.i2t_continuous_permille": 1e6,
    "safety.i2t_derated_permille": 1e6,
}


def wall_row(kind: str, stiffness: float, reaction: bool, limits: bool = True) -> dict[str, Any]:
    keys: dict[str, Any] = {
        "controller.kind": kind,
        "plant.wall.position_deg": 45.0,
        "plant.wall.stiffness_nm_per_rad": stiffness,
        "scenario.duration_s": 3.0,
        "collision.enabled": reaction,
    }
    if not limits:
        keys.update(NO_LIMITS)
    cfg = override(load_config(None), "fault_matrix", **keys)
    ct: list[float] = []
    speed: deque[float] = deque(maxlen=200)
    current: list[float] = []
    events: list[int] = []  # cycles of the collision monitor's transitions

    def truth(rec: CycleRecord, contact_nm: float, dq: float) -> None:
        ct.append(contact_nm)
        speed.append(dq)
        current.append(abs(rec.safe.current_permille))
        if rec.safe.status.collision is not None and rec.safe.status.collision.event:
            events.append(rec.cycle)

    res = simulate(cfg, truth=truth)
    k0 = next((k for k, c in enumerate(ct) if c > 0.0), len(ct))
    after = k0 + 300  # the impact is over 0.3 s after the first contact
    m = res.metrics()
    faults = m["faults"]
    return {
        "kind": kind, "stiffness": stiffness, "reaction": reaction, "limits": limits,
        "peak_contact": max(ct), "sustained_contact": max(ct[after:], default=0.0),
        "peak_current": m["peak_current_permille"],
        "contact_current": max(current[k0:], default=0.0),
        "limit": cfg.safety.current_limit_permille,
        "fault": faults[0]["reason"] if faults else None,
        "detected_ms": events[0] - k0 if events else None,
        "final_speed_dps": math.degrees(max(abs(v) for v in speed)),
        "digest": res.digest,
    }


def walls_markdown(check_can: bool) -> str:
    rows = []
    for kind in ("rrc", "l1rrc"):
        for ke in STIFFNESSES:
            for reaction in (False, True):
                rows.append(wall_row(kind, ke, reaction))
    rows.append(wall_row("l1rrc", 5000.0, False, limits=False))
    out = [
        "| controller | K_e N·m/rad | reaction | outcome | detected after | contact peak "
        "(impact) N·m | contact after impact N·m | peak \\|I\\| ‰ | \\|I\\| from contact ‰ "
        "| end speed °/s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r["fault"]:
            outcome = f"latched {r['fault']}"
        elif r["final_speed_dps"] < 30.0:
            outcome = "stable"
        else:
            outcome = "moving"
        reacting = "on" if r["reaction"] else ("off, no limits" if not r["limits"] else "off")
        limit = "∞" if not r["limits"] else f"{r['limit']:.0f}"
        detected = "—" if r["detected_ms"] is None else f"{r['detected_ms']} ms"
        out.append(
            f"| {r['kind']} | {r['stiffness']:.0f} | {reacting} | {outcome} | {detected} "
            f"| {r['peak_contact']:.0f} | {r['sustained_contact']:.0f} "
            f"| {r['peak_current']:.0f} / {limit} | {r['contact_current']:.0f} "
            f"| {r['final_speed_dps']:.1f} |"
        )
    text = "\n".join(out) + "\n"
    if check_can:
        same = []
        for ke in STIFFNESSES:
            case = MatrixCase(f"wall {ke:g}", f"wall=45:{ke:g}", "completed", "",
                              overrides=(("scenario.duration_s", 3.0),))
            can_run = run_case(case, f"fault-matrix-wall-{ke:g}")
            sim = next(r for r in rows if r["kind"] == "l1rrc" and r["stiffness"] == ke
                       and r["reaction"])
            same.append(can_run.digest == sim["digest"])
        text += (
            "\nOver CAN (in-process lockstep, L1-RRC with the reaction, K_e = "
            + ", ".join(f"{k:g}" for k in STIFFNESSES)
            + "): "
            + ("every cycle equals the sim bit for bit." if all(same)
               else f"DIFFERS from the sim: {same}")
            + "\n"
        )
    return text


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", metavar="FILE.md", help="write the tables to this file")
    ap.add_argument("--readme", action="store_true", help="update README.md's section")
    ap.add_argument("--no-walls", action="store_true", help="only the fault matrix")
    args = ap.parse_args()
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, case in enumerate(MATRIX):
            r = run_case(case, f"fault-matrix-{i}", str(Path(tmp) / f"{i}.mcap"))
            results.append(r)
            print(f"  {'ok  ' if r.ok else 'FAIL'} {case.name}", file=sys.stderr)
    text = (
        "Each fault over the full CAN stack (in-process, virtual bus, lockstep, L1-RRC, "
        "0 → 90° step, 1 s, faults at 0.5 s unless stated; `tools/fault_matrix.py`, "
        "asserted by `tests/injection/test_fault_matrix.py`). Reaction: cycles from the onset "
        "to the latched quick stop. Log: the MCAP `/sea/state` cycles read back are "
        "0…n−1 without a gap.\n\n" + matrix_markdown(results)
    )
    if not args.no_walls:
        text += (
            "\nWall at 45° during a 0 → 90° step (`sim`, 3 s; the default current limit "
            "2500 ‰, collision reaction current 300 ‰):\n\n" + walls_markdown(check_can=True)
        )
    if args.out:
        Path(args.out).write_text(text, encoding="utf-8")
    if args.readme:
        readme = ROOT / "README.md"
        body = readme.read_text(encoding="utf-8")
        if BEGIN not in body or END not in body:
            print(f"fault_matrix: {readme} has no {BEGIN} … {END} section", file=sys.stderr)
            return 2
        head, rest = body.split(BEGIN, 1)
        _, tail = rest.split(END, 1)
        readme.write_text(f"{head}{BEGIN}\n{text}{END}{tail}", encoding="utf-8")
    if not args.out and not args.readme:
        print(text, end="")
    return 0 if all(r.ok for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
