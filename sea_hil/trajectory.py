"""Link position references q_d(t): step, ramp, sine, or a CSV file (t_s, q_d_deg).

``with_trajectory`` reads the one-string form of a reference (``run --trajectory``).
"""

from __future__ import annotations

import bisect
import csv
import math
from collections.abc import Callable
from pathlib import Path

from sea_hil.config import Config, ScenarioConfig, override
from sea_hil.errors import ConfigError, UsageError

Reference = Callable[[float], float]  # t in s since the start → q_d in rad


def step(start_rad: float, target_rad: float, at_s: float) -> Reference:
    return lambda t: target_rad if t >= at_s else start_rad


def ramp(start_rad: float, target_rad: float, at_s: float, speed_rad_s: float) -> Reference:
    span = target_rad - start_rad
    duration = abs(span) / speed_rad_s

    def q_d(t: float) -> float:
        if t <= at_s:
            return start_rad
        if t >= at_s + duration:
            return target_rad
        return start_rad + math.copysign(speed_rad_s * (t - at_s), span)

    return q_d


def sine(center_rad: float, amplitude_rad: float, at_s: float, frequency_hz: float) -> Reference:
    w = 2.0 * math.pi * frequency_hz
    return lambda t: center_rad + (amplitude_rad * math.sin(w * (t - at_s)) if t >= at_s else 0.0)


def from_csv(path: str | Path) -> Reference:
    """Piecewise-linear reference from a CSV with columns t_s, q_d_deg (header optional).

    Raises ConfigError if the file is missing, empty, non-numeric or not increasing in time.
    """
    src = str(path)
    times: list[float] = []
    values: list[float] = []
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            for lineno, row in enumerate(csv.reader(fh), start=1):
                if not row or row[0].strip().startswith("#"):
                    continue
                try:
                    t, q = float(row[0]), float(row[1])
                except (ValueError, IndexError):
                    if lineno == 1:
                        continue  # header
                    raise ConfigError(f"{src}:{lineno}: expected 't_s,q_d_deg'") from None
                if times and t <= times[-1]:
                    raise ConfigError(f"{src}:{lineno}: time must increase")
                times.append(t)
                values.append(math.radians(q))
    except FileNotFoundError:
        raise ConfigError(f"{src}: no such file") from None
    if not times:
        raise ConfigError(f"{src}: no samples")

    def q_d(t: float) -> float:
        i = bisect.bisect_right(times, t)
        if i == 0:
            return values[0]
        if i == len(times):
            return values[-1]
        t0, t1 = times[i - 1], times[i]
        return values[i - 1] + (values[i] - values[i - 1]) * (t - t0) / (t1 - t0)

    return q_d


def start_rad(sc: ScenarioConfig, measured_rad: float) -> float:
    """The scenario's start: ``start_deg``, or ``measured_rad`` for ``start_deg: measured``."""
    return measured_rad if sc.start_deg == "measured" else math.radians(sc.start_deg)


def reference(sc: ScenarioConfig, measured_rad: float = 0.0) -> Reference:
    """The reference the scenario asks for; ``measured_rad``: the link position at enable
    (the start of ``start_deg: measured``)."""
    a, b = start_rad(sc, measured_rad), math.radians(sc.target_deg)
    if sc.trajectory == "step":
        return step(a, b, sc.step_time_s)
    if sc.trajectory == "ramp":
        return ramp(a, b, sc.step_time_s, math.radians(sc.ramp_speed_dps))
    if sc.trajectory == "sine":
        return sine(a, b, sc.step_time_s, sc.sine_frequency_hz)
    assert sc.file is not None  # validated by config
    return from_csv(sc.file)


#: The scenario keys set by the numbers after a kind in a trajectory spec, in order.
_SPEC_KEYS = {
    "step": ("scenario.target_deg",),
    "ramp": ("scenario.target_deg", "scenario.ramp_speed_dps"),
    "sine": ("scenario.target_deg", "scenario.sine_frequency_hz"),
}


def with_trajectory(cfg: Config, text: str, source: str = "--trajectory") -> Config:
    """``cfg`` with the reference of a spec: ``step:DEG``, ``ramp[:DEG[:DPS]]``,
    ``sine[:AMPL_DEG[:HZ]]`` or a CSV file (validated now: nothing starts on a bad file).

    Raises UsageError naming ``source`` for a malformed spec, ConfigError for a bad file.
    """
    kind, _, rest = text.partition(":")
    parts = [p for p in rest.split(":") if p]
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        raise UsageError(f"{source} {text!r}: expected step:DEG, ramp[:DEG[:DPS]], "
                         f"sine[:AMPL[:HZ]] or a CSV file") from None
    keys = _SPEC_KEYS.get(kind)
    if keys is not None and len(nums) <= len(keys) and (kind != "step" or nums):
        values: dict[str, object] = {"scenario.trajectory": kind}
        values.update(zip(keys, nums, strict=False))
        return override(cfg, source, **values)
    if Path(text).is_file():
        from_csv(text)
        return override(cfg, source, **{"scenario.trajectory": "file", "scenario.file": text})
    raise UsageError(f"{source} {text!r}: expected step:DEG, ramp[:DEG[:DPS]], "
                     f"sine[:AMPL[:HZ]] or an existing CSV file (t_s,q_d_deg)")
