"""Generated test parts for grasp planning: primitives from a short text spec, and a
rounded box at a chosen resolution (for benchmarks). Lengths [m]; nothing is downloaded."""

from __future__ import annotations

import math
import re

import numpy as np
import trimesh

from unsnap.errors import ConfigError, check_range

SPEC_HELP = "box:X,Y,Z | cylinder:R,H | sphere:R | plate:X,Y,T (metres)"
_ARITY = {"box": 3, "cylinder": 2, "sphere": 1, "plate": 3}
_SPEC = re.compile(r"^(box|cylinder|sphere|plate):(.*)$", re.DOTALL)
MAX_SIZE_M = 10.0


def is_primitive_spec(text: str) -> bool:
    """Whether `text` names a primitive (``kind:...``); `primitive` then checks its sizes."""
    return _SPEC.match(text.strip()) is not None


def primitive(spec: str) -> trimesh.Trimesh:
    """A closed mesh centred at the origin from `spec` (see `SPEC_HELP`), e.g. "box:0.04,0.035,0.1".

    Cylinders have their axis on z; a plate is a box whose third size is its thickness.
    Raises `ConfigError` naming the bad size and the allowed range (0, 10) m.
    """
    m = _SPEC.match(spec.strip())
    if m is None:
        raise ConfigError(f"not a primitive spec; expected {SPEC_HELP}", field="part")
    kind = m.group(1)
    texts = [v.strip() for v in m.group(2).split(",")]
    if len(texts) != _ARITY[kind]:
        raise ConfigError(
            f"{kind} needs {_ARITY[kind]} sizes, got {len(texts)} in {spec!r}; expected {SPEC_HELP}",
            field="part",
        )
    vals = [
        check_range(
            t,
            field=f"part {spec!r}, size {i + 1}",
            low=0.0,
            high=MAX_SIZE_M,
            low_inclusive=False,
            high_inclusive=False,
            unit="m",
        )
        for i, t in enumerate(texts)
    ]
    if kind in ("box", "plate"):
        return trimesh.creation.box(extents=vals)
    if kind == "cylinder":
        return trimesh.creation.cylinder(radius=vals[0], height=vals[1], sections=64)
    return trimesh.creation.icosphere(subdivisions=3, radius=vals[0])


def rounded_box(
    extents: tuple[float, float, float] = (0.04, 0.035, 0.1),
    *,
    faces: int = 10_000,
    roundness: float = 0.25,
) -> trimesh.Trimesh:
    """A closed superellipsoid-like box of about `faces` triangles (a UV sphere pushed toward
    the box of `extents` [m]; `roundness` in (0, 1], 1 = ellipsoid)."""
    n = max(4, round(math.sqrt(max(faces, 32) / 3.64)))  # a UV sphere has ~3.64 n^2 faces
    s = trimesh.creation.uv_sphere(radius=1.0, count=[n, n])
    v = np.sign(s.vertices) * np.abs(s.vertices) ** roundness
    return trimesh.Trimesh(v * 0.5 * np.asarray(extents, float), s.faces, process=True)
