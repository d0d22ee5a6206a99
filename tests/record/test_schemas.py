"""The channel schemas are valid JSON Schema objects and the encoders' output obeys them."""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st
from jsonschema import Draft202012Validator
from jsonschema.exceptions import ValidationError
from record_child import make_frames, make_state, make_timing

from sea_hil.record.schemas import (
    CAN_FRAMES,
    EVENTS,
    JOINT_STATES,
    STANDARD_CHANNELS,
    STATE,
    STATE_FIELDS,
    TIMING,
    JointState,
    JointStates,
    LogEvent,
    LogLevel,
)


def roundtrip(encoded: dict[str, Any]) -> Any:
    """What a reader gets back: strict JSON (no NaN), parsed again."""
    return json.loads(json.dumps(encoded, allow_nan=False))


@pytest.mark.parametrize("spec", STANDARD_CHANNELS, ids=lambda s: s.topic)
def test_schema_is_a_valid_object_schema(spec: Any) -> None:
    Draft202012Validator.check_schema(spec.schema)
    assert spec.schema["type"] == "object"
    assert spec.schema.get("title", spec.schema_name) == spec.schema_name


def test_foxglove_schema_names() -> None:
    assert EVENTS.schema_name == "foxglove.Log"
    assert JOINT_STATES.schema_name == "foxglove.JointStates"
    assert [int(level) for level in LogLevel] == [0, 1, 2, 3, 4, 5]


def test_state_encoder_reads_every_field_by_name() -> None:
    encoded = roundtrip(STATE.encode(make_state(0)))
    assert list(encoded) == [f.name for f in STATE_FIELDS]
    assert encoded["sigma1"] is None  # NaN at k = 0
    assert encoded["sigma2"] == [0.1, 0.2, None]  # inf at k = 0
    assert encoded["safety_status"] == "TRIPPED"
    Draft202012Validator(STATE.schema).validate(encoded)


floats = st.floats(allow_nan=True, allow_infinity=True)


@given(
    values=st.lists(floats, min_size=len(STATE_FIELDS), max_size=len(STATE_FIELDS)),
    vectors=st.tuples(
        st.lists(floats, min_size=3, max_size=3), st.lists(floats, min_size=4, max_size=4)
    ),
    cycle=st.integers(0, 2**40),
    flags=st.tuples(st.booleans(), st.booleans()),
    reason=st.none() | st.text(max_size=20),
)
def test_any_state_encodes_to_valid_strict_json(
    values: list[float],
    vectors: tuple[list[float], list[float]],
    cycle: int,
    flags: tuple[bool, bool],
    reason: str | None,
) -> None:
    state = dataclasses.replace(
        make_state(1),
        **{
            f.name: v for f, v in zip(STATE_FIELDS, values, strict=True) if f.kind.value == "number"
        },
        cycle=cycle,
        sigma2=tuple(vectors[0]),
        x_hat=tuple(vectors[1]),
        limiter_clamped=flags[0],
        limiter_slew_limited=flags[1],
        fault_reason=reason,
    )
    encoded = roundtrip(STATE.encode(state))
    Draft202012Validator(STATE.schema).validate(encoded)
    for field, value in zip(STATE_FIELDS, values, strict=True):
        if field.kind.value == "number":
            assert encoded[field.name] == (value if math.isfinite(value) else None)


def test_state_vector_of_wrong_length_is_refused() -> None:
    with pytest.raises(ValueError, match="expected 3 numbers"):
        STATE.encode(dataclasses.replace(make_state(1), sigma2=(1.0, 2.0)))


def test_timing_and_frames_validate() -> None:
    Draft202012Validator(TIMING.schema).validate(roundtrip(TIMING.encode(make_timing(999))))
    validator = Draft202012Validator(CAN_FRAMES.schema)
    frames = [roundtrip(CAN_FRAMES.encode(f)) for f in make_frames(0x1234)]
    for frame in frames:
        validator.validate(frame)
    assert frames[2] == {
        "t_ns": 0x1234 * 1_000_000 + 150_000,
        "id": 0x181,
        "is_extended": False,
        "dlc": 8,
        "data": "3412000000000000",
        "direction": "rx",
    }
    assert frames[0]["data"] == "" and frames[0]["direction"] == "tx"


def test_log_event_is_a_foxglove_log() -> None:
    event = LogEvent(
        3_000_000_123, LogLevel.ERROR, "watchdog tripped", "controller", "guard.py", 42
    )
    encoded = roundtrip(EVENTS.encode(event))
    Draft202012Validator(EVENTS.schema).validate(encoded)
    assert encoded["timestamp"] == {"sec": 3, "nsec": 123}
    assert encoded["level"] == 4
    with pytest.raises(ValidationError):
        Draft202012Validator(EVENTS.schema).validate({**encoded, "level": 7})


def test_joint_states_leave_out_non_finite_numbers() -> None:
    states = JointStates(
        1_500_000_000,
        (JointState("link", 0.3, math.nan, 1.2), JointState("motor", 0.31, 2.0, math.inf)),
    )
    encoded = roundtrip(JOINT_STATES.encode(states))
    Draft202012Validator(JOINT_STATES.schema).validate(encoded)
    assert encoded == {
        "timestamp": {"sec": 1, "nsec": 500_000_000},
        "joints": [
            {"name": "link", "position": 0.3, "effort": 1.2},
            {"name": "motor", "position": 0.31, "velocity": 2.0},
        ],
    }
