"""Property tests of the transport decoder: any bytes a peer may send, and any valid message
of each schema with its JSON broken in one to three places, decode to a message or raise
`MessageError` (an `UnsnapError`), never another exception: a malformed packet must never
kill the controller's or the operator's receive loop."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.fuzz import ANY_VALUE, PROPERTY_SETTINGS, broken
from unsnap.teleop.phases import Failure, Phase
from unsnap.teleop.transport.errors import MessageError
from unsnap.teleop.transport.messages import (
    AFFORDANCES,
    HAND_COMMAND,
    OPERATOR_VIEW,
    PHASE,
    ROBOT_STATE,
    SCHEMAS,
    PhaseStatus,
    affordances,
)
from unsnap.teleop.transport.schema import Schema
from unsnap.teleop.view import HandCommand

from .helpers import pose, robot_state, view

_V = view(2.5, seed=3)
VALID: dict[str, bytes] = {
    HAND_COMMAND.name: HAND_COMMAND.encode(
        HandCommand(1.5, pose(np.random.default_rng(2)), True, "right"), seq=3, reply_to=2
    ),
    OPERATOR_VIEW.name: OPERATOR_VIEW.encode(_V, seq=4),
    ROBOT_STATE.name: ROBOT_STATE.encode(robot_state(), seq=5),
    PHASE.name: PHASE.encode(PhaseStatus(2.0, Phase.PULL, "left", Failure.ESTOP, "n"), seq=6),
    AFFORDANCES.name: AFFORDANCES.encode(affordances(_V), seq=7),
}
NAMES = sorted(SCHEMAS)


def _finite_floats(value: Any) -> bool:
    """Whether every float in a decoded message (arrays, dataclasses, dicts) is finite."""
    if isinstance(value, np.ndarray):
        return bool(np.isfinite(value).all())
    if isinstance(value, float):
        return math.isfinite(value)
    if hasattr(value, "__dataclass_fields__"):
        return all(_finite_floats(getattr(value, f)) for f in value.__dataclass_fields__)
    if isinstance(value, dict):
        return all(_finite_floats(v) for v in value.values())
    if isinstance(value, tuple | list):
        return all(_finite_floats(v) for v in value)
    return True


def _decode(schema: Schema[Any], data: bytes) -> None:
    try:
        value, env = schema.decode(data)
    except MessageError:
        return
    assert env.schema == schema.name and 1 <= env.version <= schema.version
    # NaN and infinity are not numbers any receiver can act on (the wire format says so):
    # a message that decodes carries none, except the hand command's explicit null target.
    assert _finite_floats(value), value


def test_the_valid_messages_decode():
    for name, data in VALID.items():
        _decode(SCHEMAS[name], data)
        SCHEMAS[name].decode(data)  # and not by raising


@PROPERTY_SETTINGS
@given(name=st.sampled_from(NAMES), data=st.binary(max_size=200))
def test_any_bytes_decode_or_raise_message_error(name, data):
    _decode(SCHEMAS[name], data)


@PROPERTY_SETTINGS
@given(name=st.sampled_from(NAMES), value=ANY_VALUE)
def test_any_json_value_decodes_or_raises_message_error(name, value):
    _decode(SCHEMAS[name], json.dumps(value).encode())


@PROPERTY_SETTINGS
@given(data=st.data(), name=st.sampled_from(NAMES))
def test_a_broken_message_of_each_schema_decodes_or_raises_message_error(data, name):
    doc = data.draw(broken(json.loads(VALID[name])))
    # json.dumps writes NaN and Infinity tokens and integers of any size, which a
    # hand-written or foreign sender may put on the wire; json.loads reads them.
    _decode(SCHEMAS[name], json.dumps(doc).encode())


def _hand(**changes: Any) -> bytes:
    doc = json.loads(VALID[HAND_COMMAND.name])
    for key, v in changes.items():
        if key in doc["body"]:
            doc["body"][key] = v
        else:
            doc[key] = v
    return json.dumps(doc).encode()


ESCAPED = {
    "nested 100000 deep": b"[" * 100_000,
    "t beyond float": _hand(t=10**400),
    "target beyond float": _hand(T_world_target=[[10**400] * 4] * 4),
    "stamp beyond float": _hand(stamp=-(10**400)),
}
"""Packets the property tests found to raise something other than MessageError (in
teleop/transport/schema.py read_envelope: RecursionError from json.loads; codec.py
number_in / array_in and the envelope's stamp: OverflowError from float()); now each a
MessageError."""


@pytest.mark.parametrize("case", sorted(ESCAPED))
def test_packets_the_property_tests_found_raise_message_error(case):
    with pytest.raises(MessageError):
        HAND_COMMAND.decode(ESCAPED[case])
