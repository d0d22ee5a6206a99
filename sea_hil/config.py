"""Configuration: YAML → frozen dataclasses, strict and validated.

A file may hold any subset of the top-level sections (``plant``, ``encoders``, ``controller``,
``safety``, ``scenario``, ``approach``, ``can``, ``bus``); what it leaves out keeps the
defaults, which are the paper's Table 1 and the bench defaults of ARCHITECTURE.md ("CAN object
map"). Unknown keys, wrong types and out-of-range values raise
:class:`~sea_hil.errors.ConfigError` naming the file and the key path, e.g.
``config/x.yaml: plant.motor_inertia_kg_m2: must be > 0, got -0.3``.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin

import yaml

from sea_hil.control.design import adaptive_gain_bound, lowpass_is_stable
from sea_hil.errors import ConfigError
from sea_hil.injection import InjectionPlan, InjectionSpecError, parse_plan

ControllerKind = Literal["rrc", "l1rrc", "l1rrc-gc"]
TrajectoryKind = Literal["step", "ramp", "sine", "file"]
CollisionReaction = Literal["comply", "stop"]


def _range(lo: float | None = None, hi: float | None = None, *, open_lo: bool = False) -> Any:
    return {"lo": lo, "hi": hi, "open_lo": open_lo}


def _f(default: Any, **limits: Any) -> Any:
    return field(default=default, metadata=_range(**limits))


POSITIVE = {"lo": 0.0, "open_lo": True}
NONNEG = {"lo": 0.0}


@dataclass(frozen=True)
class WallConfig:
    """A one-sided wall the link can hit (τ_dis = K_e(q − q0) in the paper)."""

    position_deg: float | None = None  # q0; null: no wall
    stiffness_nm_per_rad: float = _f(1000.0, **NONNEG)  # K_e
    damping_nm_s_per_rad: float = _f(0.0, **NONNEG)


@dataclass(frozen=True)
class PlantConfig:
    """The SEA (paper Table 1). ``load_kg`` is the true load; the controller assumes the nominal."""

    motor_inertia_kg_m2: float = _f(0.294, **POSITIVE)  # J_m
    link_inertia_kg_m2: float = _f(0.345, **POSITIVE)  # J_a with the nominal load
    spring_stiffness_nm_per_rad: float = _f(125.478, **POSITIVE)  # K_f
    gravity_torque_nm: float = _f(8.856, **NONNEG)  # G0 at q = 90° with the nominal load
    nominal_load_kg: float = _f(1.5, **POSITIVE)  # m0
    load_kg: float = _f(1.5, **POSITIVE)  # m, the true load
    torque_constant_nm_per_permille: float = _f(0.094, **POSITIVE)  # K_t
    viscous_friction_nm_s_per_rad: float = _f(4.082, **NONNEG)  # f_m
    coulomb_friction_nm: float = _f(0.0, **NONNEG)
    current_loop_bandwidth_rad_s: float = _f(6000.0, lo=100.0, hi=20000.0)
    substeps: int = _f(10, lo=1, hi=1000)  # RK4 steps per control period
    initial_position_deg: float = _f(0.0, lo=-360.0, hi=360.0)
    wall: WallConfig = field(default_factory=WallConfig)


@dataclass(frozen=True)
class EncoderConfig:
    """Position resolution of the drive (motor, θ) and of the link encoder (q)."""

    motor_increments_per_rev: int = _f(131072, lo=16, hi=2**31 - 1)
    link_increments_per_rev: int = _f(524288, lo=16, hi=2**31 - 1)


@dataclass(frozen=True)
class L1Config:
    filter_T_s: float = _f(0.01, **POSITIVE)  # T of D(s) = 1/(s(Ts+1)³)
    adaptive_gain: float = _f(10.0, **POSITIVE)  # K_a; stable iff K_a < 8/(9T)


@dataclass(frozen=True)
class ControllerConfig:
    kind: ControllerKind = "l1rrc"
    period_s: float = _f(0.001, lo=1e-4, hi=0.01)  # T_s
    dob_bandwidth_rad_s: float = _f(500.0, **POSITIVE)  # g_ob
    velocity_cutoff_rad_s: float = _f(0.0, **NONNEG)  # 0: plain backward difference
    actuation_delay_cycles: int = _f(1, lo=0, hi=10)  # CST drives apply at the next SYNC
    l1: L1Config = field(default_factory=L1Config)


@dataclass(frozen=True)
class SafetyConfig:
    """Current limiter and watchdog limits (the limits of the run, not of the drive)."""

    current_limit_permille: float = _f(2500.0, **POSITIVE)  # clamp, also sent as 0x6073
    drive_rated_max_permille: float = _f(3000.0, **POSITIVE)  # the drive's own maximum
    slew_limit_permille_per_s: float = _f(2.0e6, **POSITIVE)
    i2t_continuous_permille: float = _f(1000.0, **POSITIVE)  # thermally sustainable current
    i2t_time_constant_s: float = _f(30.0, **POSITIVE)  # motor winding thermal time constant
    i2t_derated_permille: float = _f(1000.0, **POSITIVE)  # limit once the i²t budget is spent
    stale_feedback_cycles: int = _f(3, lo=1, hi=1000)  # lockstep (and sim): cycles
    # Real time: a process stall of a few ms (seen here: up to 6 ms) must not read as a lost
    # device, so staleness is judged over this time instead; a lost device also stops its
    # heartbeat, which the heartbeat consumer detects on its own.
    realtime_stale_feedback_ms: float = _f(50.0, **POSITIVE)
    deadline_tolerance_us: float = _f(10_000.0, **POSITIVE)  # later than this: a miss
    overrun_streak_cycles: int = _f(20, lo=1, hi=100000)
    max_deflection_deg: float = _f(30.0, **POSITIVE)  # |θ − q|
    # Trip limits of the link (q from hanging down). ±135°: 45° past horizontal on either
    # side, short of upright (±180°), where gravity no longer pulls the link back and a bench
    # arm meets its end stops; the paper's scenarios (0 → 90°) stay well inside.
    link_min_deg: float = _f(-135.0, lo=-360.0, hi=360.0)
    link_max_deg: float = _f(135.0, lo=-360.0, hi=360.0)
    # q_d is clamped this far inside the trip limits (so a reference never trips the run)
    reference_margin_deg: float = _f(5.0, lo=0.0, hi=90.0)
    max_link_speed_dps: float = _f(1500.0, **POSITIVE)
    # Frozen encoder: one position bit-identical this many fresh cycles while the other moved
    frozen_feedback_cycles: int = _f(20, lo=2, hi=100000)
    frozen_travel_deg: float = _f(3.0, **POSITIVE)


@dataclass(frozen=True)
class CollisionConfig:
    """Collision detection and reaction (sea_hil/safety/collision.py), on by default.

    Detector: the spring torque K_f(θ − q) less ρ̂ times the nominal link torque
    J_a·q̈ + G0·sin q, with ρ̂ the payload ratio learned online (slowly: a contact is sudden);
    contact when it lies more than ``threshold_nm`` beyond what the payload's remaining
    uncertainty explains. Reaction ``comply``: the controller frozen (its non-adaptive part
    drives), reference clamped at the contact and backed off, current limited; after
    ``release_time_s`` without contact the controller resumes and the reference creeps back;
    ``stop``: latch a fault (zero current, quick stop). README "Collision" has the numbers.
    """

    enabled: bool = True
    reaction: CollisionReaction = "comply"
    threshold_nm: float = _f(6.0, **POSITIVE)
    confirm_cycles: int = _f(3, lo=1, hi=1000)  # samples in a row above the threshold
    # Real time on a jittery host: a contact must last this long (at least confirm_cycles)
    realtime_confirm_ms: float = _f(15.0, **NONNEG)
    release_nm: float = _f(3.0, **POSITIVE)
    # the payload range the estimate may take, as ratios to the nominal load
    min_load_ratio: float = _f(0.2, lo=0.05, hi=1.0)
    max_load_ratio: float = _f(5.0, lo=1.0, hi=20.0)
    residual_gain_rad_s: float = _f(100.0, **POSITIVE)  # K_o, bandwidth of the residual
    payload_time_constant_s: float = _f(2.0, **POSITIVE)  # τ_ρ of the payload estimate
    prior_weight_nm2: float = _f(1.0, **POSITIVE)  # ε: weight of the prior ρ = 1, (N·m)²
    # current limit while in contact (the lower of this and safety.current_limit_permille)
    contact_current_permille: float = _f(300.0, **POSITIVE)
    retreat_speed_dps: float = _f(20.0, **NONNEG)
    max_retreat_deg: float = _f(15.0, **NONNEG)
    release_time_s: float = _f(1.0, **NONNEG)
    approach_speed_dps: float = _f(10.0, **POSITIVE)


@dataclass(frozen=True)
class FaultsConfig:
    """Fault injection (the spec format: sea_hil/injection.py); empty: none. ``--faults SPEC``
    sets it."""

    spec: str = ""  # e.g. "drop=0.01,emcy=0x2310@1.5,wall=45:5000,load=2.25@1"
    seed: int = _f(1, lo=0, hi=2**63 - 1)

    @cached_property
    def plan(self) -> InjectionPlan:
        """The parsed ``spec``, once (``validate`` parses it when the config loads; not a key
        of the file). Raises InjectionSpecError for a spec that bypassed ``validate``."""
        return parse_plan(self.spec)


@dataclass(frozen=True)
class ApproachConfig:
    """Safe first motion (sea_hil/approach.py): where the link rests farther than
    ``tolerance_deg`` from the scenario's start at enable, hold it there for ``dwell_s``, move
    to the start at most at ``speed_dps`` and ``accel_dps2``, hold for ``dwell_s``, then run."""

    speed_dps: float = _f(30.0, lo=0.0, hi=360.0, open_lo=True)  # peak reference speed, °/s
    accel_dps2: float = _f(60.0, lo=0.0, hi=3600.0, open_lo=True)  # peak reference accel., °/s²
    tolerance_deg: float = _f(0.5, lo=0.0, hi=10.0)  # closer than this: no approach, °
    dwell_s: float = _f(0.5, lo=0.0, hi=60.0)  # hold before and after the move, s


@dataclass(frozen=True)
class ScenarioConfig:
    trajectory: TrajectoryKind = "step"
    target_deg: float = _f(90.0, lo=-180.0, hi=180.0)  # step/ramp end point, sine amplitude
    # q_d before the step (sine centre), °; "measured": where the link is at enable
    start_deg: float | Literal["measured"] = _f(0.0, lo=-180.0, hi=180.0)
    step_time_s: float = _f(0.0, **NONNEG)
    ramp_speed_dps: float = _f(90.0, **POSITIVE)
    sine_frequency_hz: float = _f(0.5, **POSITIVE)
    file: str | None = None  # CSV of t_s,q_d_deg for trajectory "file"
    duration_s: float = _f(3.0, lo=0.01, hi=86400.0)


@dataclass(frozen=True)
class CanConfig:
    """CANopen node ids and timing (defaults: ARCHITECTURE.md, "CAN object map")."""

    drive_node: int = _f(1, lo=1, hi=127)
    encoder_node: int = _f(2, lo=1, hi=127)
    controller_node: int = _f(127, lo=1, hi=127)  # the controller's heartbeat id
    heartbeat_period_ms: int = _f(100, lo=1, hi=65535)  # 0x1017 of every node
    heartbeat_timeout_ms: int = _f(300, lo=1, hi=65535)  # 0x1016: consumer time
    sdo_timeout_s: float = _f(0.5, **POSITIVE)
    feedback_timeout_s: float = _f(1.0, **POSITIVE)  # lockstep: wait for TPDOs this long
    # EDS/DCF files of the devices (relative to the working directory); None: ours, shipped in
    # drivers/ (cia402/sea_drive.eds, cia406/link_encoder.eds). The host plans its PDOs from them.
    drive_eds: str | None = None
    encoder_eds: str | None = None


@dataclass(frozen=True)
class BusConfig:
    """The python-can bus (its own keyword names); ``--bus INTERFACE:CHANNEL`` overrides."""

    interface: str = "virtual"
    channel: str = "sea"
    bitrate: int = _f(1_000_000, lo=10_000, hi=1_000_000)


@dataclass(frozen=True)
class Config:
    plant: PlantConfig = field(default_factory=PlantConfig)
    encoders: EncoderConfig = field(default_factory=EncoderConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    collision: CollisionConfig = field(default_factory=CollisionConfig)
    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    approach: ApproachConfig = field(default_factory=ApproachConfig)
    can: CanConfig = field(default_factory=CanConfig)
    bus: BusConfig = field(default_factory=BusConfig)
    faults: FaultsConfig = field(default_factory=FaultsConfig)


# --------------------------------------------------------------------------- loading


def load_config(path: str | Path | Sequence[str | Path] | None) -> Config:
    """Read one file, or several merged in order (later keys win), into a validated Config.

    None (or an empty list) gives the defaults. Raises ConfigError for a missing or unreadable
    file, a YAML syntax error, or any invalid key or value; the message names the file and
    the key path.
    """
    if path is None:
        paths: list[str | Path] = []
    elif isinstance(path, (str, Path)):
        paths = [path]
    else:
        paths = list(path)
    merged: dict[str, Any] = {}
    for p in paths:
        src = str(p)
        try:
            text = Path(p).read_text(encoding="utf-8")
        except FileNotFoundError:
            raise ConfigError(f"{src}: no such file") from None
        except IsADirectoryError:
            raise ConfigError(f"{src}: is a directory, not a YAML file") from None
        except OSError as exc:
            raise ConfigError(f"{src}: cannot read: {exc.strerror or exc}") from None
        data = _parse_yaml(text, src)
        validate(_build(Config, data, src, ""), src)  # each file is checked on its own
        _merge(merged, data)
    source = " + ".join(str(p) for p in paths) or "<defaults>"
    return validate(_build(Config, merged, source, ""), source)


def _merge(into: dict[str, Any], data: Mapping[str, Any]) -> None:
    for key, value in data.items():
        if isinstance(value, Mapping) and isinstance(into.get(key), dict):
            _merge(into[key], value)
        else:
            into[key] = dict(value) if isinstance(value, Mapping) else value


def parse_config(text: str, source: str = "<string>") -> Config:
    """Parse YAML text into a validated Config; see :func:`load_config`."""
    return validate(_build(Config, _parse_yaml(text, source), source, ""), source)


def _parse_yaml(text: str, source: str) -> Any:
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f":{mark.line + 1}:{mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{source}{where}: YAML syntax error: {problem}") from None
    return {} if data is None else data


def override(cfg: Config, source: str, **paths: Any) -> Config:
    """A copy with dotted keys replaced, e.g. ``override(c, "--load-kg", **{"plant.load_kg": 2})``.

    Values are checked exactly as if they had been in a file named ``source``.
    """
    data = to_dict(cfg)
    for dotted, value in paths.items():
        node = data
        *parents, leaf = dotted.split(".")
        for p in parents:
            node = node[p]
        if leaf not in node:
            raise ConfigError(f"{source}: {dotted}: unknown key")
        node[leaf] = value
    return validate(_build(Config, data, source, ""), source)


def to_dict(cfg: Any) -> dict[str, Any]:
    """Plain nested dict of a config dataclass (YAML-ready)."""
    out: dict[str, Any] = dataclasses.asdict(cfg)
    return out


def to_yaml(cfg: Config) -> str:
    """The resolved configuration as YAML text (what ``sea-hil config check`` prints)."""
    return yaml.safe_dump(to_dict(cfg), sort_keys=False, default_flow_style=False)


def _type_name(tp: Any) -> str:
    if get_origin(tp) is Literal:
        return " | ".join(repr(a) for a in get_args(tp))
    if get_origin(tp) in (Union, types.UnionType):
        return " or ".join("null" if a is type(None) else _type_name(a) for a in get_args(tp))
    return {float: "number", int: "integer", bool: "boolean", str: "string"}.get(
        tp, getattr(tp, "__name__", str(tp))
    )


def _build(cls: Any, data: Any, source: str, path: str) -> Any:
    where = f"{source}: {path or '<top level>'}"
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in fields:
            known = ", ".join(fields)
            raise ConfigError(
                f"{source}: {path + '.' if path else ''}{key}: unknown key (known: {known})"
            )
    kwargs = {}
    for name, value in data.items():
        kwargs[name] = _value(hints[name], value, source, f"{path + '.' if path else ''}{name}")
    return cls(**kwargs)


def _value(tp: Any, value: Any, source: str, path: str) -> Any:
    where = f"{source}: {path}"
    origin = get_origin(tp)
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, source, path)
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _value(arg, value, source, path)
            except ConfigError:
                pass
        raise ConfigError(f"{where}: expected {_type_name(tp)}, got {value!r}")
    if origin is Literal:
        if value not in get_args(tp):
            raise ConfigError(f"{where}: expected one of {_type_name(tp)}, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{where}: must be finite, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    raise ConfigError(f"{where}: unsupported type {tp!r}")  # pragma: no cover


def _check_ranges(obj: Any, source: str, path: str) -> None:
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        key = f"{path + '.' if path else ''}{f.name}"
        if dataclasses.is_dataclass(value):
            _check_ranges(value, source, key)
            continue
        lo, hi = f.metadata.get("lo"), f.metadata.get("hi")
        if value is None or isinstance(value, (bool, str)):
            continue
        if lo is not None and (value <= lo if f.metadata.get("open_lo") else value < lo):
            op = ">" if f.metadata.get("open_lo") else "≥"
            raise ConfigError(f"{source}: {key}: must be {op} {lo:g}, got {value:g}")
        if hi is not None and value > hi:
            raise ConfigError(f"{source}: {key}: must be ≤ {hi:g}, got {value:g}")


def validate(cfg: Config, source: str) -> Config:
    """Check ranges and cross-field rules; returns ``cfg`` or raises ConfigError."""
    _check_ranges(cfg, source, "")
    s, c, sc = cfg.safety, cfg.controller, cfg.scenario
    if s.current_limit_permille > s.drive_rated_max_permille:
        raise ConfigError(
            f"{source}: safety.current_limit_permille: {s.current_limit_permille:g} ‰ is above "
            f"the drive's rating safety.drive_rated_max_permille = {s.drive_rated_max_permille:g} ‰"
        )
    if s.i2t_derated_permille > s.current_limit_permille:
        raise ConfigError(
            f"{source}: safety.i2t_derated_permille: must be ≤ "
            f"safety.current_limit_permille ({s.current_limit_permille:g})"
        )
    if s.link_min_deg >= s.link_max_deg:
        raise ConfigError(f"{source}: safety.link_min_deg: must be below safety.link_max_deg")
    if 2.0 * s.reference_margin_deg >= s.link_max_deg - s.link_min_deg:
        raise ConfigError(f"{source}: safety.reference_margin_deg: leaves no room between "
                          f"safety.link_min_deg and safety.link_max_deg")
    if c.kind != "rrc" and not lowpass_is_stable(c.l1.filter_T_s, c.l1.adaptive_gain):
        raise ConfigError(
            f"{source}: controller.l1.adaptive_gain: C(s) is unstable unless K_a < 8/(9T) = "
            f"{adaptive_gain_bound(c.l1.filter_T_s):.4g} (T = {c.l1.filter_T_s:g} s)"
        )
    if c.l1.filter_T_s < c.period_s:
        raise ConfigError(
            f"{source}: controller.l1.filter_T_s: must be ≥ controller.period_s ({c.period_s:g} s)"
        )
    if sc.trajectory == "file" and not sc.file:
        raise ConfigError(f"{source}: scenario.file: required when scenario.trajectory is 'file'")
    co = cfg.collision
    if co.release_nm >= co.threshold_nm:
        raise ConfigError(
            f"{source}: collision.release_nm: must be below collision.threshold_nm "
            f"({co.threshold_nm:g} N·m)"
        )
    try:
        _ = cfg.faults.plan  # parsed here, once; carried by the config from now on
    except InjectionSpecError as exc:
        raise ConfigError(f"{source}: faults.spec: {exc}") from None
    return cfg
