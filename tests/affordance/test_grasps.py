"""Grasp planner: the grasps a person expects on primitives, none where the jaw cannot fit,
and every candidate antipodal and collision-free by checks independent of the planner
(closest-point normals from trimesh, boolean intersection volumes from manifold3d)."""

from __future__ import annotations

import json
import math

import manifold3d
import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from unsnap.affordance.grasp_cache import GraspCache
from unsnap.affordance.grasp_collision import GripperCollisionChecker
from unsnap.affordance.grasp_diversity import pair_ids
from unsnap.affordance.grasp_facets import cluster_facets, point_segment_distance
from unsnap.affordance.grasp_poses import FLIP_Z
from unsnap.affordance.grasp_primitives import primitive, rounded_box
from unsnap.affordance.grasp_rays import RayScene
from unsnap.affordance.grasp_sampling import thin_points
from unsnap.affordance.grasps import (
    GraspPlanner,
    GraspPlannerConfig,
    GraspSet,
    plan_grasps,
    table_obstacle,
)
from unsnap.errors import ConfigError, MeshError
from unsnap.models.hande import HANDE

CFG = GraspPlannerConfig()
COS_CONE = math.cos(math.atan(CFG.friction_coefficient))

SHAPES = {
    "box": "box:0.04,0.035,0.1",
    "cylinder": "cylinder:0.02,0.1",
    "sphere": "sphere:0.02",
    "plate": "plate:0.12,0.08,0.003",
}


@pytest.fixture(scope="module")
def planned() -> dict[str, tuple[trimesh.Trimesh, GraspSet]]:
    out = {}
    for name, spec in SHAPES.items():
        mesh = primitive(spec)
        out[name] = (mesh, plan_grasps(mesh, part_name=name))
    # an irregular, rotated part: nothing lines up with the frame's axes
    blob = rounded_box((0.045, 0.03, 0.07), faces=3000, roundness=0.5)
    blob.apply_transform(
        trimesh.transformations.random_rotation_matrix(np.random.default_rng(3).random(3))
    )
    out["blob"] = (blob, plan_grasps(blob, part_name="blob"))
    return out


# ---------------------------------------------------------------- independent checks


def _manifold(m: trimesh.Trimesh) -> manifold3d.Manifold:
    return manifold3d.Manifold(
        manifold3d.Mesh(np.asarray(m.vertices, np.float32), np.asarray(m.faces, np.uint32))
    )


def gripper_meshes(T_part_gripper: np.ndarray, opening: float) -> list[trimesh.Trimesh]:
    out = []
    for T_g_box, half in HANDE.collision_boxes(opening):
        b = trimesh.creation.box(extents=2 * np.asarray(half))
        b.apply_transform(T_part_gripper @ T_g_box)
        out.append(b)
    return out


def intersection_volume(T: np.ndarray, opening: float, solids: list[manifold3d.Manifold]) -> float:
    """Volume [m^3] shared by the gripper's boxes and the solids (manifold3d booleans)."""
    return sum((_manifold(b) ^ s).volume() for b in gripper_meshes(T, opening) for s in solids)


def independent_cone_cosines(mesh: trimesh.Trimesh, gs: GraspSet) -> tuple[np.ndarray, np.ndarray]:
    """Cosines of squeeze vs inward normal at both contacts, normals from closest points."""
    _, dist, tri = trimesh.proximity.closest_point(mesh, gs.contacts.reshape(-1, 3))
    assert dist.max() < 1e-6, "contacts must lie on the surface"
    n = mesh.face_normals[tri].reshape(-1, 2, 3)
    d = gs.contacts[:, 1] - gs.contacts[:, 0]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return (d * -n[:, 0]).sum(1), (-d * -n[:, 1]).sum(1)


def axes(gs: GraspSet) -> np.ndarray:
    return gs.T_part_gripper[:, :3, 0]


# ---------------------------------------------------------------- expected grasps


def test_box_grasps_across_each_pair_of_faces_that_fits(planned):
    _, gs = planned["box"]
    assert len(gs) > 0
    ax = np.abs(axes(gs))
    along = np.argmax(ax, axis=1)
    assert (ax.max(axis=1) > 1 - 1e-6).all(), "box grasps squeeze straight across faces"
    assert set(along.tolist()) == {0, 1}, "across x (40 mm) and y (35 mm), never z (100 mm)"
    np.testing.assert_allclose(gs.width[along == 0], 0.040, atol=1e-6)
    np.testing.assert_allclose(gs.width[along == 1], 0.035, atol=1e-6)


@pytest.mark.parametrize(
    "spec", ["box:0.06,0.07,0.08", "sphere:0.03", "cylinder:0.03,0.09", "box:0.046,0.3,0.3"]
)
def test_no_grasp_where_the_jaw_cannot_fit(spec):
    gs = plan_grasps(primitive(spec))
    assert len(gs) == 0
    assert gs.meta["counts"]["pairs"] == 0


def test_cylinder_grasps_across_the_diameter(planned):
    _, gs = planned["cylinder"]
    assert gs.n_grasps > 20
    np.testing.assert_allclose(np.abs(axes(gs)[:, 2]), 0.0, atol=1e-6)  # axis perpendicular to z
    np.testing.assert_allclose(gs.width, 0.04 * math.cos(math.pi / 64), atol=1e-5)
    # the squeeze line passes the axis within half a side of the 64-gon
    mid = gs.contacts.mean(axis=1)
    assert np.linalg.norm(mid[:, :2], axis=1).max() <= 0.02 * math.sin(math.pi / 64) + 1e-9


def test_puck_is_grasped_across_its_flats_only():
    gs = plan_grasps(primitive("cylinder:0.04,0.02"))
    assert len(gs) > 0
    np.testing.assert_allclose(np.abs(axes(gs)[:, 2]), 1.0, atol=1e-6)
    np.testing.assert_allclose(gs.width, 0.02, atol=1e-6)


def test_sphere_grasps_pass_through_the_centre(planned):
    mesh, gs = planned["sphere"]
    assert gs.n_grasps >= 10
    p1, p2 = gs.contacts[:, 0], gs.contacts[:, 1]
    d = (p2 - p1) / np.linalg.norm(p2 - p1, axis=1, keepdims=True)
    perp = -p1 - (-p1 * d).sum(1, keepdims=True) * d  # centre at the origin
    # a face's normal through a point of it misses the centre by at most the distance to
    # the face's circumcentre (on the centre's line), less than its longest edge
    longest_edge = float(mesh.edges_unique_length.max())
    assert np.linalg.norm(perp, axis=1).max() < longest_edge
    assert np.all(gs.width > 0.038) and np.all(gs.width < 0.0401)
    # grasps come from many directions
    assert np.linalg.svd(np.abs(d), compute_uv=False).min() > 0.1


def test_thin_plate_is_pinched_near_its_edges(planned):
    _, gs = planned["plate"]
    assert gs.n_grasps > 20
    np.testing.assert_allclose(np.abs(axes(gs)[:, 2]), 1.0, atol=1e-6)  # through the thickness
    np.testing.assert_allclose(gs.width, 0.003, atol=1e-6)
    np.testing.assert_allclose(gs.T_part_gripper[:, 2, 2], 0.0, atol=1e-6)  # approach in-plane
    # the housing stops at the edge: the contact must be within the pad-to-housing gap of it
    gap = HANDE.body_center_z + HANDE.body_half[2]
    mid = gs.contacts.mean(axis=1)
    edge = np.minimum(0.06 - np.abs(mid[:, 0]), 0.04 - np.abs(mid[:, 1]))
    reach = HANDE.tcp_offset - gap - min(CFG.depth_offsets)
    assert edge.max() <= reach + 1e-9
    # and the approach comes from that edge's side
    app = gs.T_part_gripper[:, :3, 2]
    assert np.all((app[:, :2] * mid[:, :2]).sum(axis=1) < 0)


def test_wedge_flanks_outside_the_friction_cone_are_never_squeezed():
    # 50 deg flanks: the squeeze across them is 50 deg off one normal, beyond atan(0.4)
    pts = [(sx * 0.02, y, 0.0) for sx in (-1, 1) for y in (-0.02, 0.02)] + [
        (0, y, 0.0168) for y in (-0.02, 0.02)
    ]
    mesh = trimesh.Trimesh(np.array(pts)).convex_hull
    gs = plan_grasps(mesh)
    assert gs.n_grasps > 0
    np.testing.assert_allclose(np.abs(axes(gs)[:, 1]), 1.0, atol=1e-9)  # only across the ends
    # point contacts (the pad-patch test off): with mu = 1.5 the flanks become antipodal
    points = GraspPlannerConfig(friction_coefficient=1.5, patch_tolerance=0.01, min_patch_radius=0)
    loose = plan_grasps(mesh, config=points)
    assert (np.abs(axes(loose)[:, 1]) < 0.9).any(), "with mu = 1.5 the flanks become antipodal"
    # a flat pad pressed on a flank meets the base 50 deg off its plane only on an edge:
    # the pad-patch test keeps no such pair even at mu = 1.5
    pads = plan_grasps(mesh, config=GraspPlannerConfig(friction_coefficient=1.5))
    np.testing.assert_allclose(np.abs(axes(pads)[:, 1]), 1.0, atol=1e-9)


def test_blob_has_grasps_inside_the_jaw(planned):
    _, gs = planned["blob"]
    assert gs.n_grasps > 20
    lo, hi = CFG.width_limits(HANDE.stroke)
    assert np.all((gs.width >= lo) & (gs.width <= hi))


# ---------------------------------------------------------------- invariants of every result


@pytest.mark.parametrize("name", [*SHAPES, "blob"])
def test_every_candidate_is_antipodal_on_both_normals(planned, name):
    mesh, gs = planned[name]
    c1, c2 = independent_cone_cosines(mesh, gs)
    assert np.all(c1 >= COS_CONE - 1e-9)
    assert np.all(c2 >= COS_CONE - 1e-9)


@pytest.mark.parametrize("name", [*SHAPES, "blob"])
def test_every_candidate_is_collision_free(planned, name):
    mesh, gs = planned[name]
    solid = [_manifold(mesh)]
    u = gs.unique()
    rows = np.unique(np.linspace(0, len(u) - 1, min(len(u), 40)).astype(int))
    for i in rows:
        assert intersection_volume(u.T_part_gripper[i], u.opening[i], solid) < 1e-12


@pytest.mark.parametrize("name", [*SHAPES, "blob"])
def test_pads_centre_on_the_contacts(planned, name):
    _, gs = planned[name]
    tcp = gs.tcp_positions(HANDE.tcp_offset)
    mid = gs.contacts.mean(axis=1)
    np.testing.assert_allclose(
        tcp, mid + gs.depth_offset[:, None] * gs.T_part_gripper[:, :3, 2], atol=1e-9
    )
    # in the gripper frame the -x finger touches contact 0, the +x finger contact 1
    Tinv = np.linalg.inv(gs.T_part_gripper)
    c = np.einsum("nij,nkj->nki", Tinv[:, :3, :3], gs.contacts) + Tinv[:, None, :3, 3]
    np.testing.assert_allclose(c[:, 0, 0], -gs.width / 2, atol=1e-8)
    np.testing.assert_allclose(c[:, 1, 0], gs.width / 2, atol=1e-8)
    assert np.all(gs.opening > gs.width) and np.all(gs.opening <= HANDE.stroke + 1e-12)


def test_finger_orders_are_twins(planned):
    _, gs = planned["box"]
    _, counts = np.unique(gs.grasp_id, return_counts=True)
    assert np.all(counts == 2)
    a, b = gs.T_part_gripper[0::2], gs.T_part_gripper[1::2]
    np.testing.assert_allclose(b, a @ FLIP_Z, atol=1e-12)
    np.testing.assert_allclose(gs.contacts[1::2], gs.contacts[0::2][:, ::-1])
    # ranked distinct pairs first (test_grasp_diversity): each pair's grasps best first
    pair = pair_ids(gs)[0::2]
    q = gs.quality[0::2]
    for p in np.unique(pair):
        assert np.all(np.diff(q[pair == p]) <= 1e-12), "each pair's grasps ranked best first"
    assert (
        gs.top(5).n_grasps == 5 and len(gs.top(5)) == 5 and len(gs.top(5, both_orders=True)) == 10
    )


def test_obstacles_exclude_grasps_through_them():
    box = primitive("box:0.04,0.035,0.1")
    table = table_obstacle(-0.05)  # box resting on the table
    cfg = GraspPlannerConfig(max_candidates=100_000)
    gs = plan_grasps(box, obstacles=[table], config=cfg)
    assert gs.n_grasps > 10
    solids = [_manifold(table)]
    u = gs.unique()
    for i in range(0, len(u), max(1, len(u) // 30)):
        assert intersection_volume(u.T_part_gripper[i], u.opening[i], solids) < 1e-12
    # without the table some grasps come from below; with it none do
    free = plan_grasps(box, config=cfg)
    assert free.T_part_gripper[:, 2, 2].max() > 0.99
    assert gs.T_part_gripper[:, 2, 2].max() < 0.5
    assert free.n_grasps > gs.n_grasps


def test_checker_agrees_with_boolean_volumes_on_random_poses():
    part = primitive("box:0.04,0.035,0.1")
    wall = trimesh.creation.box((0.02, 0.3, 0.3))
    wall.apply_translation((0.08, 0, 0))
    checker = GripperCollisionChecker(part, [wall])
    rng = np.random.default_rng(7)
    n = 250
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, random_state=8).as_matrix()
    T[:, :3, 3] = rng.uniform(-0.1, 0.1, (n, 3)) - HANDE.tcp_offset * T[:, :3, 2]
    T[:10, :3, 3] = rng.uniform(-0.004, 0.004, (10, 3))  # the flange inside the part
    opening = rng.uniform(0.0, HANDE.stroke, n)
    got = checker.colliding(T, opening)
    solids = [_manifold(part), _manifold(wall)]
    ref = np.array([intersection_volume(T[i], opening[i], solids) > 1e-12 for i in range(n)])
    assert 0.2 < ref.mean() < 0.9
    np.testing.assert_array_equal(got, ref)


def test_palm_ray_stage_only_rejects_real_collisions():
    from unsnap.affordance.grasp_antipodal import find_pairs
    from unsnap.affordance.grasp_poses import sweep_poses

    part = primitive("plate:0.12,0.08,0.003")
    scene = RayScene([part])
    pts, faces = trimesh.sample.sample_surface(part, 300, seed=4)
    pairs = find_pairs(
        scene, pts, part.face_normals[faces], faces, mu=0.4, min_width=0.001, max_width=0.042
    )
    T, idx, _ = sweep_poses(
        pairs.p1,
        pairs.p2,
        rotation_steps=8,
        depth_offsets=(0.0, -0.008),
        tcp_offset=HANDE.tcp_offset,
    )
    rows = np.random.default_rng(5).choice(len(T), 250, replace=False)
    T, idx = T[rows], idx[rows]
    opening = pairs.width[idx] + 0.008
    checker = GripperCollisionChecker(part, part_scene=scene)
    mid = 0.5 * (pairs.p1 + pairs.p2)[idx]
    with_palm = checker.colliding(T, opening, interior_points=mid)
    solid = [_manifold(part)]
    ref = np.array([intersection_volume(T[i], opening[i], solid) > 1e-12 for i in range(len(T))])
    assert checker.palm_ray(T, mid).sum() > 50
    np.testing.assert_array_equal(with_palm, ref)


# ---------------------------------------------------------------- stages alone


def test_box_facets_are_its_six_faces():
    f = cluster_facets(primitive("box:0.04,0.035,0.1"), angle_deg=15.0)
    assert len(f) == 6
    np.testing.assert_allclose(np.sort(np.abs(f.normals).max(axis=1)), 1.0)
    np.testing.assert_allclose(
        np.sort(f.areas), np.sort([0.0014, 0.0014, 0.004, 0.004, 0.0035, 0.0035])
    )
    assert all(len(b) == 4 for b in f.boundaries)


def test_sphere_facets_overlap_and_cover_everything():
    mesh = primitive("sphere:0.02")
    f = cluster_facets(mesh, angle_deg=15.0)
    cover = np.bincount(np.concatenate(f.faces), minlength=len(mesh.faces))
    assert cover.min() >= 1 and cover.max() >= 2
    for faces, n in zip(f.faces, f.normals, strict=True):
        assert np.all(mesh.face_normals[faces] @ n > math.cos(math.radians(30.0)))


def test_point_segment_distance_matches_brute_force():
    rng = np.random.default_rng(0)
    pts, segs = rng.normal(size=(50, 3)), rng.normal(size=(7, 2, 3))
    t = np.linspace(0, 1, 20001)
    brute = np.array(
        [
            min(np.linalg.norm(s[0] + t[:, None] * (s[1] - s[0]) - p, axis=1).min() for s in segs)
            for p in pts
        ]
    )
    np.testing.assert_allclose(point_segment_distance(pts, segs), brute, atol=1e-4)


def test_thinned_points_keep_their_distance():
    pts = np.random.default_rng(1).random((5000, 3)) * 0.1
    keep = thin_points(pts, 0.01, np.random.default_rng(2))
    from scipy.spatial.distance import pdist

    assert len(keep) > 100
    assert pdist(pts[keep]).min() >= 0.01 * (1 - 1e-9)


def test_ray_scene_first_hit_occlusion_and_parity():
    box = primitive("box:0.1,0.1,0.1")
    sc = RayScene([box])
    face, dist = sc.first_hit(
        np.array([[0, 0, -1.0], [0, 0, -1.0]]), np.array([[0, 0, 1.0], [1, 0, 0]])
    )
    assert face[0] >= 0 and face[1] == -1
    np.testing.assert_allclose(dist[0], 0.95, atol=1e-6)
    occ = sc.occluded(
        np.array([[0, 0, -1.0]] * 2), np.array([[0, 0, 1.0]] * 2), np.array([0.9, 1.0])
    )
    np.testing.assert_array_equal(occ, [False, True])
    inside = sc.inside(np.array([[0, 0, 0], [0.049, 0.049, -0.049], [0.051, 0, 0], [1, 1, 1]]))
    np.testing.assert_array_equal(inside, [True, True, False, False])


# ---------------------------------------------------------------- config, cache, files


def test_config_rejects_bad_values_naming_the_field(tmp_path):
    with pytest.raises(ConfigError, match="friction_coefficient"):
        GraspPlannerConfig(friction_coefficient=0.0)
    with pytest.raises(ConfigError, match="rotation_steps"):
        GraspPlannerConfig(rotation_steps=0)
    p = tmp_path / "grasps.yaml"
    p.write_text("grasps:\n  sample_spacing: -1\n")
    with pytest.raises(ConfigError, match=r"grasps\.yaml: sample_spacing: .*allowed range"):
        GraspPlannerConfig.from_yaml(p)
    p.write_text("grasps:\n  spacing: 0.01\n")
    with pytest.raises(ConfigError, match="spacing: unknown field"):
        GraspPlannerConfig.from_yaml(p)
    p.write_text("grasps:\n  rotation_steps: 8\n  depth_offsets: [0.0]\n  weights: {approach: 0}\n")
    cfg = GraspPlannerConfig.from_yaml(p)
    assert cfg.rotation_steps == 8 and cfg.depth_offsets == (0.0,) and cfg.weights.approach == 0


def test_mesh_errors():
    with pytest.raises(MeshError, match="no faces"):
        plan_grasps(trimesh.Trimesh())
    with pytest.raises(MeshError, match="expected a trimesh"):
        plan_grasps("box")  # type: ignore[arg-type]


def test_triangle_soup_is_welded_before_planning():
    box = primitive("box:0.04,0.035,0.1")
    soup = trimesh.Trimesh(
        box.triangles.reshape(-1, 3), np.arange(36).reshape(12, 3), process=False
    )
    assert not soup.is_watertight
    gs = plan_grasps(soup)
    assert gs.meta["closed_mesh"] and gs.n_grasps == plan_grasps(box).n_grasps


def test_planning_is_deterministic():
    mesh = primitive("cylinder:0.02,0.08")
    a, b = plan_grasps(mesh), plan_grasps(mesh)
    np.testing.assert_array_equal(a.T_part_gripper, b.T_part_gripper)


def test_cache_in_memory_and_on_disk(tmp_path):
    mesh = primitive("box:0.03,0.03,0.05")
    cfg = GraspPlannerConfig(rotation_steps=6)
    p1 = GraspPlanner(cfg, cache_dir=tmp_path)
    first = p1.plan(mesh)
    assert first.meta["cache"] == "miss" and len(first) > 0
    assert p1.plan(mesh).meta["cache"] == "memory"
    assert len(list(tmp_path.glob("*.npz"))) == 1
    fresh = GraspPlanner(cfg, cache_dir=tmp_path).plan(mesh)
    assert fresh.meta["cache"] == "disk"
    np.testing.assert_array_equal(fresh.T_part_gripper, first.T_part_gripper)
    # another setting, another gripper opening or an obstacle is another entry
    assert (
        GraspPlanner(GraspPlannerConfig(rotation_steps=8), cache_dir=tmp_path)
        .plan(mesh)
        .meta["cache"]
        == "miss"
    )
    assert p1.plan(mesh, obstacles=[table_obstacle(-0.025)]).meta["cache"] == "miss"
    # a damaged file is recomputed, not trusted
    for f in tmp_path.glob("*.npz"):
        f.write_bytes(b"junk")
    assert GraspPlanner(cfg, cache=GraspCache(tmp_path)).plan(mesh).meta["cache"] == "miss"


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_grasp_files_round_trip(planned, tmp_path, suffix):
    _, gs = planned["box"]
    path = gs.top(7, both_orders=True).save(tmp_path / f"g{suffix}")
    back = GraspSet.load(path)
    np.testing.assert_allclose(back.T_part_gripper, gs.T_part_gripper[:14])
    np.testing.assert_array_equal(back.grasp_id, gs.grasp_id[:14])
    assert back.part == "box" and back.meta["counts"]["grasps"] == gs.meta["counts"]["grasps"]
    if suffix == ".json":
        doc = json.loads(path.read_text())
        assert doc["frame"] == "part" and doc["units"] == "m" and len(doc["candidates"]) == 14
    with pytest.raises(ConfigError):
        gs.save(tmp_path / "g.txt")


# ---------------------------------------------------------------- assemblies


def _box(lo, hi) -> manifold3d.Manifold:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return manifold3d.Manifold.cube(tuple(hi - lo)).translate(tuple(lo))


def _trimesh(m: manifold3d.Manifold) -> trimesh.Trimesh:
    mesh = m.to_mesh()
    return trimesh.Trimesh(np.asarray(mesh.vert_properties)[:, :3], np.asarray(mesh.tri_verts))


def stand_in_condenser() -> tuple[trimesh.Trimesh, trimesh.Trimesh]:
    """(housing, cover) in the world frame: a sheet-metal box with a front window, and a
    front cover wrapping it (flanges on the sides and the roof) whose window carries ribs."""
    W, D, H, t, g = 0.8, 0.3, 0.55, 0.003, 0.0005
    wall = 0.0025
    housing = (
        _box((-W / 2, -D / 2, 0), (W / 2, D / 2, H))
        - _box((-W / 2 + wall, -D / 2 + wall, wall), (W / 2 - wall, D / 2 - wall, H - wall))
        - _box((-0.25, -D / 2 - 0.01, 0.1), (0.05, -D / 2 + 0.01, 0.45))
    )
    yf = -D / 2 - g
    cover = (
        _box((-W / 2 - g - t, yf - t, 0.01), (W / 2 + g + t, yf, H + g + t))
        + _box((W / 2 + g, yf - t, 0.01), (W / 2 + g + t, yf + 0.06, H + g + t))
        + _box((-W / 2 - g - t, yf - t, 0.01), (-W / 2 - g, yf + 0.06, H + g + t))
        + _box((-W / 2 - g - t, yf - t, H + g), (W / 2 + g + t, yf + 0.06, H + g + t))
    ) - _box((-0.24, yf - 0.01, 0.11), (0.04, yf + 0.01, 0.44))
    for x in (-0.17, -0.1, -0.03):
        cover = cover + _box((x - 0.006, yf - 0.015, 0.11), (x + 0.006, yf, 0.44))
    return _trimesh(housing), _trimesh(cover)


def _assert_no_grasp_touches(
    gs: GraspSet, T_world_part: np.ndarray, solids_world: list[trimesh.Trimesh]
):
    solids = [_manifold(s) for s in solids_world]
    u = gs.unique()
    T_world = u.poses_in(T_world_part)
    for i in range(len(u)):
        assert intersection_volume(T_world[i], u.opening[i], solids) < 1e-12, f"grasp {i} collides"


def test_stand_in_cover_grasps_never_touch_the_housing():
    from types import SimpleNamespace

    from unsnap.affordance.grasp_assembly import plan_assembly_grasps

    housing, cover = stand_in_condenser()
    assert housing.is_watertight and cover.is_watertight
    # the shape of unsnap.assembly.model.Assembly that the planner reads
    asm = SimpleNamespace(
        parts={
            "housing": SimpleNamespace(mesh=housing, T_world_part=np.eye(4)),
            "cover": SimpleNamespace(mesh=cover, T_world_part=np.eye(4)),
        }
    )
    gs, T = plan_assembly_grasps(asm, "cover")
    assert gs.n_grasps > 50, "the ribs in the window are graspable from the front"
    assert plan_assembly_grasps(asm, "cover")[0].meta["cache"] == "memory"
    assert gs.meta["counts"]["rejected_fcl"] > 0, "some poses only fcl could reject"
    _assert_no_grasp_touches(gs, T, [housing, table_obstacle(0.0), cover])
    c1, c2 = independent_cone_cosines(cover, gs)
    assert min(c1.min(), c2.min()) >= COS_CONE - 1e-9


def test_builtin_condenser_cover_grasps_never_touch_the_housing():
    from unsnap.affordance.grasp_assembly import plan_assembly_grasps
    from unsnap.assembly import load_builtin

    asm = load_builtin()
    gs, T = plan_assembly_grasps(asm, asm.target)
    assert gs.n_grasps > 0
    others = [p.mesh_world() for name, p in asm.parts.items() if name != asm.target]
    _assert_no_grasp_touches(
        gs, T, [*others, table_obstacle(0.0), asm.part(asm.target).mesh_world()]
    )
    c1, c2 = independent_cone_cosines(asm.part(asm.target).mesh, gs)
    assert min(c1.min(), c2.min()) >= COS_CONE - 1e-9
