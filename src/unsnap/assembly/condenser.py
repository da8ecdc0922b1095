"""Geometry of the built-in condenser unit (outdoor air-conditioner unit), made in code.

Housing: a sheet-metal box (x wide, y deep, z up; origin at the bottom centre, on the
table) with a fan opening in the front wall, carrying handles cut in the side walls and,
wherever a mate puts a catch on it, a window through the wall. Front cover: a plastic
front plate with a real fan opening and grille bars, side flanges that wrap the housing's
side walls and a top flange over its roof (the cover frame's origin is at the bottom
centre of the housing's front face), with a tongue-and-lip hook cut wherever a mate puts a
hook on it. Both surfaces are closed (watertight).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import trimesh

from unsnap.assembly.hook_geometry import catch_window, hook_solids
from unsnap.errors import ConfigError, check_range

if TYPE_CHECKING:
    from unsnap.assembly.generators import Generator, GeneratorContext

_HOUSING_DEFAULTS: dict[str, Any] = {
    "size": [0.8, 0.3, 0.55],
    "wall": 0.0025,
    "fan_center_xz": [-0.1, 0.29],
    "fan_radius": 0.19,
    "handle_size_yz": [0.12, 0.035],
    "handle_center_yz": [0.06, 0.45],
    # Carrying tabs: a bent sheet-metal tab on each side wall, near the front, that a
    # parallel gripper can pinch (the fixation arm's grasp): thickness along y, how far it
    # stands out of the wall along x, its height along z, and its centre (y, z).
    "tab_size": [0.003, 0.04, 0.06],
    "tab_center_yz": [-0.05, 0.42],
}

_COVER_DEFAULTS: dict[str, Any] = {
    "housing_size": [0.8, 0.3, 0.55],
    "gap": 0.0005,
    "thickness": 0.003,
    "flange_depth": 0.06,
    "bottom_clearance": 0.01,
    "fan_center_xz": [-0.1, 0.29],
    "fan_radius": 0.2,
    "grille_bar_width": 0.012,
    # The top flange runs on forward past the front plate as a lip [m]: the edge a person
    # (or a parallel gripper) takes hold of to pull the cover off.
    "lip_depth": 0.025,
}


def _params(given: Mapping[str, Any], defaults: dict[str, Any], generator: str) -> dict[str, Any]:
    unknown = sorted(set(given) - set(defaults))
    if unknown:
        raise ConfigError(
            f"unknown parameter(s) {unknown} for generator {generator!r}; allowed: {sorted(defaults)}",
            field="generator.params",
        )
    out = dict(defaults)
    out.update(given)
    return out


def _pos(name: str, v: Any) -> float:
    return check_range(v, field=f"generator.params.{name}", low=0.0, low_inclusive=False, unit="m")


def _vec(name: str, v: Any, n: int) -> list[float]:
    try:
        vals = [float(x) for x in v]
    except (TypeError, ValueError):
        raise ConfigError(
            f"expected {n} numbers, got {v!r}", field=f"generator.params.{name}"
        ) from None
    if len(vals) != n:
        raise ConfigError(
            f"expected {n} numbers, got {len(vals)}", field=f"generator.params.{name}"
        )
    return vals


def _aabb(lo: list[float], hi: list[float]) -> trimesh.Trimesh:
    lo_a, hi_a = np.asarray(lo, float), np.asarray(hi, float)
    box = trimesh.creation.box(extents=hi_a - lo_a)
    box.apply_translation(0.5 * (lo_a + hi_a))
    return box


def _cyl_y(x: float, z: float, radius: float, y0: float, y1: float) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=radius, segment=[[x, y0, z], [x, y1, z]], sections=72)


def _box_and_wall(p: Mapping[str, Any]) -> tuple[float, float, float, float]:
    """The shell's outer size (W, D, H) and wall thickness [m] of params `p`, checked: every
    one positive, and the walls leave an inside."""
    W, D, H = (_pos("size", v) for v in _vec("size", p["size"], 3))
    wall = _pos("wall", p["wall"])
    if 2 * wall >= min(W, D, H):
        raise ConfigError(
            f"wall {wall:g} m leaves no inside in a {W:g} x {D:g} x {H:g} m box",
            field="generator.params.wall",
        )
    return W, D, H, wall


def _clean(mesh: trimesh.Trimesh, what: str) -> trimesh.Trimesh:
    mesh.merge_vertices()
    if not mesh.is_watertight:
        raise ConfigError(f"generated {what} is not watertight (a bug in the generator)")
    return mesh


def condenser_housing(params: Mapping[str, Any], ctx: GeneratorContext) -> trimesh.Trimesh:
    """The housing shell [m]; catches of `ctx` become windows through its walls."""
    p = _params(params, _HOUSING_DEFAULTS, "condenser_housing")
    W, D, H, wall = _box_and_wall(p)
    fx, fz = _vec("fan_center_xz", p["fan_center_xz"], 2)
    fr = _pos("fan_radius", p["fan_radius"])
    hy, hz = _vec("handle_size_yz", p["handle_size_yz"], 2)
    hcy, hcz = _vec("handle_center_yz", p["handle_center_yz"], 2)

    shell = trimesh.boolean.difference(
        [
            _aabb([-W / 2, -D / 2, 0], [W / 2, D / 2, H]),
            _aabb([-W / 2 + wall, -D / 2 + wall, wall], [W / 2 - wall, D / 2 - wall, H - wall]),
        ],
        engine="manifold",
    )
    cutters = [_cyl_y(fx, fz, fr, -D / 2 - 0.01, -D / 2 + 2 * wall)]
    for sx in (-1.0, 1.0):
        x0 = sx * W / 2
        cutters.append(
            _aabb(
                [x0 - 2 * wall, hcy - hy / 2, hcz - hz / 2],
                [x0 + 2 * wall, hcy + hy / 2, hcz + hz / 2],
            )
        )
    tt, tw, th = (_pos("tab_size", v) for v in _vec("tab_size", p["tab_size"], 3))
    ty, tz = _vec("tab_center_yz", p["tab_center_yz"], 2)
    tabs = [
        _aabb(
            [sx * W / 2 if sx > 0 else -W / 2 - tw, ty - tt / 2, tz - th / 2],
            [W / 2 + tw if sx > 0 else -W / 2 + wall, ty + tt / 2, tz + th / 2],
        )
        for sx in (-1.0, 1.0)
    ]
    for mate, T_this_hook in ctx.catches:
        window = catch_window(mate, gap=0.0005)
        window.apply_transform(T_this_hook)
        cutters.append(window)
    shell = trimesh.boolean.difference(
        [shell, trimesh.boolean.union(cutters, engine="manifold")], engine="manifold"
    )
    shell = trimesh.boolean.union([shell, *tabs], engine="manifold")
    return _clean(shell, "condenser housing")


def condenser_cover(params: Mapping[str, Any], ctx: GeneratorContext) -> trimesh.Trimesh:
    """The front cover [m], in the frame whose origin is the bottom centre of the housing's
    front face (y = 0 is that face; the cover lies at y < 0 and wraps back to y = flange_depth).
    Hooks of `ctx` become tongues with lips, freed from their flange by a U-shaped slot."""
    p = _params(params, _COVER_DEFAULTS, "condenser_cover")
    W, _depth, H = (_pos("housing_size", v) for v in _vec("housing_size", p["housing_size"], 3))
    g = _pos("gap", p["gap"])
    t = _pos("thickness", p["thickness"])
    fd = _pos("flange_depth", p["flange_depth"])
    zb = check_range(
        p["bottom_clearance"], field="generator.params.bottom_clearance", low=0.0, unit="m"
    )
    fx, fz = _vec("fan_center_xz", p["fan_center_xz"], 2)
    fr = _pos("fan_radius", p["fan_radius"])
    bar = _pos("grille_bar_width", p["grille_bar_width"])
    xo = W / 2 + g + t  # outer half-width
    zt = H + g + t  # top of the top flange
    if fr + abs(fx) >= W / 2 or fz - fr <= zb or fz + fr >= H:
        raise ConfigError(
            "the fan opening does not fit inside the front plate",
            field="generator.params.fan_radius",
        )

    pieces = [
        _aabb([-xo, -g - t, zb], [xo, -g, zt]),  # front plate
        _aabb([W / 2 + g, -g - t, zb], [xo, fd, zt]),  # right (+x) flange
        _aabb([-xo, -g - t, zb], [-W / 2 - g, fd, zt]),  # left (-x) flange
        _aabb([-xo, -g - t, H + g], [xo, fd, zt]),  # top flange
    ]
    lip_depth = check_range(
        p["lip_depth"], field="generator.params.lip_depth", low=0.0, high=0.1, unit="m"
    )
    if lip_depth > 0:
        pieces.append(_aabb([-xo, -g - t - lip_depth, H + g], [xo, -g - t, zt]))  # pull lip
    cover = trimesh.boolean.union(pieces, engine="manifold")
    cover = trimesh.boolean.difference(
        [cover, _cyl_y(fx, fz, fr, -g - t - 0.01, -g + 0.01)], engine="manifold"
    )
    bars = [
        _aabb([fx - fr - 0.002, -g - t, z - bar / 2], [fx + fr + 0.002, -g, z + bar / 2])
        for z in (fz - fr / 2, fz, fz + fr / 2)
    ]
    bars.append(_aabb([fx - bar / 2, -g - t, fz - fr - 0.002], [fx + bar / 2, -g, fz + fr + 0.002]))
    cover = trimesh.boolean.union([cover, *bars], engine="manifold")

    cutters, adds = [], []
    for mate in ctx.hooks:
        cutter, tongue, lip = hook_solids(mate, gap=g)
        cutters.append(cutter)
        adds.extend([tongue, lip])
    if cutters:
        cover = trimesh.boolean.difference(
            [cover, trimesh.boolean.union(cutters, engine="manifold")], engine="manifold"
        )
        cover = trimesh.boolean.union([cover, *adds], engine="manifold")
    return _clean(cover, "condenser cover")


GENERATORS: dict[str, Generator] = {
    "condenser_housing": condenser_housing,
    "condenser_cover": condenser_cover,
}
"""This module's generators by name (registered by `unsnap.assembly.generators`)."""
