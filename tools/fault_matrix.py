#!/usr/bin/env python3
"""Run the fault matrix (and the wall-contact comparison) and write them as markdown.

Usage: .venv/bin/python tools/fault_matrix.py [--out FILE.md] [--readme] [--no-walls]

Every row of ``sea_hil.runtime.faults.MATRIX`` runs over the full CAN stack in one process
(virtual bus, lockstep, a fake wall clock), with an MCAP log that is read back; the wall
table runs ``sim`` for RRC and L1-RRC, with and without the collision reaction, and checks
that the CAN run equals the sim bit for bit. ``--readme`` replaces the section between the
``<!-- fault-matrix:begin -->`` and ``<!-- fault-matrix:end -->`` markers of README.md.
Deterministic: two runs write the same tables. Exit status 1 if a row misses its bound.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path
from typing import Any

from sea_hil.config import load_config, override
from sea_hil.cycle import collision_events
from sea_hil.runtime.faults import MATRIX, MatrixCase, matrix_markdown, run_case
from sea_hil.sim import simulate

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
    res = simulate(cfg)
    ct = res.contact_torque_nm
    k0 = next((k for k, c in enumerate(ct) if c > 0.0), len(ct))
    after = k0 + 300  # the impact is over 0.3 s after the first contact
    m = res.metrics()
    faults = m["faults"]
    events = collision_events(res.records)
    return {
        "kind": kind, "stiffness": stiffness, "reaction": reaction, "limits": limits,
        "peak_contact": max(ct), "sustained_contact": max(ct[after:], default=0.0),
        "peak_current": m["peak_current_permille"],
        "contact_current": max((abs(r.safe.current_permille) for r in res.records[k0:]),
                               default=0.0),
        "limit": cfg.safety.current_limit_permille,
        "fault": faults[0]["reason"] if faults else None,
        "detected_ms": events[0]["cycle"] - k0 if events else None,
        "final_speed_dps": math.degrees(max(abs(v) for v in res.true_dq_rad_s[-200:])),
        "records": res.records,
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
        reaction = "on" if r["reaction"] else ("off, no limits" if not r["limits"] else "off")
        limit = "∞" if not r["limits"] else f"{r['limit']:.0f}"
        detected = "—" if r["detected_ms"] is None else f"{r['detected_ms']} ms"
        out.append(
            f"| {r['kind']} | {r['stiffness']:.0f} | {reaction} | {outcome} | {detected} "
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
            same.append(repr(can_run.records) == repr(sim["records"]))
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
