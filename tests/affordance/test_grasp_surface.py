"""Contacts from the surface itself: curved, finely tessellated parts get grasps with the
default settings, every one antipodal by an independent check, on at least 50 distinct
contact pairs, with both pads through the planned contacts; a ring is also grasped across
its hole; the pad-patch test and the support points behave as a flat pad does on planes and
spheres."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from unsnap.affordance.grasp_shapes import blob, ellipsoid, torus
from unsnap.affordance.grasp_surface import SurfaceCloud
from unsnap.affordance.grasps import GraspPlannerConfig, plan_grasps
from unsnap.models.hande import HANDE

CURVED = {"ellipsoid": ellipsoid, "torus": torus, "blob": lambda: blob(0)}


@pytest.fixture(scope="module")
def curved():
    return {name: (make(), plan_grasps(make(), part_name=name)) for name, make in CURVED.items()}


def closest_point_cosines(mesh: trimesh.Trimesh, contacts: np.ndarray) -> tuple:
    """Cosines of each finger's squeeze against the inward normal of the face it touches,
    that face found by trimesh's closest point (not the planner's record)."""
    _, dist, tri = trimesh.proximity.closest_point(mesh, contacts.reshape(-1, 3))
    assert dist.max() < 1e-6, "contacts must lie on the surface"
    n = mesh.face_normals[tri].reshape(-1, 2, 3)
    d = contacts[:, 1] - contacts[:, 0]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return (d * -n[:, 0]).sum(1), (-d * -n[:, 1]).sum(1)


@pytest.mark.parametrize("name", list(CURVED))
def test_curved_parts_get_grasps_with_default_settings(curved, name):
    mesh, gs = curved[name]
    assert len(mesh.faces) >= 2000 and 0.03 <= mesh.extents.max() <= 0.045
    counts = gs.meta["counts"]
    assert gs.n_grasps >= 100, counts
    assert counts["pairs"] >= 10, counts
    assert counts["samples_surface"] > counts["samples_facets"]


@pytest.mark.parametrize("name", list(CURVED))
def test_curved_grasps_lie_inside_the_friction_cone(curved, name):
    mesh, gs = curved[name]
    c1, c2 = closest_point_cosines(mesh, gs.contacts)
    cos_cone = math.cos(math.atan(GraspPlannerConfig().friction_coefficient))
    assert np.all(c1 >= cos_cone - 1e-9) and np.all(c2 >= cos_cone - 1e-9)


@pytest.mark.parametrize("name", ["ellipsoid", "blob"])
def test_curved_parts_get_50_distinct_contact_pairs(curved, name):
    _, gs = curved[name]
    assert gs.meta["counts"]["distinct_pairs"] >= 50, gs.meta["counts"]


@pytest.mark.parametrize("name", list(CURVED))
def test_both_pads_pass_through_the_planned_contacts(curved, name):
    # the gripper closes along the near contact's inward normal: in its frame the -x pad's
    # plane holds contact 0 and the +x pad's contact 1, both inside the pad, and one of the
    # two contacts faces its pad squarely (on a curved part the other touches off the axis)
    _, gs = curved[name]
    Tinv = np.linalg.inv(gs.T_part_gripper)
    c = np.einsum("nij,nkj->nki", Tinv[:, :3, :3], gs.contacts) + Tinv[:, None, :3, 3]
    np.testing.assert_allclose(c[:, 0, 0], -gs.width / 2, atol=1e-8)
    np.testing.assert_allclose(c[:, 1, 0], gs.width / 2, atol=1e-8)
    assert np.abs(c[..., 1]).max() <= HANDE.finger_half[1]
    assert np.abs(c[..., 2] - HANDE.tcp_offset).max() <= HANDE.pad_depth / 2
    x = gs.T_part_gripper[:, :3, 0]
    square = np.abs(np.einsum("nkj,nj->nk", gs.normals, x)).max(axis=1)
    assert square.min() > 1 - 1e-9


def test_a_ring_is_grasped_across_its_tube_and_across_its_hole(curved):
    _, gs = curved["torus"]
    w = gs.unique().width
    assert np.any(np.abs(w - 0.014) < 0.0005)  # across the 14 mm tube
    assert np.any(w > 0.039)  # from outside, over the hole: 2 * (13 + 7) mm


def test_facets_alone_find_nothing_on_a_scan_like_blob():
    # what the planner did before contacts came from the surface: 0.1 mm vertex noise breaks
    # the blob into facets too small for the boundary margin
    mesh = blob(0)
    facets_only = GraspPlannerConfig(surface_samples=False)
    assert plan_grasps(mesh, config=facets_only).n_grasps == 0
    assert plan_grasps(mesh).n_grasps > 0


def test_pad_on_a_flat_face_passes_and_tilted_it_meets_the_edge_first():
    box = trimesh.creation.box((0.04, 0.04, 0.04))
    cloud = SurfaceCloud(box)
    c = np.array([[0.0, 0.0, 0.02]])
    down = np.array([[0.0, 0.0, -1.0]])
    flat = cloud.patch(c, down, radius=0.011, tolerance=0.0005, reach=0.004)
    assert flat.ok[0] and flat.protrusion[0] < 1e-9
    assert flat.patch_radius[0] == pytest.approx(0.011)  # flat across the whole footprint
    t = math.radians(20)
    tilted = np.array([[math.sin(t), 0.0, -math.cos(t)]])
    r = cloud.patch(c, tilted, radius=0.011, tolerance=0.0005, reach=0.004)
    # the face rises toward the tilted pad by up to 11 mm * tan 20 deg = 4.0 mm
    assert not r.ok[0] and r.protrusion[0] > 0.003


def test_patch_radius_on_a_sphere_follows_its_curvature():
    R, tol = 0.02, 0.0005
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=R)
    cloud = SurfaceCloud(sphere)
    c = np.array([[0.0, 0.0, R]])
    r = cloud.patch(c, np.array([[0.0, 0.0, -1.0]]), radius=0.011, tolerance=tol, reach=0.004)
    assert r.ok[0]
    # the surface falls a distance tol below the tangent plane at sqrt(2 R tol) = 4.5 mm
    assert r.patch_radius[0] == pytest.approx(math.sqrt(2 * R * tol), rel=0.15)


def test_support_point_moves_to_where_a_pad_first_touches():
    R = 0.02
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=R)
    cloud = SurfaceCloud(sphere)
    a = math.radians(15)
    off_pole = np.array([[R * math.sin(a), 0.0, R * math.cos(a)]])
    p, face, moved = cloud.support(
        off_pole, np.array([[0.0, 0.0, -1.0]]), radius=0.011, tolerance=0.0005, reach=0.004
    )
    assert moved[0] and face[0] >= 0
    # a pad pushing down touches the sphere at its top
    assert np.linalg.norm(p[0] - [0, 0, R]) < 0.0015
    on_pole = np.array([[0.0, 0.0, R]])
    p, face, moved = cloud.support(
        on_pole, np.array([[0.0, 0.0, -1.0]]), radius=0.011, tolerance=0.0005, reach=0.004
    )
    assert not moved[0] and face[0] == -1 and np.allclose(p, on_pole)


def test_a_repeat_that_fails_the_patch_test_does_not_stand_in_for_one_that_passes():
    from unsnap.affordance.grasp_antipodal import ContactPairs
    from unsnap.affordance.grasp_surface import distinct_pad_pairs

    box = trimesh.creation.box((0.04, 0.04, 0.04))
    cloud = SurfaceCloud(box)
    # two repeats of one pair across the box (1.5 mm apart): the first 0.5 mm from an edge
    # (its patch ends there, under min_patch_radius), the second 2 mm from it
    y = np.array([0.0195, 0.018])
    p1 = np.stack([np.full(2, -0.02), y, np.zeros(2)], axis=1)
    p2 = p1 * [-1, 1, 1]
    nx = np.tile([1.0, 0, 0], (2, 1))
    pairs = ContactPairs(
        p1, -nx, p2, nx, np.zeros(2, np.int64), np.zeros(2, np.int64), np.arange(2)
    )
    kept, failed = distinct_pad_pairs(
        cloud,
        pairs,
        radius=0.011,
        tolerance=0.0005,
        reach=0.004,
        min_patch_radius=0.0015,
        merge_radius=0.0025,
    )
    assert kept.tolist() == [1] and failed == 1
