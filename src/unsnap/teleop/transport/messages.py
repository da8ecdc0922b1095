"""The five message types of the two-machine link and their version-1 bodies.

operator -> controller:
- `HAND_COMMAND` (`HandCommand`): the hand's target for the active gripper's TCP, world frame,
  or null while the hand is lost; grip; arm. `t` [s] is session time (the view's clock).
controller -> operator and viewers:
- `OPERATOR_VIEW` (`OperatorView`): everything the operator sees, each tick at the view rate.
- `ROBOT_STATE` (`RobotState`): joint states, mount wrenches, TCP poses, grippers.
- `PHASE` (`PhaseStatus`): the session phase, the failure reason once failed.
- `AFFORDANCES` (`Affordances`): the grasp candidates and disassembly arrows shown.

Units are SI (m, rad, s, N, N m); poses are 4x4 `T_world_x` nested row lists; quaternions do not
appear on the wire (poses are matrices), so there is no order to confuse.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from unsnap.geometry.se3 import F64
from unsnap.robots.base import ArmState, GripperState
from unsnap.teleop.phases import Failure, Phase
from unsnap.teleop.transport.codec import (
    array_in,
    array_out,
    bool_in,
    get,
    list_in,
    mapping_in,
    number_in,
    number_out,
    pose_in,
    pose_out,
    str_in,
)
from unsnap.teleop.transport.errors import MessageError
from unsnap.teleop.transport.schema import Schema
from unsnap.teleop.view import Arrow, Candidate, HandCommand, OperatorView


@dataclass(frozen=True)
class RobotState:
    """One reading of the whole cell for viewers: per arm its `ArmState` and TCP pose
    `T_world_tcp` (4, 4), per gripper its `GripperState`. `t` [s] is session time."""

    t: float
    arms: dict[str, ArmState]
    T_world_tcp: dict[str, F64]
    grippers: dict[str, GripperState] = field(default_factory=dict)


@dataclass(frozen=True)
class PhaseStatus:
    """The session's phase at `t` [s]; `failure` is set once the phase is FAILED."""

    t: float
    phase: Phase
    active_arm: str
    failure: Failure | None = None
    note: str = ""


@dataclass(frozen=True)
class Affordances:
    """What the affordance guide shows for the active arm at `t` [s]."""

    t: float
    active_arm: str
    candidates: tuple[Candidate, ...] = ()
    arrows: tuple[Arrow, ...] = ()
    shown: bool = True


# -- helpers shared by the bodies


def _poses_out(poses: Mapping[str, Any], *, field: str, schema: str) -> dict[str, list]:
    return {str(k): pose_out(v, field=f"{field}.{k}", schema=schema) for k, v in poses.items()}


def _poses_in(body: Mapping[str, Any], key: str, *, schema: str) -> dict[str, F64]:
    return {
        str(k): pose_in(v, field=f"{key}.{k}", schema=schema)
        for k, v in mapping_in(body, key, schema=schema).items()
    }


def _vector_in(value: Any, *, field: str, schema: str, n: int | None = None) -> F64:
    a = array_in(value, shape=None if n is None else (n,), field=field, schema=schema)
    if a.ndim != 1:
        raise MessageError(f"expected a vector, got shape {a.shape}", schema=schema, field=field)
    return a


def _phase_in(body: Mapping[str, Any], *, schema: str) -> Phase:
    v = str_in(body, "phase", schema=schema)
    try:
        return Phase(v)
    except ValueError:
        allowed = ", ".join(p.value for p in Phase)
        raise MessageError(
            f"unknown phase {v!r} (allowed: {allowed})", schema=schema, field="phase"
        ) from None


def _candidates_out(cands: tuple[Candidate, ...], schema: str) -> list[dict[str, Any]]:
    if not cands:
        return []
    # One array conversion and one finiteness check for all of them: views carry tens of
    # candidates, 60 times a second.
    poses = array_out(
        [c.T_world_tcp for c in cands],
        shape=(len(cands), 4, 4),
        field="candidates.T_world_tcp",
        schema=schema,
    )
    scalars = array_out(
        [(c.quality, c.width) for c in cands],
        shape=(len(cands), 2),
        field="candidates.quality/width",
        schema=schema,
    )
    return [
        {"T_world_tcp": T, "quality": q, "width": w}
        for T, (q, w) in zip(poses, scalars, strict=True)
    ]


def _candidates_in(body: Mapping[str, Any], schema: str) -> tuple[Candidate, ...]:
    raw = list_in(body, "candidates", schema=schema)
    if not raw:
        return ()
    for i, c in enumerate(raw):
        if not isinstance(c, Mapping):
            raise MessageError("expected an object", schema=schema, field=f"candidates[{i}]")
    poses = array_in(
        [get(c, "T_world_tcp", schema=schema) for c in raw],
        shape=(len(raw), 4, 4),
        field="candidates.T_world_tcp",
        schema=schema,
    )
    return tuple(
        Candidate(
            T_world_tcp=poses[i],
            quality=number_in(c, "quality", schema=schema),
            width=number_in(c, "width", schema=schema),
        )
        for i, c in enumerate(raw)
    )


def _arrows_out(arrows: tuple[Arrow, ...], schema: str) -> list[dict[str, Any]]:
    return [
        {
            "start": array_out(a.start, shape=(3,), field=f"arrows[{i}].start", schema=schema),
            "direction": array_out(
                a.direction, shape=(3,), field=f"arrows[{i}].direction", schema=schema
            ),
            "length": number_out(a.length, field=f"arrows[{i}].length", schema=schema),
        }
        for i, a in enumerate(arrows)
    ]


def _arrows_in(body: Mapping[str, Any], schema: str) -> tuple[Arrow, ...]:
    out = []
    for i, a in enumerate(list_in(body, "arrows", schema=schema)):
        f = f"arrows[{i}]"
        if not isinstance(a, Mapping):
            raise MessageError("expected an object", schema=schema, field=f)
        out.append(
            Arrow(
                start=array_in(
                    get(a, "start", schema=schema), shape=(3,), field=f"{f}.start", schema=schema
                ),
                direction=array_in(
                    get(a, "direction", schema=schema),
                    shape=(3,),
                    field=f"{f}.direction",
                    schema=schema,
                ),
                length=number_in(a, "length", schema=schema),
            )
        )
    return tuple(out)


# -- hand command

_HC = "unsnap.hand_command"


def _hand_out(c: HandCommand) -> dict[str, Any]:
    # A non-finite target means "hand lost" (HandCommand.valid is False): it travels as null.
    target = c.T_world_target if c.valid else None
    return {
        "t": number_out(c.t, field="t", schema=_HC),
        "T_world_target": None
        if target is None
        else pose_out(target, field="T_world_target", schema=_HC),
        "grip_closed": bool(c.grip_closed),
        "arm": str(c.arm),
    }


def _hand_in(body: dict[str, Any], version: int) -> HandCommand:
    raw = get(body, "T_world_target", schema=_HC)
    return HandCommand(
        t=number_in(body, "t", schema=_HC),
        T_world_target=None if raw is None else pose_in(raw, field="T_world_target", schema=_HC),
        grip_closed=bool_in(body, "grip_closed", schema=_HC),
        arm=str_in(body, "arm", schema=_HC),
    )


# -- operator view

_OV = "unsnap.operator_view"


def _view_out(v: OperatorView) -> dict[str, Any]:
    return {
        "t": number_out(v.t, field="t", schema=_OV),
        "phase": v.phase.value,
        "active_arm": str(v.active_arm),
        "T_world_tcp": _poses_out(v.T_world_tcp, field="T_world_tcp", schema=_OV),
        "candidates": _candidates_out(v.candidates, _OV),
        "arrows": _arrows_out(v.arrows, _OV),
        "affordance_shown": bool(v.affordance_shown),
        "part_released": bool(v.part_released),
        # Part poses are whatever array the session puts there (a pose, or pose and size).
        "part_poses": {
            str(k): array_out(p, shape=None, field=f"part_poses.{k}", schema=_OV)
            for k, p in v.part_poses.items()
        },
    }


def _view_in(body: dict[str, Any], version: int) -> OperatorView:
    parts = mapping_in(body, "part_poses", schema=_OV)
    return OperatorView(
        t=number_in(body, "t", schema=_OV),
        phase=_phase_in(body, schema=_OV),
        active_arm=str_in(body, "active_arm", schema=_OV),
        T_world_tcp=_poses_in(body, "T_world_tcp", schema=_OV),
        candidates=_candidates_in(body, _OV),
        arrows=_arrows_in(body, _OV),
        affordance_shown=bool_in(body, "affordance_shown", schema=_OV),
        part_released=bool_in(body, "part_released", schema=_OV),
        part_poses={
            str(k): array_in(p, shape=None, field=f"part_poses.{k}", schema=_OV)
            for k, p in parts.items()
        },
    )


# -- robot state

_RS = "unsnap.robot_state"


def _arm_out(name: str, s: ArmState) -> dict[str, Any]:
    f = f"arms.{name}"
    return {
        "t": number_out(s.t, field=f"{f}.t", schema=_RS),
        "q": array_out(s.q, shape=None, field=f"{f}.q", schema=_RS),
        "dq": array_out(s.dq, shape=None, field=f"{f}.dq", schema=_RS),
        "q_cmd": array_out(s.q_cmd, shape=None, field=f"{f}.q_cmd", schema=_RS),
        "wrench_mount": array_out(
            s.wrench_mount, shape=(6,), field=f"{f}.wrench_mount", schema=_RS
        ),
    }


def _arm_in(name: str, a: Any) -> ArmState:
    f = f"arms.{name}"
    if not isinstance(a, Mapping):
        raise MessageError("expected an object", schema=_RS, field=f)
    q = _vector_in(get(a, "q", schema=_RS), field=f"{f}.q", schema=_RS)
    n = q.shape[0]
    return ArmState(
        t=number_in(a, "t", schema=_RS),
        q=q,
        dq=_vector_in(get(a, "dq", schema=_RS), field=f"{f}.dq", schema=_RS, n=n),
        q_cmd=_vector_in(get(a, "q_cmd", schema=_RS), field=f"{f}.q_cmd", schema=_RS, n=n),
        wrench_mount=_vector_in(
            get(a, "wrench_mount", schema=_RS), field=f"{f}.wrench_mount", schema=_RS, n=6
        ),
    )


def _gripper_out(name: str, g: GripperState) -> dict[str, Any]:
    f = f"grippers.{name}"
    return {
        "t": number_out(g.t, field=f"{f}.t", schema=_RS),
        "width": number_out(g.width, field=f"{f}.width", schema=_RS),
        "target_width": number_out(g.target_width, field=f"{f}.target_width", schema=_RS),
        "force_limit": number_out(g.force_limit, field=f"{f}.force_limit", schema=_RS),
        "object_detected": bool(g.object_detected),
        "moving": bool(g.moving),
        "fault": str(g.fault),
    }


def _gripper_in(name: str, g: Any) -> GripperState:
    if not isinstance(g, Mapping):
        raise MessageError("expected an object", schema=_RS, field=f"grippers.{name}")
    return GripperState(
        t=number_in(g, "t", schema=_RS),
        width=number_in(g, "width", schema=_RS),
        target_width=number_in(g, "target_width", schema=_RS),
        force_limit=number_in(g, "force_limit", schema=_RS),
        object_detected=bool_in(g, "object_detected", schema=_RS),
        moving=bool_in(g, "moving", schema=_RS),
        fault=str_in(g, "fault", schema=_RS),
    )


def _state_out(s: RobotState) -> dict[str, Any]:
    return {
        "t": number_out(s.t, field="t", schema=_RS),
        "arms": {str(k): _arm_out(k, a) for k, a in s.arms.items()},
        "T_world_tcp": _poses_out(s.T_world_tcp, field="T_world_tcp", schema=_RS),
        "grippers": {str(k): _gripper_out(k, g) for k, g in s.grippers.items()},
    }


def _state_in(body: dict[str, Any], version: int) -> RobotState:
    return RobotState(
        t=number_in(body, "t", schema=_RS),
        arms={str(k): _arm_in(k, a) for k, a in mapping_in(body, "arms", schema=_RS).items()},
        T_world_tcp=_poses_in(body, "T_world_tcp", schema=_RS),
        grippers={
            str(k): _gripper_in(k, g) for k, g in mapping_in(body, "grippers", schema=_RS).items()
        },
    )


# -- phase

_PH = "unsnap.phase"


def _phase_out(p: PhaseStatus) -> dict[str, Any]:
    return {
        "t": number_out(p.t, field="t", schema=_PH),
        "phase": p.phase.value,
        "active_arm": str(p.active_arm),
        "failure": None if p.failure is None else p.failure.name,
        "note": str(p.note),
    }


def _phase_status_in(body: dict[str, Any], version: int) -> PhaseStatus:
    raw = get(body, "failure", schema=_PH)
    failure = None
    if raw is not None:
        if not isinstance(raw, str) or raw not in Failure.__members__:
            allowed = ", ".join(Failure.__members__)
            raise MessageError(
                f"unknown failure {raw!r} (allowed: {allowed})", schema=_PH, field="failure"
            )
        failure = Failure[raw]
    return PhaseStatus(
        t=number_in(body, "t", schema=_PH),
        phase=_phase_in(body, schema=_PH),
        active_arm=str_in(body, "active_arm", schema=_PH),
        failure=failure,
        note=str_in(body, "note", schema=_PH),
    )


# -- affordances

_AF = "unsnap.affordances"


def _aff_out(a: Affordances) -> dict[str, Any]:
    return {
        "t": number_out(a.t, field="t", schema=_AF),
        "active_arm": str(a.active_arm),
        "candidates": _candidates_out(a.candidates, _AF),
        "arrows": _arrows_out(a.arrows, _AF),
        "shown": bool(a.shown),
    }


def _aff_in(body: dict[str, Any], version: int) -> Affordances:
    return Affordances(
        t=number_in(body, "t", schema=_AF),
        active_arm=str_in(body, "active_arm", schema=_AF),
        candidates=_candidates_in(body, _AF),
        arrows=_arrows_in(body, _AF),
        shown=bool_in(body, "shown", schema=_AF),
    )


HAND_COMMAND: Schema[HandCommand] = Schema(_HC, 1, _hand_out, _hand_in)
OPERATOR_VIEW: Schema[OperatorView] = Schema(_OV, 1, _view_out, _view_in)
ROBOT_STATE: Schema[RobotState] = Schema(_RS, 1, _state_out, _state_in)
PHASE: Schema[PhaseStatus] = Schema(_PH, 1, _phase_out, _phase_status_in)
AFFORDANCES: Schema[Affordances] = Schema(_AF, 1, _aff_out, _aff_in)

SCHEMAS: dict[str, Schema[Any]] = {
    s.name: s for s in (HAND_COMMAND, OPERATOR_VIEW, ROBOT_STATE, PHASE, AFFORDANCES)
}


def phase_status(
    view: OperatorView, *, failure: Failure | None = None, note: str = ""
) -> PhaseStatus:
    """The phase part of a view."""
    return PhaseStatus(view.t, view.phase, view.active_arm, failure, note)


def affordances(view: OperatorView) -> Affordances:
    """The affordance part of a view."""
    return Affordances(view.t, view.active_arm, view.candidates, view.arrows, view.affordance_shown)
