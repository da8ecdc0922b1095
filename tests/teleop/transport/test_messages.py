"""Every message schema round-trips exactly; bad or newer messages fail with clear errors."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from unsnap.teleop.phases import Failure, Phase
from unsnap.teleop.transport.errors import MessageError
from unsnap.teleop.transport.messages import (
    AFFORDANCES,
    HAND_COMMAND,
    OPERATOR_VIEW,
    PHASE,
    ROBOT_STATE,
    SCHEMAS,
    Affordances,
    PhaseStatus,
    affordances,
)
from unsnap.teleop.view import HandCommand

from .helpers import pose, robot_state, view


def _same(a, b):
    """Deep equality of message values (dataclasses, dicts, tuples, arrays), exact."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b)
    if hasattr(a, "__dataclass_fields__"):
        return type(a) is type(b) and all(
            _same(getattr(a, f), getattr(b, f)) for f in a.__dataclass_fields__
        )
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list):
        return type(a) is type(b) and len(a) == len(b) and all(map(_same, a, b))
    return type(a) is type(b) and a == b


def test_hand_command_round_trips_with_envelope():
    c = HandCommand(1.234, pose(np.random.default_rng(1)), True, "right")
    data = HAND_COMMAND.encode(c, seq=7, stamp=1700000000.5, sender="abc", reply_to=6)
    back, env = HAND_COMMAND.decode(data)
    assert _same(back, c)
    assert (env.schema, env.version, env.seq, env.stamp, env.sender, env.reply_to) == (
        "unsnap.hand_command",
        1,
        7,
        1700000000.5,
        "abc",
        6,
    )


def test_lost_hand_travels_as_null_and_stays_invalid():
    for target in (None, np.full((4, 4), np.nan)):
        back, _ = HAND_COMMAND.decode(HAND_COMMAND.encode(HandCommand(0.5, target, True, "left")))
        assert back.T_world_target is None and not back.valid and back.grip_closed
        assert (
            json.loads(HAND_COMMAND.encode(HandCommand(0.5, target)))["body"]["T_world_target"]
            is None
        )


def test_operator_view_round_trips_exactly():
    for k, phase in enumerate(Phase):
        v = view(3.5, phase=phase, seed=k)
        back, _ = OPERATOR_VIEW.decode(OPERATOR_VIEW.encode(v))
        assert _same(back, v)


def test_robot_state_round_trips_exactly():
    s = robot_state()
    back, _ = ROBOT_STATE.decode(ROBOT_STATE.encode(s))
    assert _same(back, s)


def test_phase_round_trips_for_every_phase_and_failure():
    for phase in Phase:
        for failure in (None, *Failure):
            p = PhaseStatus(2.0, phase, "left", failure, "note")
            back, _ = PHASE.decode(PHASE.encode(p))
            assert _same(back, p)


def test_affordances_round_trip_and_empty():
    a = affordances(view(1.0))
    assert _same(AFFORDANCES.decode(AFFORDANCES.encode(a))[0], a)
    empty = Affordances(0.0, "right", (), (), False)
    assert _same(AFFORDANCES.decode(AFFORDANCES.encode(empty))[0], empty)


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=60, deadline=None)
@given(
    t=finite,
    values=st.lists(finite, min_size=16, max_size=16),
    grip=st.booleans(),
    arm=st.text(max_size=8),
)
def test_any_finite_float_round_trips_bit_for_bit(t, values, grip, arm):
    T = np.array(values).reshape(4, 4)
    c = HandCommand(t, T, grip, arm)
    back, _ = HAND_COMMAND.decode(HAND_COMMAND.encode(c))
    assert back.t == t and np.array_equal(back.T_world_target, T) and back.arm == arm


def test_every_schema_is_registered_with_version_1():
    assert set(SCHEMAS) == {
        "unsnap.hand_command",
        "unsnap.operator_view",
        "unsnap.robot_state",
        "unsnap.phase",
        "unsnap.affordances",
    }
    assert all(s.version == 1 for s in SCHEMAS.values())


def _tamper(data: bytes, **changes) -> bytes:
    obj = json.loads(data)
    for k, v in changes.items():
        if k.startswith("body."):
            obj["body"][k[5:]] = v
        else:
            obj[k] = v
    return json.dumps(obj).encode()


def test_newer_version_wrong_schema_and_garbage_are_rejected_clearly():
    data = HAND_COMMAND.encode(HandCommand(0.0, None))
    with pytest.raises(MessageError, match=r"version 2 is newer.*upgrade"):
        HAND_COMMAND.decode(_tamper(data, version=2))
    with pytest.raises(MessageError, match=r"expected schema 'unsnap\.hand_command'"):
        HAND_COMMAND.decode(OPERATOR_VIEW.encode(view()))
    with pytest.raises(MessageError, match="not a JSON message"):
        HAND_COMMAND.decode(b"\x00\xff")
    with pytest.raises(MessageError, match="seq"):
        HAND_COMMAND.decode(_tamper(data, seq="x"))


def test_malformed_bodies_name_the_field():
    data = HAND_COMMAND.encode(HandCommand(0.0, pose(np.random.default_rng(0))))
    with pytest.raises(
        MessageError, match=r"hand_command: T_world_target: expected shape \(4, 4\)"
    ):
        HAND_COMMAND.decode(_tamper(data, **{"body.T_world_target": [[1, 2], [3, 4]]}))
    with pytest.raises(MessageError, match="grip_closed: expected true or false"):
        HAND_COMMAND.decode(_tamper(data, **{"body.grip_closed": 1}))
    with pytest.raises(MessageError, match="t: missing"):
        obj = json.loads(data)
        del obj["body"]["t"]
        HAND_COMMAND.decode(json.dumps(obj).encode())
    vdata = OPERATOR_VIEW.encode(view())
    with pytest.raises(MessageError, match="unknown phase 'dancing'"):
        OPERATOR_VIEW.decode(_tamper(vdata, **{"body.phase": "dancing"}))
    pdata = PHASE.encode(PhaseStatus(0.0, Phase.FAILED, "right", Failure.SLIPPED))
    with pytest.raises(MessageError, match="unknown failure 'GREMLINS'"):
        PHASE.decode(_tamper(pdata, **{"body.failure": "GREMLINS"}))


def test_non_finite_values_are_refused_at_encoding():
    v = view()
    bad = dict(v.T_world_tcp)
    bad["left"] = np.full((4, 4), np.inf)
    from dataclasses import replace

    with pytest.raises(MessageError, match=r"T_world_tcp\.left: values must be finite"):
        OPERATOR_VIEW.encode(replace(v, T_world_tcp=bad))
    with pytest.raises(MessageError, match="t: must be finite"):
        HAND_COMMAND.encode(HandCommand(math.nan, None))


def test_view_message_size_is_small():
    # A view with five candidates and two arrows: a few kB, well inside one network frame burst.
    assert len(OPERATOR_VIEW.encode(view())) < 4000
