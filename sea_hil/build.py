"""Configuration → objects: the plant model, the controller, the guard, the reference."""

from __future__ import annotations

import math
from collections.abc import Sequence

from sea_hil.approach import FirstMotion, first_motion
from sea_hil.config import Config
from sea_hil.control.base import Controller, NominalPlant, Timing
from sea_hil.control.estimators import EstimatorSpec, link_bandwidth
from sea_hil.control.l1rrc import L1Params, L1RrcController
from sea_hil.control.rrc import RrcController
from sea_hil.cycle import ControlCycle
from sea_hil.errors import UsageError
from sea_hil.model.schedule import ScheduledSeaModel
from sea_hil.model.sea import SeaModel, SeaParams
from sea_hil.safety.collision import CollisionMonitor, CollisionParams
from sea_hil.safety.guard import Guard
from sea_hil.safety.limiter import CurrentLimiter
from sea_hil.safety.watchdog import Watchdog, WatchdogLimits
from sea_hil.sampling import SampleSchedule
from sea_hil.trajectory import Reference, reference, start_rad


def nominal_plant(cfg: Config) -> NominalPlant:
    """The plant the controller assumes: Table 1 with the nominal load."""
    p = cfg.plant
    return NominalPlant(
        motor_inertia_kg_m2=p.motor_inertia_kg_m2,
        link_inertia_kg_m2=p.link_inertia_kg_m2,
        spring_nm_per_rad=p.spring_stiffness_nm_per_rad,
        gravity_torque_nm=p.gravity_torque_nm,
    )


def estimator_spec(cfg: Config) -> EstimatorSpec:
    """``controller.estimator``; the observer's link axis scaled by the encoders' resolutions."""
    e, enc = cfg.controller.estimator, cfg.encoders
    if e.kind == "difference":
        return EstimatorSpec(e.kind, e.bandwidth_rad_s)
    link = link_bandwidth(
        e.bandwidth_rad_s, enc.motor_increments_per_rev, enc.link_increments_per_rev
    )
    return EstimatorSpec(e.kind, e.bandwidth_rad_s, link)


def make_controller(cfg: Config) -> Controller:
    c = cfg.controller
    timing = Timing(
        period_s=c.period_s,
        dob_bandwidth_rad_s=c.dob_bandwidth_rad_s,
        estimator=estimator_spec(cfg),
        actuation_delay_cycles=c.actuation_delay_cycles,
    )
    plant = nominal_plant(cfg)
    if c.kind == "rrc":
        return RrcController(plant, timing)
    params = L1Params(c.l1.filter_T_s, c.l1.adaptive_gain, c.kind == "l1rrc-gc")
    return L1RrcController(plant, timing, params)


def sea_params(cfg: Config) -> SeaParams:
    """The true plant; a ``wall=`` item of ``faults.spec`` replaces ``plant.wall``."""
    p = cfg.plant
    w = p.wall
    wall_deg, wall_ke = w.position_deg, w.stiffness_nm_per_rad
    spec_wall = cfg.faults.plan.wall
    if spec_wall is not None:
        wall_deg, wall_ke = spec_wall
    return SeaParams(
        motor_inertia_kg_m2=p.motor_inertia_kg_m2,
        nominal_link_inertia_kg_m2=p.link_inertia_kg_m2,
        spring_nm_per_rad=p.spring_stiffness_nm_per_rad,
        nominal_gravity_torque_nm=p.gravity_torque_nm,
        nominal_load_kg=p.nominal_load_kg,
        load_kg=p.load_kg,
        torque_constant_nm_per_permille=p.torque_constant_nm_per_permille,
        viscous_friction_nm_s_per_rad=p.viscous_friction_nm_s_per_rad,
        coulomb_friction_nm=p.coulomb_friction_nm,
        current_loop_bandwidth_rad_s=p.current_loop_bandwidth_rad_s,
        wall_position_rad=None if wall_deg is None else math.radians(wall_deg),
        wall_stiffness_nm_per_rad=wall_ke,
        wall_damping_nm_s_per_rad=w.damping_nm_s_per_rad,
    )


def make_model(cfg: Config) -> SeaModel:
    """The true plant, at rest at its initial position (holding its own gravity).

    With ``load=KG@T`` items in ``faults.spec`` the load changes at those times, and a
    ``wall=…@T+D`` item's wall is there only in its window (the same model serves ``sim`` and
    the emulator, so both see the same plant).
    """
    params, period_s, substeps = sea_params(cfg), cfg.controller.period_s, cfg.plant.substeps
    loads = cfg.faults.plan.load_changes()
    window = cfg.faults.plan.wall_window_ns()
    model = (
        ScheduledSeaModel(params, period_s, substeps, loads, window)
        if loads or window is not None
        else SeaModel(params, period_s, substeps)
    )
    model.reset(model.static_state(math.radians(cfg.plant.initial_position_deg)))
    return model


def make_schedule(cfg: Config, replay_errors_ns: Sequence[int] = ()) -> SampleSchedule:
    """The sample schedule of ``cfg``'s timing faults (``sea_hil.sampling``); nominal without.

    ``jitter=replay:PATH`` needs the recorded wake-up errors: read into the plan by the CLI
    (``sea_hil.record.timing_replay.read_replays``) or given as ``replay_errors_ns`` (ns);
    without them it is a UsageError.
    """
    schedule = SampleSchedule(
        round(cfg.controller.period_s * 1e9), cfg.faults.plan, cfg.faults.seed, replay_errors_ns
    )
    if not schedule.replay_ready:
        raise UsageError(f"{schedule.replays[0].path}: jitter=replay needs the errors of "
                         f"that log's /sea/timing, read by the caller")  # fmt: skip
    return schedule


def make_guard(cfg: Config, realtime: bool = False) -> Guard:
    """The safety guard; ``realtime`` judges stale feedback by time rather than by cycles."""
    s = cfg.safety
    stale = s.stale_feedback_cycles
    if realtime:
        stale = max(stale, math.ceil(s.realtime_stale_feedback_ms * 1e-3 / cfg.controller.period_s))
    limits = WatchdogLimits(
        stale_feedback_cycles=stale,
        overrun_streak_cycles=s.overrun_streak_cycles,
        max_deflection_rad=math.radians(s.max_deflection_deg),
        link_min_rad=math.radians(s.link_min_deg),
        link_max_rad=math.radians(s.link_max_deg),
        max_link_speed_rad_s=math.radians(s.max_link_speed_dps),
        frozen_cycles=s.frozen_feedback_cycles,
        frozen_travel_rad=math.radians(s.frozen_travel_deg),
    )
    limiter = CurrentLimiter(
        limit_permille=s.current_limit_permille,
        slew_permille_per_s=s.slew_limit_permille_per_s,
        period_s=cfg.controller.period_s,
        continuous_permille=s.i2t_continuous_permille,
        time_constant_s=s.i2t_time_constant_s,
        derated_permille=s.i2t_derated_permille,
    )
    return Guard(
        Watchdog(limits),
        limiter,
        cfg.plant.torque_constant_nm_per_permille,
        cfg.controller.period_s,
        make_collision_monitor(cfg, realtime),
    )


def make_collision_monitor(cfg: Config, realtime: bool = False) -> CollisionMonitor | None:
    """The collision monitor of ``cfg.collision`` (None when disabled), on the nominal plant
    the controller assumes; the same detector for every controller."""
    c, p = cfg.collision, cfg.plant
    confirm = c.confirm_cycles
    if realtime:
        confirm = max(confirm, math.ceil(c.realtime_confirm_ms * 1e-3 / cfg.controller.period_s))
    if not c.enabled:
        return None
    return CollisionMonitor(
        CollisionParams(
            period_s=cfg.controller.period_s,
            link_inertia_kg_m2=p.link_inertia_kg_m2,
            spring_nm_per_rad=p.spring_stiffness_nm_per_rad,
            gravity_torque_nm=p.gravity_torque_nm,
            nominal_load_kg=p.nominal_load_kg,
            stop=c.reaction == "stop",
            threshold_nm=c.threshold_nm,
            confirm_cycles=confirm,
            release_nm=c.release_nm,
            min_load_ratio=c.min_load_ratio,
            max_load_ratio=c.max_load_ratio,
            residual_gain_rad_s=c.residual_gain_rad_s,
            payload_time_constant_s=c.payload_time_constant_s,
            prior_weight_nm2=c.prior_weight_nm2,
            contact_current_permille=c.contact_current_permille,
            retreat_speed_rad_s=math.radians(c.retreat_speed_dps),
            release_time_s=c.release_time_s,
            approach_speed_rad_s=math.radians(c.approach_speed_dps),
            max_retreat_rad=math.radians(c.max_retreat_deg),
        )
    )


def reference_limits_rad(cfg: Config) -> tuple[float, float]:
    """The soft limits of q_d, rad: the trip limits less ``safety.reference_margin_deg``."""
    s = cfg.safety
    return (math.radians(s.link_min_deg + s.reference_margin_deg),
            math.radians(s.link_max_deg - s.reference_margin_deg))  # fmt: skip


def make_first_motion(cfg: Config, measured_rad: float) -> FirstMotion | None:
    """The approach from the link's measured position at enable to the scenario's start
    (``cfg.approach``), clamped to the soft limits; None: already there (or ``start_deg:
    measured``), the scenario runs at once."""
    a = cfg.approach
    lo, hi = reference_limits_rad(cfg)
    start = min(max(start_rad(cfg.scenario, measured_rad), lo), hi)
    tolerance, speed = math.radians(a.tolerance_deg), math.radians(a.speed_dps)
    return first_motion(measured_rad, start, tolerance, speed, math.radians(a.accel_dps2),
                        a.dwell_s)  # fmt: skip


def begin_run(
    cfg: Config, cycle: ControlCycle, q_rad: float, theta_rad: float
) -> FirstMotion | None:
    """The start of a run over CAN (and of its replay), at the measured (q, θ) of enable:
    ``start_deg: measured`` bases the scenario there and starts the controller holding the
    link; otherwise the first motion, if the link is away from the start, is begun on
    ``cycle``. Returns that first motion (None: the scenario runs at once)."""
    sc = cfg.scenario
    if sc.start_deg == "measured":
        if sc.trajectory != "file":  # a file's reference does not depend on the start
            cycle.reference = reference(sc, q_rad)
        cycle.controller.reset(at=(q_rad, theta_rad))
        return None
    motion = make_first_motion(cfg, q_rad)
    if motion is not None:
        cycle.begin(motion, q_rad, theta_rad)
    return motion


def make_cycle(cfg: Config, realtime: bool = False, ref: Reference | None = None) -> ControlCycle:
    """The control cycle of ``cfg`` (controller, guard, reference), as every run steps it:
    ``sim``, ``run``, replay, the benchmarks and the tests. ``realtime`` judges stale
    feedback by time (``make_guard``); ``ref`` replaces the scenario's reference (replay).
    ``start_deg: measured`` starts at ``plant.initial_position_deg`` (where ``sim``'s link
    is); a run over CAN replaces the reference once it has measured the link."""
    initial = math.radians(cfg.plant.initial_position_deg)
    return ControlCycle(
        make_controller(cfg),
        make_guard(cfg, realtime=realtime),
        reference(cfg.scenario, initial) if ref is None else ref,
        round(cfg.controller.period_s * 1e9),
        cfg.plant.spring_stiffness_nm_per_rad,
        reference_limits_rad(cfg),
    )
