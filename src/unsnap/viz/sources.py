"""What the viewer shows, built from the assembly and affordance modules' outputs: hooks from
snap-fit mates, candidate sets from grasp sets, arrows from disassembly-direction reports.

Inputs are read by attribute (an `Assembly`, `SnapFitMate`, `GraspSet`, `DirectionReport`),
so the viewer depends on their data, not on how they are computed.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from unsnap.viz.frame import DirectionView, GraspCandidates, HookView

ARROW_MIN_LENGTH = 0.08  # [m] drawn length of an arrow whose travel is shorter
ARROW_MAX_LENGTH = 0.25  # [m]


def hook_from_mate(mate: Any) -> HookView:
    """A `SnapFitMate` as drawn: the beam runs from the root along -s for L, the lip sticks
    out toward -d (the model's convention, `unsnap.assembly.model`)."""
    T = np.asarray(mate.T_part_root, float)
    return HookView(
        mate=str(mate.name),
        part=str(mate.hook_part),
        root=T[:3, 3],
        beam_axis=-T[:3, 0],
        deflection_axis=-T[:3, 1],
        length=float(mate.length),
        thickness=float(mate.thickness),
        width=float(mate.width),
        undercut=float(mate.undercut),
    )


def hooks_from_assembly(assembly: Any) -> tuple[HookView, ...]:
    return tuple(hook_from_mate(m) for m in assembly.mates)


def display_steps(
    vectors: Sequence[np.ndarray],
    *,
    min_length: float = ARROW_MIN_LENGTH,
    max_length: float = ARROW_MAX_LENGTH,
) -> np.ndarray:
    """(k, 3) arrow vectors with their directions kept and lengths clipped to
    [min_length, max_length] [m]: a release travel of a few millimetres stays visible."""
    out = []
    for v in vectors:
        v = np.asarray(v, float)
        n = float(np.linalg.norm(v))
        if n < 1e-12:
            continue
        out.append(v / n * min(max(n, min_length), max_length))
    return np.array(out).reshape(-1, 3)


def direction_view(
    *,
    mate: str,
    part: str,
    kind: str,
    arrows: Sequence[Any],
    peak_force: float,
    T_world_part: np.ndarray | None = None,
    min_length: float = ARROW_MIN_LENGTH,
    max_length: float = ARROW_MAX_LENGTH,
    mates: tuple[str, ...] = (),
) -> DirectionView:
    """A `DirectionView` from world-frame arrows (objects with `start` (3,) and `vector`
    (3,) [m]); with `T_world_part` (4, 4) it is expressed in the part frame so it follows the
    part, else it stays in the world (part "world")."""
    starts = [np.asarray(a.start, float) for a in arrows]
    vecs = [np.asarray(a.vector, float) for a in arrows]
    if T_world_part is not None:
        T_part_world = np.linalg.inv(np.asarray(T_world_part, float))
        R, p = T_part_world[:3, :3], T_part_world[:3, 3]
        starts = [R @ s + p for s in starts]
        vecs = [R @ v for v in vecs]
    return DirectionView(
        mate=mate,
        part=part if T_world_part is not None else "world",
        origin=starts[0],
        steps=display_steps(vecs, min_length=min_length, max_length=max_length),
        kind="diagonal" if kind == "diagonal" else "horizontal",
        peak_force=float(peak_force),
        mates=mates,
    )


def directions_from_report(
    report: Any, *, T_world_part: np.ndarray | None = None, include_part: bool = True
) -> tuple[DirectionView, ...]:
    """Arrows of a `DirectionReport`: one set per mate at its anchor, and (with
    `include_part`) the part's own direction, labelled "<part> pull"."""
    out = [
        direction_view(
            mate=str(md.mate),
            part=str(md.part),
            kind=str(md.classification),
            arrows=md.arrows,
            peak_force=float(md.peak_force),
            T_world_part=T_world_part,
        )
        for md in report.mates
        if len(md.arrows) in (1, 2)
    ]
    d = report.direction
    if include_part and len(d.arrows) in (1, 2):
        out.append(
            direction_view(
                mate=f"{d.part} pull",
                part=str(d.part),
                kind=str(d.classification),
                arrows=d.arrows,
                peak_force=float(d.peak_force),
                T_world_part=T_world_part,
                mates=tuple(str(md.mate) for md in report.mates),
            )
        )
    return tuple(out)


def candidate_sets(
    grasp_sets: Iterable[Any], *, arms: dict[str, str] | None = None
) -> tuple[GraspCandidates, ...]:
    """`GraspCandidates` from `GraspSet`s; `arms` maps a part to the arm that grasps it."""
    arms = arms or {}
    return tuple(GraspCandidates.from_grasp_set(g, arm=arms.get(str(g.part))) for g in grasp_sets)
