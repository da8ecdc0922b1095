"""The box decomposition of a part's mesh (robots/sim/boxes.py): exact on axis-aligned
solids, and the same boxes whatever the triangulation of the same solid (two boolean
libraries, or two releases of one, triangulate differently; the cell must not change)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from unsnap.assembly.builtin import load_builtin
from unsnap.assembly.obstruction import body_meshes
from unsnap.errors import MeshError
from unsnap.robots.sim.boxes import box_decomposition


def _sorted(centres: np.ndarray, halves: np.ndarray) -> np.ndarray:
    a = np.hstack([centres, halves])
    return a[np.lexsort(a.T[::-1])]


def _retriangulated(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The same surface with other triangles: every face split at its edge midpoints, so
    the vertex set gains thousands of coordinates that lie on the same faces."""
    v, f = trimesh.remesh.subdivide(mesh.vertices, mesh.faces)
    out = trimesh.Trimesh(v, f, process=True)
    assert out.is_watertight
    assert abs(out.volume - mesh.volume) < 1e-12
    return out


def _channel() -> trimesh.Trimesh:
    """A U channel with a round hole through its web: 100 x 60 x 40 mm, 4 mm walls."""
    outer = trimesh.creation.box(extents=[0.1, 0.06, 0.04])
    inner = trimesh.creation.box(extents=[0.1 + 0.01, 0.06 - 0.008, 0.04])
    inner.apply_translation([0, 0, 0.004])
    hole = trimesh.creation.cylinder(radius=0.012, height=0.02, sections=48)
    hole.apply_translation([0, 0, -0.018])  # through the web (z from -20 to -16 mm)
    return trimesh.boolean.difference([outer, inner, hole], engine="manifold")


def test_an_axis_aligned_solid_is_covered_exactly():
    outer = trimesh.creation.box(extents=[0.1, 0.06, 0.04])
    inner = trimesh.creation.box(extents=[0.11, 0.052, 0.04])
    inner.apply_translation([0, 0, 0.004])
    u = trimesh.boolean.difference([outer, inner], engine="manifold")
    c, h = box_decomposition(u)
    # manifold computes in single precision: the planes agree to ~1e-7 relative
    assert (8 * h.prod(axis=1)).sum() == pytest.approx(u.volume, rel=1e-6)
    # web + two side walls
    assert len(c) == 3


def test_a_curved_hole_becomes_a_staircase_of_the_stair_step():
    mesh = _channel()
    _, h = box_decomposition(mesh, stair_step=0.002)
    v_boxes = (8 * h.prod(axis=1)).sum()
    # the staircase around a 12 mm hole through a 4 mm web errs by at most one step along
    # the hole's rim (2 pi r x web x step), far less in practice
    bound = 2 * np.pi * 0.012 * 0.004 * 0.002
    assert abs(v_boxes - mesh.volume) < bound
    # and it does err: the hole is not a box
    assert v_boxes != pytest.approx(mesh.volume, rel=1e-4)


def test_the_same_solid_triangulated_otherwise_gives_the_same_boxes():
    mesh = _channel()
    a = _sorted(*box_decomposition(mesh))
    b = _sorted(*box_decomposition(_retriangulated(mesh)))
    assert a.shape == b.shape
    np.testing.assert_allclose(a, b, atol=1e-9)


@pytest.mark.slow
def test_the_builtin_units_boxes_do_not_depend_on_its_triangulation():
    # What a new boolean library release does to the condenser unit: same solid, other
    # triangles (manifold3d 4.0 vs 3.5 gave the cover 301 vs 268 vertices).
    for name, mesh in body_meshes(load_builtin()).items():
        a = _sorted(*box_decomposition(mesh))
        b = _sorted(*box_decomposition(_retriangulated(mesh)))
        assert a.shape == b.shape, name
        np.testing.assert_allclose(a, b, atol=1e-9, err_msg=name)


def test_an_open_surface_is_refused():
    box = trimesh.creation.box(extents=[0.1, 0.1, 0.1])
    box.update_faces(np.arange(len(box.faces)) != 0)
    with pytest.raises(MeshError, match="watertight"):
        box_decomposition(box)
