"""The run's plan as text, the confirmation asked on a terminal, and the dry run's report."""

from __future__ import annotations

import json
from typing import Any, TextIO

from sea_hil.errors import UsageError
from sea_hil.record import metadata as md
from sea_hil.runtime.dry_run import DryRun
from sea_hil.runtime.hardware import BusKind

PROMPT = "type yes to enable the drive: "


def _identity(d: dict[str, Any]) -> str:
    if "vendor_id" not in d:
        return f"node {d['node']}"
    parts = [f"vendor {d['vendor_id']}"]
    labels = {"product_code": "product", "revision": "revision", "serial": "serial"}
    parts += [f"{label} {d[k]}" for k, label in labels.items() if d.get(k)]
    if d.get("name"):
        parts.append(repr(d["name"]))
    return f"node {d['node']}: " + ", ".join(parts)


def _trajectory(t: dict[str, Any]) -> str:
    a, b, at = t["start_deg"], t["target_deg"], t["step_time_s"]
    if t["kind"] == "step":
        return f"step from {a:g}° to {b:g}° at t = {at:g} s"
    if t["kind"] == "ramp":
        return f"ramp from {a:g}° to {b:g}° at {t['ramp_speed_dps']:g}°/s from t = {at:g} s"
    if t["kind"] == "sine":
        return (f"sine about {a:g}°, amplitude {b:g}°, {t['sine_frequency_hz']:g} Hz, "
                f"from t = {at:g} s")  # fmt: skip
    return f"from the file {t['file']}"


def plan_text(plan: dict[str, Any]) -> str:
    """``run_plan`` for the terminal."""
    n, lim, c = plan["nodes"], plan["limits"], plan["controller"]
    drive, enc = n["drive"], n["encoder"]
    d_line = f"  drive   {_identity(drive)}"
    if "state" in drive:
        d_line += f"; {drive['state']} ({drive['statusword']}), θ {drive['position_deg']:.2f}°"
    e_line = f"  encoder {_identity(enc)}"
    if "position_deg" in enc:
        e_line += f"; q {enc['position_deg']:.2f}°"
    hw = "hardware" if plan["hardware"] else "no hardware"
    return "\n".join([
        f"plan: {c['kind']} every {c['period_s'] * 1e3:g} ms on {plan['bus']} "
        f"({plan['bus_kind']}, {hw})",
        d_line,
        e_line,
        f"  controller heartbeat node {n['controller_heartbeat']}: the drive stops within "
        f"{lim['heartbeat_timeout_ms']} ms without it",
        f"  limits: current {lim['current_limit_permille']:g} ‰ (written to 0x6073), link "
        f"{lim['link_min_deg']:g}° … {lim['link_max_deg']:g}°, deflection "
        f"{lim['max_deflection_deg']:g}°, link speed {lim['max_link_speed_dps']:g}°/s",
        f"  trajectory: {_trajectory(plan['trajectory'])} (absolute link angles); "
        f"duration {plan['duration_s']:g} s",
    ])  # fmt: skip


def confirm(
    plan: dict[str, Any], kind: BusKind, yes: bool, stdin: TextIO, stderr: TextIO
) -> dict[str, str]:
    """Show the plan on a hardware interface and ask on the terminal (``--yes``: do not ask);
    returns the ``sea_hil.confirmation`` record, ``confirmed`` "no" for any answer but yes
    (``check_confirmed`` raises then). Raises UsageError when there is no terminal to ask on
    (callers check that before opening the bus)."""
    plan_json = json.dumps(plan, sort_keys=True)
    if not kind.hardware:
        return md.confirmation_metadata(f"not needed: {kind.kind} interface", kind.kind, True,
                                        plan_json)  # fmt: skip
    print(plan_text(plan), file=stderr)
    if yes:
        return md.confirmation_metadata("--yes", kind.kind, True, plan_json)
    if not stdin.isatty():
        raise UsageError(no_terminal_message(plan["bus"], kind))
    stderr.write(PROMPT)
    stderr.flush()
    answer = stdin.readline().strip()
    return md.confirmation_metadata("terminal", kind.kind, answer.lower() == "yes", plan_json,
                                    answer)  # fmt: skip


def check_confirmed(record: dict[str, str]) -> None:
    """Raises UsageError (exit 2) unless the ``sea_hil.confirmation`` record says yes."""
    if record["confirmed"] != "yes":
        raise UsageError(f"not confirmed (answer {record.get('answer', '')!r}): the drive was "
                         "not enabled")  # fmt: skip


def no_terminal_message(bus: str, kind: BusKind) -> str:
    return (f"{bus} is a hardware interface ({kind.kind}): run asks on a terminal before it "
            "enables the drive, and stdin is not one; pass --yes to confirm from a script, or "
            "--dry-run to check the drive without enabling it")  # fmt: skip


def dry_run_report(plan: dict[str, Any], out: DryRun) -> dict[str, Any]:
    """``run --dry-run --json``: the plan with what the dry run found."""
    return {**plan, "dry_run": {
        "state_after": out.state_after.value,
        "pdo_samples": out.pdo_samples,
        "read_back": out.read_back,
    }}  # fmt: skip


def dry_run_text(report: dict[str, Any]) -> str:
    """``run --dry-run`` for the terminal."""
    dr = report["dry_run"]
    lines = [plan_text(report),
             f"dry run: configuration written and read back ({len(dr['read_back'])} objects), "
             f"{dr['pdo_samples']} PDO samples; drive left in {dr['state_after']} "
             "(no controlword beyond 0x06 sent)"]  # fmt: skip
    if dr["state_after"] == "FAULT":
        lines.append("  the drive is in FAULT: a run would reset it (controlword 0x80) first")
    return "\n".join(lines)
