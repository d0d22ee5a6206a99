"""BENCHMARKS.md from the figures."""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

from tools.bench.common import fmt

ANALYSIS_MARK = "<!-- analysis -->"


def yes(ok: bool) -> str:
    return "**met**" if ok else "**missed**"


def _summary(r: dict[str, Any], command: str) -> list[str]:
    """The title and the table of figures against their targets."""
    m, c, s, lk, rt = r["machine"], r["controller"], r["sim"], r["lockstep"], r["realtime"]
    floor, stack = rt["floor"], rt["stack"]
    fe, se = floor["period_error_us"], stack["period_error_us"]
    added = se["p99"] - fe["p99"]
    sweep = r["sweep"]
    best = 0
    for row in sweep:  # the highest rate up to which every rate held
        if not row["sustained"]:
            break
        best = row["rate_hz"]
    rates = f"{sweep[0]['rate_hz']}–{sweep[-1]['rate_hz']} Hz" if sweep else "no rate"
    best_text = f"{best} Hz" if best else f"none ({rates} all miss more)"
    l1s = c["L1-RRC + safety"]
    lines = [
        "# sea-hil benchmarks",
        "",
        f"Measured {r['date']} on commit `{m['git']}` by `{command}` "
        f"({r['elapsed_s'] / 60:.1f} min for the whole run). Regenerate with "
        "`sudo .venv/bin/python tools/bench.py --profile` (root: network namespaces, "
        "SCHED_FIFO; without `--profile` if py-spy is not installed).",
        "",
        "## Figures and targets",
        "",
        "| figure | measured | target | |",
        "|---|---|---|---|",
        f"| L1-RRC + safety step, p99 (median) | {fmt(l1s['p99'])} µs ({fmt(l1s['p50'])} µs) "
        f"| p99 ≤ 30 µs | {yes(l1s['p99'] <= 30)} |",
        f"| offline simulator, real-time factor (L1-RRC / RRC) | {fmt(s['l1rrc']['rtf'], 0)}× / "
        f"{fmt(s['rrc']['rtf'], 0)}× | ≥ 100× | {yes(s['l1rrc']['rtf'] >= 100)} |",
        f"| lockstep over CAN, two processes | {fmt(lk['cps'], 0)} cycles/s = "
        f"{fmt(lk['cps'] / 1000, 1)}× real time | ≥ 10× | {yes(lk['cps'] >= 10_000)} |",
        f"| real time 1 kHz, {rt['seconds']:g} s: period error p99, stack − empty loop | "
        f"{fmt(se['p99'])} − {fmt(fe['p99'])} = {fmt(added)} µs | ≤ 20 µs | {yes(added <= 20)} |",
        f"| real time 1 kHz: missed deadlines, stack / empty loop | {stack['missed']} / "
        f"{floor['missed']} | stack ≤ empty loop | {yes(stack['missed'] <= floor['missed'])} |",
        f"| highest loop rate without missed deadlines (beyond the empty loop's) | "
        f"{best_text} | ≥ 2000 Hz | {yes(best >= 2000)} |",
        f"| PDO encode + decode per cycle: canopen / ours | {fmt(r['pdo']['canopen_us'])} / "
        f"{fmt(r['pdo']['ours_us'])} µs = {fmt(r['pdo']['ratio'])}× | (a ratio) | |",
        f"| recorder: 7 puts per cycle, median (p99) | {fmt(r['recorder']['put_us']['p50'])} "
        f"({fmt(r['recorder']['put_us']['p99'])}) µs | (a cost) | |",
    ]
    return lines


def _controller(r: dict[str, Any]) -> list[str]:
    """Controller step times."""
    c = r["controller"]
    lines = [
        "",
        "## Controller step time (µs)",
        "",
        f"{r['params']['controller_cycles']} recorded observations, {r['params']['repeats']} "
        "repeats, variants interleaved; figures are the median over the repeats (p99 range "
        'in brackets). "+ safety" is `Controller.step` then `Guard.apply` (watchdog, limiter).',
        "",
        "| variant | median | p99 |",
        "|---|---|---|",
    ]
    for name, v in c.items():
        lo, hi = v["p99_range"]
        lines.append(f"| {name} | {fmt(v['p50'])} | {fmt(v['p99'])} [{fmt(lo)}–{fmt(hi)}] |")
    return lines


def _simulator(r: dict[str, Any]) -> list[str]:
    """The offline simulator."""
    s = r["sim"]
    lines = [
        "",
        f"## Offline simulator ({s['duration_s']:g} s scenario, median of "
        f"{r['params']['repeats']})",
        "",
        "| controller | real-time factor | µs per cycle | of which plant (RK4, 10 substeps) "
        "| control cycle (controller + guard + record) |",
        "|---|---|---|---|---|",
    ]
    for kind in ("rrc", "l1rrc"):
        k = s[kind]
        lines.append(
            f"| {kind} | {fmt(k['rtf'], 1)}× | {fmt(k['cycle_total_us'])} | "
            f"{fmt(k['plant_us'])} | {fmt(k['control_cycle_us'])} |"
        )
    return lines


def _machine_effects(r: dict[str, Any]) -> list[str]:
    """What the machine does to a paced loop."""
    me = r["machine_effects"]
    lines = [
        "",
        "## What this machine does to a 1 kHz Python loop",
        "",
        "| effect | measured |",
        "|---|---|",
        f"| `ControlCycle.step` (L1-RRC + safety + record), back to back | "
        f"{fmt(me['hot'])} µs median |",
        f"| the same, paced at 1 kHz by `RealTimeClock` (sleep, spin the last 150 µs) | "
        f"{fmt(me['paced'])} µs median |",
        f"| the same, paced by spinning through the whole period | "
        f"{fmt(me['paced_spinning'])} µs median |",
        f"| UDP round trip to a process on the same vCPU (no work) | {fmt(me['same_cpu'])} µs "
        f"median, p99 {fmt(me['same_cpu_p99'])} µs |",
        f"| UDP round trip to a process on the other vCPU (no work) | "
        f"{fmt(me.get('cross_cpu', math.nan))} µs median, p99 "
        f"{fmt(me.get('cross_cpu_p99', math.nan))} µs |",
    ]
    return lines


def _lockstep(r: dict[str, Any]) -> list[str]:
    """Lockstep over CAN, two processes."""
    lk = r["lockstep"]
    lines = [
        "",
        "## Lockstep over CAN, two processes",
        "",
        "`sea-hil emulate --lockstep` and the controller (`ControllerNode.execute`, lockstep) on "
        "python-can `udp_multicast` inside a private network namespace (only `lo`). Loop time "
        "only (bring-up and bring-down excluded).",
        "",
        "| run | cycles | loop s | cycles/s | bit-identical to `sim` |",
        "|---|---|---|---|---|",
    ]
    for i, run in enumerate(lk["runs"], 1):
        note = " (under py-spy)" if run["profiled"] else ""
        lines.append(
            f"| {i}{note} | {run['cycles']} | {fmt(run['loop_s'], 3)} | "
            f"{fmt(run['cps'], 0)} | {'yes' if run['bit_identical'] else 'NO'} |"
        )
    lines += [
        "",
        f"Reference, no second process: the same lockstep run in one thread on a python-can "
        f"`virtual` bus (`run_in_process`, as `sea-hil demo`): "
        f"{fmt(lk['in_process_cps'], 0)} cycles/s (median of {len(lk['runs']) - 1 or 1}).",
    ]
    return lines


def _realtime(r: dict[str, Any]) -> list[str]:
    """Real time at 1 kHz against the empty loop."""
    rt = r["realtime"]
    floor, stack = rt["floor"], rt["stack"]
    fe = floor["period_error_us"]
    lines = [
        "",
        f"## Real time, 1 kHz, {rt['seconds']:g} s, two processes",
        "",
        "The empty loop is `RealTimeClock.wait_cycle` and nothing else, with the same "
        f"scheduling ({floor['scheduler']}, {floor['affinity']}), "
        f"{rt['seconds'] / 2:g} s right before and {rt['seconds'] / 2:g} s right after the "
        "stack's run. Period error = wake-up lateness at each deadline (µs).",
        "",
        "| loop | p50 | p99 | max | missed deadlines | notes |",
        "|---|---|---|---|---|---|",
        f"| empty loop (before + after) | {fmt(fe['p50'])} | {fmt(fe['p99'])} | "
        f"{fmt(fe['max'], 0)} | {floor['missed']} | before p99 {fmt(floor['before']['p99'])}, "
        f"after p99 {fmt(floor['after']['p99'])}; missed at 10 ms tolerance "
        f"{floor['missed_stack']} |",
    ]
    for label, st in (("stack (L1-RRC)", stack), ("stack, GC off in the loop (experiment)",
                                                 rt.get("stack_gc_off"))):  # fmt: skip
        if not st:
            continue
        e = st["period_error_us"]
        g2 = st["gc"]["gen2"]
        lines.append(
            f"| {label} | {fmt(e['p50'])} | {fmt(e['p99'])} | {fmt(e['max'], 0)} | "
            f"{st['missed']} | {st['exit']}, {st['cycles']}/{st['expected']} cycles, stale "
            f"{st['stale']}, missed at the stack's {st['tolerance_us']:g} µs tolerance "
            f"{st['missed_stack']}; late p50/p99 {fmt(st['late_us']['p50'], 0)}/"
            f"{fmt(st['late_us']['p99'], 0)} µs; "
            f"compute p50/p99 {fmt(st['compute_us']['p50'])}/"
            f"{fmt(st['compute_us']['p99'])} µs, feedback latency p50/p99 "
            f"{fmt(st['latency_us']['p50'])}/{fmt(st['latency_us']['p99'])} µs; "
            f"full GCs {g2['count']} (longest {fmt(g2['max_us'] / 1000)} ms); "
            f"CPU {fmt(100 * st['cpu_s'] / max(st['wall_s'], 1e-9), 0)} % of the loop time; "
            f"{st['scheduler']}, {st['affinity']} |"
        )
    return lines


def _sweep(r: dict[str, Any]) -> list[str]:
    """The loop-rate sweep."""
    sweep = r["sweep"]
    sustained = [row["rate_hz"] for row in sweep if row["sustained"]]
    lines = [
        "",
        f"## Loop-rate sweep ({r['params']['sweep_seconds']:g} s per rate)",
        "",
        "Per rate, the empty loop and then the stack (emulator configured at the same "
        "`controller.period_s`; feedback budget scaled with the period). Sustained: completed, "
        "no stale "
        "cycle, and no more missed deadlines than the empty loop at that rate.",
        "",
        "| rate | stack p50 / p99 / max period error (µs) | stack missed (% of cycles) | stale | "
        "empty loop p99 (µs) | empty loop missed | compute + latency p50 / p99 (µs) | exit | "
        "sustained |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in sweep:
        st = row["stack"]
        e = st["period_error_us"]
        lines.append(
            f"| {row['rate_hz']} Hz | {fmt(e['p50'])} / {fmt(e['p99'])} / {fmt(e['max'], 0)} | "
            f"{st['missed']} ({fmt(100 * st['missed'] / max(st['expected'], 1))} %) | "
            f"{st['stale']} | {fmt(row['floor_period_error_us']['p99'])} | "
            f"{row['floor_missed']} | {fmt(st['compute_us']['p50'], 0)} + "
            f"{fmt(st['latency_us']['p50'], 0)} / {fmt(st['compute_us']['p99'], 0)} + "
            f"{fmt(st['latency_us']['p99'], 0)} | {st['exit']}"
            f"{' (' + st['fault'] + ')' if st['fault'] else ''} | "
            f"{'yes' if row['sustained'] else 'no'} |"
        )
    lines += [
        "",
        f"Rates sustained: {', '.join(map(str, sustained)) or 'none'}.",
    ]
    return lines


def _pdo(r: dict[str, Any]) -> list[str]:
    """The PDO path per cycle."""
    pdo = r["pdo"]
    lines = [
        "",
        "## PDO path per cycle",
        "",
        "Host side of one cycle: encode RPDO1 (controlword, torque), decode drive TPDO1 and "
        "TPDO2 and encoder TPDO1 and read the six values. Ours: `DriveHost.make_rpdo`, "
        "`HostNode.receive` (each frame to both hosts, as the loop does), `.feedback`. "
        "canopen: `RemoteNode` PDO maps read from the same EDS files, `.raw` writes and "
        "`transmit()`, `network.notify` and `.raw` reads. Both send to a null bus.",
        "",
        f"| path | µs per cycle |\n|---|---|\n| ours | {fmt(pdo['ours_us'], 2)} |\n"
        f"| canopen | {fmt(pdo['canopen_us'], 2)} |\n| ratio | {fmt(pdo['ratio'])}× |",
    ]
    return lines


def _recorder(r: dict[str, Any]) -> list[str]:
    """The recorder's cost."""
    rec = r["recorder"]
    lines = [
        "",
        "## Recorder",
        "",
        f"{rec['cycles']} paced 1 kHz cycles, {rec['records_per_cycle']} records per cycle "
        "(a CycleRecord on /sea/state, a TimingRecord, 5 CAN frames); µs per cycle.",
        "",
        "| | median | p99 | max |",
        "|---|---|---|---|",
    ]
    for label, key in (("put, NullRecorder", "put_null_us"), ("put, Recorder", "put_us"),
                       ("cycle busy, NullRecorder", "busy_null_us"),
                       ("cycle busy, Recorder", "busy_us")):  # fmt: skip
        v = rec[key]
        lines.append(f"| {label} | {fmt(v['p50'])} | {fmt(v['p99'])} | {fmt(v['max'])} |")
    lines += [
        "",
        f"Written {rec['written']} records, dropped {rec['dropped']}, "
        f"{rec['bytes_per_record']:.0f} B per record in the file.",
        "",
    ]
    return lines


def _profiles(r: dict[str, Any]) -> list[str]:
    """py-spy profiles (with ``--profile``)."""
    lines: list[str] = []
    if r.get("profiles"):
        lines += [
            "## Profiles (py-spy)",
            "",
            "Sampled at 997 Hz with `py-spy record --nonblocking` (a wait in `select` is "
            "sampled too: it shows as the `select` line of python-can's udp_multicast `recv`).",
            "",
        ]
        for title, prof in r["profiles"].items():
            lines += [f"{title} ({prof['samples']} samples):", "",
                      "| self % | innermost line | incl. % | function (and callees) |",
                      "|---|---|---|---|"]  # fmt: skip
            for (leaf, a), (fn, b) in itertools.zip_longest(
                prof["self"], prof["inclusive"], fillvalue=("", math.nan)
            ):
                lines.append(f"| {fmt(a)} | `{leaf}` | {fmt(b)} | `{fn}` |")
            lines.append("")
    return lines


def _machine(r: dict[str, Any]) -> list[str]:
    """The machine."""
    m = r["machine"]
    lines = [
        "## Machine",
        "",
        f"- CPU: {m['cpu']}, {m['cores']} cores; kernel {m['kernel']}; cpuidle "
        f"{m['cpuidle']}; clocksource {m['clocksource']}",
        f"- kernel command line (scheduling, idle, virtualisation): `{m.get('boot_flags', '?')}`;"
        f" `kernel.sched_rt_runtime_us` = {m.get('rt_runtime_us', '?')}",
        f"- Python {m['python']}; {m['packages']}",
        f"- load average at the start: {m['load']}; at the end: {r['load_end']} "
        "(the machine is shared: figures are medians, side by side)",
        "",
    ]
    return lines


def report(r: dict[str, Any], command: str) -> str:
    """BENCHMARKS.md (up to the hand-written analysis) from the figures ``r``."""
    parts = (_controller, _simulator, _machine_effects, _lockstep, _realtime, _sweep, _pdo,
             _recorder, _profiles, _machine)  # fmt: skip
    lines = _summary(r, command)
    for part in parts:
        lines += part(r)
    return "\n".join(lines)


def write_report(path: Path, text: str) -> None:
    kept = ""
    if path.exists():
        old = path.read_text(encoding="utf-8")
        if ANALYSIS_MARK in old:
            kept = old[old.index(ANALYSIS_MARK) :]
    path.write_text(text + ("\n" + kept if kept else ""), encoding="utf-8")
