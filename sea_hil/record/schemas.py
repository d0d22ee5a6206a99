"""JSON schemas and encoders of the sea-hil MCAP channels.

Every channel carries JSON (message encoding ``json``) described by a JSON Schema (schema
encoding ``jsonschema``) whose root is ``"type": "object"``.

=================  ======================  ===============================================
topic              schema name             payload handed to ``Recorder.put``
=================  ======================  ===============================================
``/sea/state``     ``sea_hil.State``       any object with the attributes in STATE_FIELDS
``/sea/timing``    ``sea_hil.Timing``      any object with the attributes in TIMING_FIELDS
``/can/frames``    ``sea_hil.CanFrame``    ``CanFrame`` (or a plain tuple in its order)
``/sea/events``    ``foxglove.Log``        ``LogEvent`` (or a plain tuple in its order)
``/joint_states``  ``foxglove.JointStates``  ``JointStates``
=================  ======================  ===============================================

``foxglove.Log`` and ``foxglove.JointStates`` are Foxglove's own well-known schemas (the
core fields of the foxglove-sdk JSON Schemas), so Foxglove's Log panel and 3D/plot panels
recognise them.

Non-finite floats: JSON has no NaN or infinity. In the sea_hil schemas every number field
is typed ``["number", "null"]`` and a NaN/±inf is written as ``null``. In
``foxglove.JointStates``, whose numbers are optional, a non-finite value is left out.

Encoders run on the recorder's writer thread, never on the control loop.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from enum import Enum, IntEnum
from typing import Any, NamedTuple

from sea_hil.record.recorder import Channel, ChannelSpec, RecordSink

_DRAFT = "https://json-schema.org/draft/2020-12/schema"
#: Versions of the event schema (``events.Event``, on /sea/events) and of /sea/timing;
#: bumped when a field changes meaning or goes (adding an optional field keeps them).
EVENT_SCHEMA = "sea_hil.event/1"
TIMING_SCHEMA = "sea_hil.timing/1"


class Kind(Enum):
    """JSON type of a flat record field."""

    NUMBER = "number"  # int or float; NaN/±inf → null
    INTEGER = "integer"
    BOOLEAN = "boolean"
    STRING = "string"  # str, or an Enum (written as its name)
    OPTIONAL_STRING = "string?"  # as STRING, or None → null
    VECTOR = "vector"  # fixed-length sequence of NUMBER


class Field(NamedTuple):
    """One field of a flat record: its name (= the payload's attribute), type and meaning."""

    name: str
    kind: Kind
    description: str
    size: int = 0  # element count, for Kind.VECTOR only


_N, _I, _B = Kind.NUMBER, Kind.INTEGER, Kind.BOOLEAN
_S, _OS, _V = Kind.STRING, Kind.OPTIONAL_STRING, Kind.VECTOR

#: ``/sea/state``: one record per control cycle. The runtime's CycleRecord has exactly
#: these attribute names; this table is the single place that defines them.
STATE_FIELDS: tuple[Field, ...] = (
    Field("t_s", _N, "sample time of the cycle, s since the run's start"),
    Field("cycle", _I, "cycle counter k, 0 at the first cycle"),
    Field("q_rad", _N, "link position q, rad (measured from hanging down)"),
    Field("dq_rad_s", _N, "link speed, rad/s"),
    Field("theta_rad", _N, "motor position θ referred to the link side, rad"),
    Field("dtheta_rad_s", _N, "motor speed referred to the link side, rad/s"),
    Field("q_d_rad", _N, "link position reference, rad"),
    Field("current_cmd_permille", _N, "motor current sent to the drive, ‰ of rated current"),
    Field("current_meas_permille", _N, "measured motor current, ‰ of rated current"),
    Field("current_limit_permille", _N, "current limit in force this cycle, ‰ of rated"),
    Field("spring_torque_nm", _N, "spring torque K_f·(θ − q), N·m"),
    Field("sigma1", _N, "σ̂1, matched disturbance estimate, rad/s²"),
    Field("sigma2", _V, "σ̂2 = (σ̂21, σ̂22, σ̂23), unmatched disturbance estimate", 3),
    Field("x_hat", _V, "state predictor x̂", 4),
    Field("u1", _N, "state-feedback part of the control input u, rad/s²"),
    Field("u2", _N, "adaptive part of the control input u, rad/s²"),
    Field("limiter_clamped", _B, "the current limiter clamped the command this cycle"),
    Field("limiter_slew_limited", _B, "the current limiter slew-limited the command"),
    Field("limiter_derate", _N, "i²t derate factor applied to the limit, 1 = none, 0..1"),
    Field("safety_status", _S, "watchdog/safety state (an Enum is written as its name)"),
    Field("fault_reason", _OS, "why the safety layer tripped; null while it has not"),
    # what ``sea-hil replay`` needs to feed the logged observations back, bit for bit
    Field("t_ns", _I, "sample time of the cycle, integer ns since the run's start"),
    Field("fresh", _B, "new feedback arrived for this cycle (false: the last sample is held)"),
    Field("torque_request_nm", _N, "the controller's motor torque command before limits, N·m"),
    Field("torque_cmd_nm", _N, "the motor torque sent after the safety limits, N·m"),
    Field("phase", _S, "run phase: hold, approach, settle (the first motion) or scenario"),
    Field("reference_clamped", _B, "q_d was beyond a soft limit and clamped to it"),
    # the collision monitor (sea_hil/safety/collision.py)
    Field("collision_state", _S, "collision monitor: free, contact, recover (off: none)"),
    Field("contact_torque_estimate_nm", _N, "external link torque estimate τ̂, N·m"),
    Field("payload_kg_estimate", _N, "payload estimate m̂ of the collision monitor, kg"),
)

#: ``/sea/timing``: one record per control cycle.
TIMING_FIELDS: tuple[Field, ...] = (
    Field("period_error_us", _N, "actual minus nominal cycle start interval, µs"),
    Field("compute_us", _N, "time from feedback complete to command sent, µs"),
    Field("feedback_latency_us", _N, "time from SYNC sent to the last feedback frame, µs"),
    Field("overrun", _B, "the cycle missed its deadline"),
)


def _number(value: Any) -> float | None:
    x = float(value)
    return x if math.isfinite(x) else None


def _text(value: Any) -> str:
    return value.name if isinstance(value, Enum) else str(value)


def _optional_text(value: Any) -> str | None:
    return None if value is None else _text(value)


def _vector(size: int) -> Callable[[Any], list[float | None]]:
    def convert(value: Any) -> list[float | None]:
        out = [_number(x) for x in value]
        if len(out) != size:
            raise ValueError(f"expected {size} numbers, got {len(out)}")
        return out

    return convert


def _field_schema(field: Field) -> dict[str, Any]:
    number = {"type": ["number", "null"]}
    table: dict[Kind, dict[str, Any]] = {
        Kind.NUMBER: number,
        Kind.INTEGER: {"type": "integer"},
        Kind.BOOLEAN: {"type": "boolean"},
        Kind.STRING: {"type": "string"},
        Kind.OPTIONAL_STRING: {"type": ["string", "null"]},
        Kind.VECTOR: {
            "type": "array",
            "items": number,
            "minItems": field.size,
            "maxItems": field.size,
        },
    }
    return {**table[field.kind], "description": field.description}


def flat_schema(title: str, description: str, fields: Sequence[Field]) -> dict[str, Any]:
    """The JSON Schema of a flat record whose properties are ``fields``, all required."""
    return {
        "$schema": _DRAFT,
        "title": title,
        "description": description,
        "type": "object",
        "properties": {f.name: _field_schema(f) for f in fields},
        "required": [f.name for f in fields],
        "additionalProperties": False,
    }


def flat_encoder(fields: Iterable[Field]) -> Callable[[Any], dict[str, Any]]:
    """An encoder reading each field as an attribute of the payload (no ``asdict`` copy)."""
    converters: dict[Kind, Callable[[Any], Any]] = {
        Kind.NUMBER: _number,
        Kind.INTEGER: int,
        Kind.BOOLEAN: bool,
        Kind.STRING: _text,
        Kind.OPTIONAL_STRING: _optional_text,
    }
    plan = tuple(
        (f.name, _vector(f.size) if f.kind is Kind.VECTOR else converters[f.kind]) for f in fields
    )

    def encode(payload: Any) -> dict[str, Any]:
        return {name: convert(getattr(payload, name)) for name, convert in plan}

    return encode


# --- /can/frames ---------------------------------------------------------------------------


class CanFrame(NamedTuple):
    """One CAN frame as the bus saw it; ``bytes`` data, so the value is immutable."""

    t_ns: int  # frame time, ns since the run's start (rx: reception; tx: send call)
    can_id: int  # arbitration id, 11 or 29 bits
    is_extended: bool
    dlc: int
    data: bytes
    is_rx: bool  # True: received by this node; False: sent by it


CAN_FRAME_SCHEMA: dict[str, Any] = {
    "$schema": _DRAFT,
    "title": "sea_hil.CanFrame",
    "description": "A raw CAN frame received or sent by this node",
    "type": "object",
    "properties": {
        "t_ns": {"type": "integer", "minimum": 0, "description": "ns since the run's start"},
        "id": {"type": "integer", "minimum": 0, "maximum": 0x1FFFFFFF},
        "is_extended": {"type": "boolean", "description": "29-bit identifier"},
        "dlc": {"type": "integer", "minimum": 0, "maximum": 64},
        "data": {"type": "string", "pattern": "^([0-9a-f]{2})*$", "description": "hex bytes"},
        "direction": {"enum": ["rx", "tx"]},
    },
    "required": ["t_ns", "id", "is_extended", "dlc", "data", "direction"],
    "additionalProperties": False,
}


def encode_can_frame(frame: Any) -> dict[str, Any]:
    """``CanFrame`` (or a tuple in its field order) → ``sea_hil.CanFrame`` JSON."""
    t_ns, can_id, is_extended, dlc, data, is_rx = frame
    return {
        "t_ns": int(t_ns),
        "id": int(can_id),
        "is_extended": bool(is_extended),
        "dlc": int(dlc),
        "data": bytes(data).hex(),
        "direction": "rx" if is_rx else "tx",
    }


# --- /sea/events: foxglove.Log -------------------------------------------------------------


class LogLevel(IntEnum):
    """foxglove.LogLevel."""

    UNKNOWN = 0
    DEBUG = 1
    INFO = 2
    WARNING = 3
    ERROR = 4
    FATAL = 5


class LogEvent(NamedTuple):
    """An event or fault, written as a ``foxglove.Log`` message (``events.Event.to_log``)."""

    t_ns: int  # event time, ns since the run's start (≥ 0)
    level: int  # a LogLevel
    message: str
    name: str = "sea-hil"  # process or node name
    file: str = ""
    line: int = 0
    kind: str = ""  # an events.EventKind value ("": not written)
    values: tuple[tuple[str, Any], ...] = ()  # the event's figures (key, value)


def _time_schema(description: str) -> dict[str, Any]:
    return {
        "type": "object",
        "title": "time",
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
        "description": description,
    }


def _time(t_ns: int) -> dict[str, int]:
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


#: The foxglove.Log JSON Schema (foxglove-sdk ``schemas/jsonschema/Log.json``, core fields;
#: newer SDKs add the optional ``message_id`` and ``lineage``, which sea-hil does not use).
FOXGLOVE_LOG_SCHEMA: dict[str, Any] = {
    "title": "foxglove.Log",
    "description": "A log message",
    "type": "object",
    "properties": {
        "timestamp": _time_schema("Timestamp of log message"),
        "level": {
            "title": "foxglove.LogLevel",
            "description": "Log level",
            "oneOf": [
                {"title": level.name, "const": int(level), "description": f"{level.name} level"}
                for level in LogLevel
            ],
        },
        "message": {"type": "string", "description": "Log message"},
        "name": {"type": "string", "description": "Process or node name"},
        "file": {"type": "string", "description": "Filename"},
        "line": {"type": "integer", "minimum": 0, "description": "Line number in the file"},
    },
    "required": ["timestamp", "level", "message", "name", "file", "line"],
}
#: ``/sea/events``: foxglove.Log plus the event's ``kind`` and ``values`` (events.EVENT_SCHEMA;
#: Foxglove ignores the extra keys; logs older than it have neither).
SEA_EVENT_LOG_SCHEMA: dict[str, Any] = {
    **FOXGLOVE_LOG_SCHEMA,
    "$comment": f"{EVENT_SCHEMA}: foxglove.Log plus kind and values",
    "properties": {
        **FOXGLOVE_LOG_SCHEMA["properties"],
        "kind": {"type": "string", "description": "what the event is (events.EventKind)"},
        "values": {"type": "object", "description": "the event's figures, SI units"},
    },
}


def encode_log_event(event: Any) -> dict[str, Any]:
    """``LogEvent`` (or a tuple in its field order) → ``foxglove.Log`` JSON."""
    t_ns, level, message, name, file, line, *extra = event
    out: dict[str, Any] = {
        "timestamp": _time(t_ns),
        "level": int(level),
        "message": str(message),
        "name": str(name),
        "file": str(file),
        "line": int(line),
    }
    kind, values = [*extra, "", ()][:2]
    if kind:
        out["kind"] = str(kind)
        out["values"] = {str(k): _json_value(v) for k, v in values}
    return out


def _json_value(value: Any) -> Any:
    """An event value as JSON: a non-finite float as null."""
    if isinstance(value, float):
        return _number(value)
    return value


# --- /joint_states: foxglove.JointStates ---------------------------------------------------


class JointState(NamedTuple):
    """One joint; SI units (rad, rad/s, N·m). A NaN value is left out of the message."""

    name: str
    position: float = math.nan
    velocity: float = math.nan
    effort: float = math.nan


class JointStates(NamedTuple):
    """All joints at one instant."""

    t_ns: int  # sample time, ns since the run's start
    joints: tuple[JointState, ...]


_NAN_NOTE = (
    "Use NaN to indicate that the value is not present if the message definition does not"
    " support optional fields."
)


def _joint_number(description: str) -> dict[str, Any]:
    return {"type": "number", "description": f"{description} {_NAN_NOTE}"}


#: The foxglove.JointStates JSON Schema (foxglove-sdk ``schemas/jsonschema/JointStates.json``),
#: a standard Foxglove schema. sea-hil never writes ``acceleration`` and leaves a non-finite
#: number out rather than writing NaN, which JSON cannot carry.
FOXGLOVE_JOINT_STATES_SCHEMA: dict[str, Any] = {
    "title": "foxglove.JointStates",
    "description": "The state of a set of joints at a given time.",
    "type": "object",
    "properties": {
        "timestamp": _time_schema("Timestamp of the joint states"),
        "joints": {
            "type": "array",
            "items": {
                "title": "foxglove.JointState",
                "description": "The state of a single joint (revolute or prismatic).",
                "type": "object",
                "properties": {
                    "name": {"type": "string", "description": "Joint name"},
                    "position": _joint_number(
                        "Joint position. Radians for revolute joints, meters for prismatic joints."
                    ),
                    "velocity": _joint_number(
                        "Joint velocity. Rad/s for revolute joints, m/s for prismatic joints."
                    ),
                    "acceleration": _joint_number(
                        "Joint acceleration. Rad/s² for revolute joints, m/s² for prismatic joints."
                    ),
                    "effort": _joint_number(
                        "Joint effort (force or torque). Nm for revolute joints, N for prismatic"
                        " joints."
                    ),
                },
                "required": ["name"],
            },
            "description": "Joint states",
        },
    },
    "required": ["timestamp", "joints"],
}


def encode_joint_states(states: Any) -> dict[str, Any]:
    """``JointStates`` → ``foxglove.JointStates`` JSON; non-finite numbers are left out."""
    t_ns, joints = states
    out = []
    for name, *values in joints:
        joint: dict[str, Any] = {"name": str(name)}
        for key, value in zip(("position", "velocity", "effort"), values, strict=True):
            x = _number(value)
            if x is not None:
                joint[key] = x
        out.append(joint)
    return {"timestamp": _time(t_ns), "joints": out}


# --- the standard channels -----------------------------------------------------------------

STATE = ChannelSpec(
    "/sea/state",
    "sea_hil.State",
    flat_schema("sea_hil.State", "State of one control cycle", STATE_FIELDS),
    flat_encoder(STATE_FIELDS),
)
TIMING = ChannelSpec(
    "/sea/timing",
    "sea_hil.Timing",
    {**flat_schema("sea_hil.Timing", "Timing of one control cycle", TIMING_FIELDS),
     "$comment": TIMING_SCHEMA},
    flat_encoder(TIMING_FIELDS),
)
CAN_FRAMES = ChannelSpec("/can/frames", "sea_hil.CanFrame", CAN_FRAME_SCHEMA, encode_can_frame)
EVENTS = ChannelSpec("/sea/events", "foxglove.Log", SEA_EVENT_LOG_SCHEMA, encode_log_event)
JOINT_STATES = ChannelSpec(
    "/joint_states", "foxglove.JointStates", FOXGLOVE_JOINT_STATES_SCHEMA, encode_joint_states
)

STANDARD_CHANNELS: tuple[ChannelSpec, ...] = (STATE, TIMING, CAN_FRAMES, EVENTS, JOINT_STATES)


class SeaChannels(NamedTuple):
    """Handles of the standard channels, for ``Recorder.put``."""

    state: Channel
    timing: Channel
    frames: Channel
    events: Channel
    joint_states: Channel


def add_sea_channels(recorder: RecordSink) -> SeaChannels:
    """Register the five standard channels on ``recorder`` and return their handles."""
    return SeaChannels(*(recorder.add_channel(spec) for spec in STANDARD_CHANNELS))
