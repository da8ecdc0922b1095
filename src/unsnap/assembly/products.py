"""Parametric parts of small moulded products, made in code: an open box and the lid that
closes it.

Open box (`open_box`): a thin-walled box (x wide, y deep, z up; origin at the bottom centre)
open on its front (-y) face, optionally with a fixing lug on each side wall or a mounting
board behind it (what the fixation arm's parallel gripper pinches) and, wherever a mate
puts a catch on it, a window through the wall.

Lid (`skirted_lid`): a plate over the box's open face with a skirt (a wall that wraps the
box's side walls from outside) on any of its four edges, a grip rib standing out of the
plate or a pull lip along its top edge (the pulling gripper's grasp) and, wherever a mate puts a hook on it, a tongue with
its lip freed from the skirt by a U-shaped slot. The lid's frame has its origin at the
bottom centre of the box's front face, as the built-in condenser cover's (y = 0 is that
face; the plate lies at y < 0, the skirt runs back to y = skirt_depth).

Both are built from axis-aligned plates, so the simulation's box decomposition is exact,
and both are closed (watertight). A product that stands otherwise in the world (its lid
on top) turns both parts by their pose in the assembly file.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import trimesh

from unsnap.assembly.condenser import _aabb, _box_and_wall, _clean, _params, _pos, _vec
from unsnap.assembly.hook_geometry import catch_window, hook_solids
from unsnap.errors import ConfigError, check_range

if TYPE_CHECKING:
    from unsnap.assembly.generators import Generator, GeneratorContext

SIDES = ("left", "right", "top", "bottom")
"""Lid edges that may carry a skirt: -x, +x, +z, -z of the box."""

_BOX_DEFAULTS: dict[str, Any] = {
    "size": [0.19, 0.07, 0.14],
    "wall": 0.0025,
    # Fixing lugs: a plate on each side wall (x = +-W/2): thickness along y, how far it
    # stands out of the wall along x, its height along z, and its centre (y, z); null: none.
    "lug_size": None,
    "lug_center_yz": [0.02, 0.07],
    # Mounting board: a plate behind the box's back wall (y = D/2) that the box is screwed
    # to (a stand-in for the wall it is installed on): width along x, height along z,
    # thickness along y; null: none. board_bottom_z: its lower edge's z in the box frame.
    # board_foot: how far a foot plate (of the board's thickness) runs forward (-y) from
    # the board's lower edge [m], so the board stands on the table (0: none).
    "board_size": None,
    "board_bottom_z": 0.0,
    "board_foot": 0.0,
}

_LID_DEFAULTS: dict[str, Any] = {
    "box_size": [0.19, 0.07, 0.14],
    "gap": 0.0005,
    "thickness": 0.0025,
    "skirt_depth": 0.025,
    "skirts": ["left", "right", "top"],
    # Where the plate ends at the bottom when there is no bottom skirt: this far above the
    # box's bottom face [m] (a lid on a box standing on the table clears the table).
    "bottom_clearance": 0.003,
    # Grip rib: a plate standing out of the lid's front face along -y: thickness along x,
    # how far it stands out along y, its height along z, and its centre (x, z); null: none.
    "rib_size": None,
    "rib_center_xz": [0.0, 0.07],
    # Pull lip: the top skirt runs on forward past the plate by this much [m] (0: none),
    # the edge a person (or a parallel gripper) takes hold of; needs a top skirt.
    "lip_depth": 0.0,
}


def _sides(v: Any) -> list[str]:
    try:
        out = [str(s) for s in v]
    except TypeError:
        raise ConfigError(
            f"expected a list of sides, got {v!r}", field="generator.params.skirts"
        ) from None
    bad = [s for s in out if s not in SIDES]
    if bad or len(set(out)) != len(out):
        raise ConfigError(
            f"skirts must be distinct sides among {list(SIDES)}, got {out}",
            field="generator.params.skirts",
        )
    return out


def open_box(params: Mapping[str, Any], ctx: GeneratorContext) -> trimesh.Trimesh:
    """The box shell [m], open at y = -size[1] / 2; catches of `ctx` become windows."""
    p = _params(params, _BOX_DEFAULTS, "open_box")
    W, D, H, wall = _box_and_wall(p)
    shell = trimesh.boolean.difference(
        [
            _aabb([-W / 2, -D / 2, 0], [W / 2, D / 2, H]),
            _aabb([-W / 2 + wall, -D / 2 - 0.01, wall], [W / 2 - wall, D / 2 - wall, H - wall]),
        ],
        engine="manifold",
    )
    cutters = []
    for mate, T_this_hook in ctx.catches:
        window = catch_window(mate, gap=0.0005)
        window.apply_transform(T_this_hook)
        cutters.append(window)
    if cutters:
        shell = trimesh.boolean.difference(
            [shell, trimesh.boolean.union(cutters, engine="manifold")], engine="manifold"
        )
    adds = []
    if p["lug_size"] is not None:
        lt, lw, lh = (_pos("lug_size", v) for v in _vec("lug_size", p["lug_size"], 3))
        ly, lz = _vec("lug_center_yz", p["lug_center_yz"], 2)
        if abs(ly) + lt / 2 > D / 2 or lz - lh / 2 < 0 or lz + lh / 2 > H:
            raise ConfigError(
                f"the lugs ({lt:g} x {lh:g} m at y = {ly:g}, z = {lz:g}) do not fit on the "
                f"{D:g} x {H:g} m side walls",
                field="generator.params.lug_center_yz",
            )
        adds += [
            _aabb(
                [W / 2 - wall if sx > 0 else -W / 2 - lw, ly - lt / 2, lz - lh / 2],
                [W / 2 + lw if sx > 0 else -W / 2 + wall, ly + lt / 2, lz + lh / 2],
            )
            for sx in (-1.0, 1.0)
        ]
    if p["board_size"] is not None:
        bw, bh, bt = (_pos("board_size", v) for v in _vec("board_size", p["board_size"], 3))
        bz = float(p["board_bottom_z"])
        if bw < W or bz > 0 or bz + bh < H:
            raise ConfigError(
                f"the board ({bw:g} x {bh:g} m from z = {bz:g}) must reach behind the whole "
                f"{W:g} x {H:g} m back wall",
                field="generator.params.board_size",
            )
        adds.append(_aabb([-bw / 2, D / 2 - 0.0002, bz], [bw / 2, D / 2 + bt, bz + bh]))
        foot = check_range(
            p["board_foot"], field="generator.params.board_foot", low=0.0, high=1.0, unit="m"
        )
        if foot > 0:
            adds.append(_aabb([-bw / 2, D / 2 - foot, bz], [bw / 2, D / 2 + 0.0002, bz + bt]))
    if adds:
        shell = trimesh.boolean.union([shell, *adds], engine="manifold")
    return _clean(shell, "open box")


def skirted_lid(params: Mapping[str, Any], ctx: GeneratorContext) -> trimesh.Trimesh:
    """The lid [m] in the frame whose origin is the bottom centre of the box's front face;
    hooks of `ctx` become tongues with lips, freed from their skirt by a U-shaped slot."""
    p = _params(params, _LID_DEFAULTS, "skirted_lid")
    W, _depth, H = (_pos("box_size", v) for v in _vec("box_size", p["box_size"], 3))
    g = _pos("gap", p["gap"])
    t = _pos("thickness", p["thickness"])
    sd = _pos("skirt_depth", p["skirt_depth"])
    skirts = _sides(p["skirts"])
    zb_clear = check_range(
        p["bottom_clearance"], field="generator.params.bottom_clearance", low=0.0, unit="m"
    )
    lip = check_range(
        p["lip_depth"], field="generator.params.lip_depth", low=0.0, high=0.1, unit="m"
    )
    if lip > 0 and "top" not in skirts:
        raise ConfigError("a pull lip needs a top skirt", field="generator.params.lip_depth")
    xo = W / 2 + g + t  # outer half-width
    zt = H + g + t if "top" in skirts else H
    zb = -g - t if "bottom" in skirts else zb_clear
    pieces = [_aabb([-xo, -g - t, zb], [xo, -g, zt])]  # the plate
    if p["rib_size"] is not None:
        rt, rs, rh = (_pos("rib_size", v) for v in _vec("rib_size", p["rib_size"], 3))
        rx, rz = _vec("rib_center_xz", p["rib_center_xz"], 2)
        if abs(rx) + rt / 2 > xo or rz - rh / 2 < zb or rz + rh / 2 > zt:
            raise ConfigError(
                f"the grip rib ({rt:g} x {rh:g} m at x = {rx:g}, z = {rz:g}) does not fit on "
                "the lid's plate",
                field="generator.params.rib_center_xz",
            )
        pieces.append(
            _aabb(
                [rx - rt / 2, -g - t - rs, rz - rh / 2], [rx + rt / 2, -g - t + 0.0002, rz + rh / 2]
            )
        )
    if lip > 0:
        pieces.append(_aabb([-xo, -g - t - lip, H + g], [xo, -g - t + 0.0002, zt]))
    if "right" in skirts:
        pieces.append(_aabb([W / 2 + g, -g - t, zb], [xo, sd, zt]))
    if "left" in skirts:
        pieces.append(_aabb([-xo, -g - t, zb], [-W / 2 - g, sd, zt]))
    if "top" in skirts:
        pieces.append(_aabb([-xo, -g - t, H + g], [xo, sd, zt]))
    if "bottom" in skirts:
        pieces.append(_aabb([-xo, -g - t, zb], [xo, sd, -g]))
    lid = trimesh.boolean.union(pieces, engine="manifold")
    cutters, adds = [], []
    for mate in ctx.hooks:
        cutter, tongue, hook_lip = hook_solids(mate, gap=g)
        cutters.append(cutter)
        adds.extend([tongue, hook_lip])
    if cutters:
        lid = trimesh.boolean.difference(
            [lid, trimesh.boolean.union(cutters, engine="manifold")], engine="manifold"
        )
        lid = trimesh.boolean.union([lid, *adds], engine="manifold")
    return _clean(lid, "skirted lid")


GENERATORS: dict[str, Generator] = {"open_box": open_box, "skirted_lid": skirted_lid}
"""This module's generators by name (registered by `unsnap.assembly.generators`)."""
