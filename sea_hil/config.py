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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Literal

import yaml

from sea_hil.control.design import adaptive_gain_bound, lowpass_is_stable
from sea_hil.control.estimators import EstimatorKind
from sea_hil.errors import ConfigError
from sea_hil.injection import InjectionPlan, InjectionSpecError, parse_plan
from sea_hil.typed_config import NONNEG, POSITIVE, build, check_ranges, ranged

ControllerKind = Literal["rrc", "l1rrc", "l1rrc-gc"]
TrajectoryKind = Literal["step", "ramp", "sine", "file"]
CollisionReaction = Literal["comply", "stop"]


@dataclass(frozen=True)
class WallConfig:
    """A one-sided wall the link can hit (τ_dis = K_e(q − q0) in the paper)."""

    position_deg: float | None = None  # q0; null: no wall
    stiffness_nm_per_rad: float = ranged(1000.0, **NONNEG)  # K_e
    damping_nm_s_per_rad: float = ranged(0.0, **NONNEG)


@dataclass(frozen=True)
class PlantConfig:
    """The SEA (paper Table 1). ``load_kg`` is the true load; the controller assumes the nominal."""

    motor_inertia_kg_m2: float = ranged(0.294, **POSITIVE)  # J_m
    link_inertia_kg_m2: float = ranged(0.345, **POSITIVE)  # J_a with the nominal load
    spring_stiffness_nm_per_rad: float = ranged(125.478, **POSITIVE)  # K_f
    gravity_torque_nm: float = ranged(8.856, **NONNEG)  # G0 at q = 90° with the nominal load
    nominal_load_kg: float = ranged(1.5, **POSITIVE)  # m0
    load_kg: float = ranged(1.5, **POSITIVE)  # m, the true load
    torque_constant_nm_per_permille: float = ranged(0.094, **POSITIVE)  # K_t
    viscous_friction_nm_s_per_rad: float = ranged(4.082, **NONNEG)  # f_m
    coulomb_friction_nm: float = ranged(0.0, **NONNEG)
    current_loop_bandwidth_rad_s: float = ranged(6000.0, lo=100.0, hi=20000.0)
    substeps: int = ranged(10, lo=1, hi=1000)  # RK4 steps per control period
    initial_position_deg: float = ranged(0.0, lo=-360.0, hi=360.0)
    wall: WallConfig = field(default_factory=WallConfig)


@dataclass(frozen=True)
class EncoderConfig:
    """Position resolution of the drive (motor, θ) and of the link encoder (q)."""

    motor_increments_per_rev: int = ranged(131072, lo=16, hi=2**31 - 1)
    link_increments_per_rev: int = ranged(524288, lo=16, hi=2**31 - 1)


@dataclass(frozen=True)
class L1Config:
    filter_T_s: float = ranged(0.01, **POSITIVE)  # T of D(s) = 1/(s(Ts+1)³)
    adaptive_gain: float = ranged(10.0, **POSITIVE)  # K_a; stable iff K_a < 8/(9T)


@dataclass(frozen=True)
class EstimatorConfig:
    """Speed estimation for every law (sea_hil/control/estimators.py; README "Speed
    estimation"). ``observer``: the motor axis's poles at −``bandwidth_rad_s``, the link
    axis's scaled by link/motor encoder increments; ``difference``: backward differences,
    low-passed at ``bandwidth_rad_s`` (0: none)."""

    kind: EstimatorKind = "observer"
    bandwidth_rad_s: float = ranged(150.0, lo=0.0, hi=5000.0)


@dataclass(frozen=True)
class ControllerConfig:
    kind: ControllerKind = "l1rrc"
    period_s: float = ranged(0.001, lo=1e-4, hi=0.01)  # T_s
    dob_bandwidth_rad_s: float = ranged(500.0, **POSITIVE)  # g_ob
    actuation_delay_cycles: int = ranged(1, lo=0, hi=10)  # CST drives apply at the next SYNC
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    l1: L1Config = field(default_factory=L1Config)


@dataclass(frozen=True)
class SafetyConfig:
    """Current limiter and watchdog limits (the limits of the run, not of the drive)."""

    current_limit_permille: float = ranged(2500.0, **POSITIVE)  # clamp, also sent as 0x6073
    drive_rated_max_permille: float = ranged(3000.0, **POSITIVE)  # the drive's own maximum
    slew_limit_permille_per_s: float = ranged(2.0e6, **POSITIVE)
    i2t_continuous_permille: float = ranged(1000.0, **POSITIVE)  # thermally sustainable current
    i2t_time_constant_s: float = ranged(30.0, **POSITIVE)  # motor winding thermal time constant
    i2t_derated_permille: float = ranged(1000.0, **POSITIVE)  # limit once the i²t budget is spent
    stale_feedback_cycles: int = ranged(3, lo=1, hi=1000)  # lockstep (and sim): cycles
    # Real time: a process stall of a few ms (seen here: up to 6 ms) must not read as a lost
    # device, so staleness is judged over this time instead; a lost device also stops its
    # heartbeat, which the heartbeat consumer detects on its own.
    realtime_stale_feedback_ms: float = ranged(50.0, **POSITIVE)
    deadline_tolerance_us: float = ranged(10_000.0, **POSITIVE)  # later than this: a miss
    overrun_streak_cycles: int = ranged(20, lo=1, hi=100000)
    max_deflection_deg: float = ranged(30.0, **POSITIVE)  # |θ − q|
    # Trip limits of the link (q from hanging down). ±135°: 45° past horizontal on either
    # side, short of upright (±180°), where gravity no longer pulls the link back and a bench
    # arm meets its end stops; the paper's scenarios (0 → 90°) stay well inside.
    link_min_deg: float = ranged(-135.0, lo=-360.0, hi=360.0)
    link_max_deg: float = ranged(135.0, lo=-360.0, hi=360.0)
    # q_d is clamped this far inside the trip limits (so a reference never trips the run)
    reference_margin_deg: float = ranged(5.0, lo=0.0, hi=90.0)
    max_link_speed_dps: float = ranged(1500.0, **POSITIVE)
    # Frozen encoder: one position bit-identical this many fresh cycles while the other moved
    frozen_feedback_cycles: int = ranged(20, lo=2, hi=100000)
    frozen_travel_deg: float = ranged(3.0, **POSITIVE)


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
    threshold_nm: float = ranged(6.0, **POSITIVE)
    confirm_cycles: int = ranged(3, lo=1, hi=1000)  # samples in a row above the threshold
    # Real time on a jittery host: a contact must last this long (at least confirm_cycles)
    realtime_confirm_ms: float = ranged(15.0, **NONNEG)
    release_nm: float = ranged(3.0, **POSITIVE)
    # the payload range the estimate may take, as ratios to the nominal load
    min_load_ratio: float = ranged(0.2, lo=0.05, hi=1.0)
    max_load_ratio: float = ranged(5.0, lo=1.0, hi=20.0)
    residual_gain_rad_s: float = ranged(100.0, **POSITIVE)  # K_o, bandwidth of the residual
    payload_time_constant_s: float = ranged(2.0, **POSITIVE)  # τ_ρ of the payload estimate
    prior_weight_nm2: float = ranged(1.0, **POSITIVE)  # ε: weight of the prior ρ = 1, (N·m)²
    # current limit while in contact (the lower of this and safety.current_limit_permille)
    contact_current_permille: float = ranged(300.0, **POSITIVE)
    retreat_speed_dps: float = ranged(20.0, **NONNEG)
    max_retreat_deg: float = ranged(15.0, **NONNEG)
    release_time_s: float = ranged(1.0, **NONNEG)
    approach_speed_dps: float = ranged(10.0, **POSITIVE)


@dataclass(frozen=True)
class FaultsConfig:
    """Fault injection (the spec format: sea_hil/injection.py); empty: none. ``--faults SPEC``
    sets it."""

    spec: str = ""  # e.g. "drop=0.01,emcy=0x2310@1.5,wall=45:5000,load=2.25@1"
    seed: int = ranged(1, lo=0, hi=2**63 - 1)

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

    speed_dps: float = ranged(30.0, lo=0.0, hi=360.0, open_lo=True)  # peak reference speed, °/s
    accel_dps2: float = ranged(60.0, lo=0.0, hi=3600.0, open_lo=True)  # peak reference accel., °/s²
    tolerance_deg: float = ranged(0.5, lo=0.0, hi=10.0)  # closer than this: no approach, °
    dwell_s: float = ranged(0.5, lo=0.0, hi=60.0)  # hold before and after the move, s


@dataclass(frozen=True)
class ScenarioConfig:
    trajectory: TrajectoryKind = "step"
    target_deg: float = ranged(90.0, lo=-180.0, hi=180.0)  # step/ramp end point, sine amplitude
    # q_d before the step (sine centre), °; "measured": where the link is at enable
    start_deg: float | Literal["measured"] = ranged(0.0, lo=-180.0, hi=180.0)
    step_time_s: float = ranged(0.0, **NONNEG)
    ramp_speed_dps: float = ranged(90.0, **POSITIVE)
    sine_frequency_hz: float = ranged(0.5, **POSITIVE)
    file: str | None = None  # CSV of t_s,q_d_deg for trajectory "file"
    duration_s: float = ranged(3.0, lo=0.01, hi=86400.0)


@dataclass(frozen=True)
class IdentityConfig:
    """0x1018 a device must report, else bring-up refuses it (exit 3); null: any value."""

    vendor_id: int | None = ranged(None, lo=0, hi=2**32 - 1)
    product_code: int | None = ranged(None, lo=0, hi=2**32 - 1)
    revision: int | None = ranged(None, lo=0, hi=2**32 - 1)


@dataclass(frozen=True)
class CanConfig:
    """CANopen node ids and timing (defaults: ARCHITECTURE.md, "CAN object map")."""

    drive_node: int = ranged(1, lo=1, hi=127)
    encoder_node: int = ranged(2, lo=1, hi=127)
    controller_node: int = ranged(127, lo=1, hi=127)  # the controller's heartbeat id
    heartbeat_period_ms: int = ranged(100, lo=1, hi=65535)  # 0x1017 of every node
    heartbeat_timeout_ms: int = ranged(300, lo=1, hi=65535)  # 0x1016: consumer time
    sdo_timeout_s: float = ranged(0.5, **POSITIVE)
    feedback_timeout_s: float = ranged(1.0, **POSITIVE)  # lockstep: wait for TPDOs this long
    # EDS/DCF files of the devices (relative to the working directory); None: ours, shipped in
    # drivers/ (cia402/sea_drive.eds, cia406/link_encoder.eds). The host plans its PDOs from them.
    drive_eds: str | None = None
    encoder_eds: str | None = None
    drive_identity: IdentityConfig = field(default_factory=IdentityConfig)
    encoder_identity: IdentityConfig = field(default_factory=IdentityConfig)
    # 0x6000 bit 0: the link encoder counts against the link's positive direction (mounting)
    encoder_invert_direction: bool = False
    # 0x6003 at bring-up: the link position then reads this (the link zero); null: no preset
    encoder_preset_increments: int | None = ranged(None, lo=-(2**31), hi=2**31 - 1)


DEFAULT_BITRATE = 1_000_000  # bit/s: what a bus gets, and bus-load figures assume, unless set

#: The type of a python-can keyword option (``bus.options``, ``--bus-option KEY=VALUE``).
BusOption = str | int | float | bool


@dataclass(frozen=True)
class BusConfig:
    """The python-can bus as the YAML wrote it, in python-can's keyword names; None: not
    written (the command line, then python-can's own configuration decide; there is no
    built-in bus). The command-line flags override each key."""

    interface: str | None = None  # e.g. socketcan, pcan, slcan
    channel: str | None = None  # e.g. can0
    bitrate: int | None = ranged(None, lo=10_000, hi=1_000_000)  # bit/s (nominal)
    fd: bool | None = None  # open the bus in CAN FD mode (frames stay classic CANopen)
    options: dict[str, BusOption] = field(default_factory=dict)  # more can.Bus keywords

    @property
    def bitrate_or_default(self) -> int:
        """The bitrate, bit/s: the one set, else DEFAULT_BITRATE (for bus-load figures)."""
        return DEFAULT_BITRATE if self.bitrate is None else self.bitrate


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
        validate(build(Config, data, src, "", _REPLACED), src)  # each file is checked on its own
        _merge(merged, data)
    source = " + ".join(str(p) for p in paths) or "<defaults>"
    return validate(build(Config, merged, source, "", _REPLACED), source)


def _merge(into: dict[str, Any], data: Mapping[str, Any]) -> None:
    for key, value in data.items():
        if isinstance(value, Mapping) and isinstance(into.get(key), dict):
            _merge(into[key], value)
        else:
            into[key] = dict(value) if isinstance(value, Mapping) else value


def parse_config(text: str, source: str = "<string>") -> Config:
    """Parse YAML text into a validated Config; see :func:`load_config`."""
    return validate(build(Config, _parse_yaml(text, source), source, "", _REPLACED), source)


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
    return validate(build(Config, data, source, "", _REPLACED), source)


def to_dict(cfg: Any) -> dict[str, Any]:
    """Plain nested dict of a config dataclass (YAML-ready)."""
    out: dict[str, Any] = dataclasses.asdict(cfg)
    return out


def to_yaml(cfg: Config) -> str:
    """The resolved configuration as YAML text (what ``sea-hil config check`` prints)."""
    return yaml.safe_dump(to_dict(cfg), sort_keys=False, default_flow_style=False)


# keys that were removed: what replaces them ({} is the value given)
_REPLACED = {
    "controller.velocity_cutoff_rad_s": "replaced by controller.estimator (for the old "
    "behaviour: kind: difference, bandwidth_rad_s: {}); see CHANGELOG",
}


def validate(cfg: Config, source: str) -> Config:
    """Check ranges and cross-field rules; returns ``cfg`` or raises ConfigError."""
    check_ranges(cfg, source)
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
    if c.estimator.kind == "observer" and c.estimator.bandwidth_rad_s <= 0.0:
        raise ConfigError(
            f"{source}: controller.estimator.bandwidth_rad_s: must be > 0 for kind 'observer'"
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
