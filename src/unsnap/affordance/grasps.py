"""Parallel-jaw grasp planning after Wan et al. 2020 (DESIGN §4.2), for the Hand-E.

Pipeline (each stage its own module): overlapping facets by normal (`grasp_facets`) ->
even contact samples away from facet boundaries (`grasp_sampling`), plus area-weighted
samples on the faces no planar facet covers (`grasp_surface`) -> a ray against each
sample's normal (the closing axis) finds where the far pad touches; keep pairs inside the
friction cone and the jaw (`grasp_antipodal`) and whose pads meet the surface at both
contacts (the pad-patch test, `grasp_surface`), one of each repeated pair; on curved
surfaces, whether the squeeze can turn the part (`grasp_stability`, `grasp_hold`) ->
gripper poses swept about the closing axis, at the midpoint (`grasp_poses`) ->
collision-free against the part and every obstacle (`grasp_collision`) -> scored
(`grasp_scoring`) and ranked distinct contact pairs first (`grasp_diversity`) -> a
`GraspSet`, cached per mesh, obstacles,
gripper and settings (`grasp_cache`).

Everything is in the part frame: the part mesh's own coordinates; obstacles (other parts,
the table) are given already placed in that frame.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import NDArray

from unsnap.affordance import grasp_scoring as scoring
from unsnap.affordance.grasp_antipodal import cone_cosines
from unsnap.affordance.grasp_cache import PLANNER_VERSION, GraspCache, cache_key
from unsnap.affordance.grasp_collision import (
    CollisionStats,
    GripperCollisionChecker,
    is_mirror_symmetric,
)
from unsnap.affordance.grasp_config import GraspPlannerConfig, ScoreWeights
from unsnap.affordance.grasp_diversity import lazy_diverse_order
from unsnap.affordance.grasp_facets import cluster_facets
from unsnap.affordance.grasp_hold import HOLD_ANGLE_DEG, hold_term
from unsnap.affordance.grasp_poses import FLIP_Z, retreat, sweep_poses
from unsnap.affordance.grasp_rays import RayScene
from unsnap.affordance.grasp_sampling import sample_contacts
from unsnap.affordance.grasp_set import GraspSet
from unsnap.affordance.grasp_stability import width_drop
from unsnap.affordance.grasp_surface import (
    SurfaceCloud,
    distinct_pad_pairs,
    find_pad_pairs,
    merge_samples,
    planar_faces,
    sample_surface,
)
from unsnap.errors import MeshError
from unsnap.models.hande import HANDE, HandEGeometry

F64 = NDArray[np.float64]

__all__ = [
    "GraspPlanner",
    "GraspPlannerConfig",
    "GraspSet",
    "ScoreWeights",
    "default_planner",
    "plan_grasps",
    "prepare_mesh",
    "table_obstacle",
]


def prepare_mesh(mesh: trimesh.Trimesh, *, name: str = "part") -> trimesh.Trimesh:
    """A cleaned copy: degenerate and duplicate faces removed, outward normals on a closed
    mesh. Raises `MeshError` for an empty or non-finite mesh."""
    if not isinstance(mesh, trimesh.Trimesh):
        raise MeshError(f"{name}: expected a trimesh.Trimesh, got {type(mesh).__name__}")
    if len(mesh.faces) == 0:
        raise MeshError(f"{name}: the mesh has no faces")
    if not np.isfinite(np.asarray(mesh.vertices)).all():
        raise MeshError(f"{name}: the mesh has non-finite vertices")
    m = mesh.copy()
    m.merge_vertices()
    m.update_faces(m.nondegenerate_faces())
    m.update_faces(m.unique_faces())
    m.remove_unreferenced_vertices()
    if len(m.faces) == 0:
        raise MeshError(f"{name}: every face is degenerate")
    if m.is_watertight and m.is_winding_consistent and m.volume < 0:
        m.invert()
    return m


def table_obstacle(
    height: float = 0.0, *, size: float = 4.0, thickness: float = 0.1
) -> trimesh.Trimesh:
    """A table top as a box mesh whose upper face is the plane z = `height` [m] (use it in
    the part frame: transform it with T_part_world)."""
    box = trimesh.creation.box(extents=(size, size, thickness))
    box.apply_translation((0.0, 0.0, height - thickness / 2))
    return box


def plan_grasps(
    mesh: trimesh.Trimesh,
    *,
    obstacles: Sequence[trimesh.Trimesh] = (),
    config: GraspPlannerConfig | None = None,
    gripper: HandEGeometry = HANDE,
    R_world_part: F64 | None = None,
    part_name: str = "part",
) -> GraspSet:
    """Plan and rank grasps on `mesh` (part frame, [m]); no cache.

    obstacles: meshes already in the part frame that the gripper must not touch.
    R_world_part: (3, 3) the part's orientation in the world, to express the preferred
        approach (world frame) in the part frame; identity when None.
    Returns at most `config.max_candidates` grasps, each in both finger orders, ranked so
    that the first k grasps lie on k distinct contact pairs while there are that many (see
    `grasp_diversity`); `meta["counts"]["distinct_pairs"]` counts the pairs kept.
    """
    cfg = config or GraspPlannerConfig()
    timings: dict[str, float] = {}
    t0 = time.perf_counter()

    def lap(stage: str) -> None:
        nonlocal t0
        t = time.perf_counter()
        timings[stage] = timings.get(stage, 0.0) + (t - t0)
        t0 = t

    part = prepare_mesh(mesh, name=part_name)
    obst = [prepare_mesh(o, name=f"{part_name} obstacle {i}") for i, o in enumerate(obstacles)]
    closed = bool(part.is_watertight and part.is_winding_consistent)
    rng = np.random.default_rng(cfg.seed)
    lap("prepare")

    facets = cluster_facets(part, angle_deg=cfg.facet_angle_deg, min_area=cfg.min_facet_area)
    lap("facets")
    samples = sample_contacts(
        part,
        facets,
        spacing=cfg.sample_spacing,
        max_samples=cfg.max_samples,
        boundary_margin=cfg.boundary_margin,
        rng=rng,
    )
    n_facet_samples = len(samples)
    planar = planar_faces(part, facets)
    if cfg.surface_samples:
        curved = np.flatnonzero(~planar)
        extra = sample_surface(
            part,
            faces=curved,
            spacing=max(
                cfg.surface_spacing, cfg.surface_spacing_per_size * float(part.extents.max())
            ),
            max_samples=max(1, cfg.max_samples - len(samples)),
            avoid=samples.points,
            avoid_radius=samples.spacing,
            rng=rng,
        )
        samples = merge_samples(samples, extra)
    lap("sampling")

    wmin, wmax = cfg.width_limits(gripper.stroke)
    scene = RayScene([part])
    cloud = SurfaceCloud(part, seed=cfg.seed)
    pad_radius = gripper.finger_half[1]
    reach = 0.5 * cfg.opening_clearance
    pairs = find_pad_pairs(
        scene,
        cloud,
        samples.points,
        samples.normals,
        samples.faces,
        mu=cfg.friction_coefficient,
        min_width=wmin,
        max_width=wmax,
        radius=pad_radius,
        tolerance=cfg.patch_tolerance,
        reach=reach,
    )
    n_antipodal = len(pairs)
    lap("rays")

    kept, n_rejected_patch = distinct_pad_pairs(
        cloud,
        pairs,
        radius=pad_radius,
        tolerance=cfg.patch_tolerance,
        reach=reach,
        min_patch_radius=cfg.min_patch_radius,
        merge_radius=0.5 * samples.spacing,
    )
    pairs = pairs.take(kept)
    n_unique = len(pairs)
    # squeeze stability where a pad touches a curved surface; on planar facets a turn of the
    # part lifts a pad onto its rim and opens the pads: taken to hold
    on_curve = ~planar[pairs.face1] | ~planar[pairs.face2]
    hold = np.ones(len(pairs))
    c = np.flatnonzero(on_curve)
    if len(c):
        drop = width_drop(
            cloud,
            pairs.p1[c],
            pairs.p2[c],
            axis=pairs.closing_axis[c],
            radius=pad_radius,
            reach=reach,
            angles_deg=(HOLD_ANGLE_DEG,),
        )
        hold[c] = hold_term(drop[:, 0])
    likely = np.flatnonzero(hold >= cfg.min_hold_probability)
    pairs, hold, on_curve = pairs.take(likely), hold[likely], on_curve[likely]
    lap("patch")

    T, pair_idx, depth = sweep_poses(
        pairs.p1,
        pairs.p2,
        rotation_steps=cfg.rotation_steps,
        depth_offsets=cfg.depth_offsets,
        tcp_offset=gripper.tcp_offset,
        axis=pairs.closing_axis,
    )
    width = pairs.width[pair_idx]
    opening = np.minimum(width + cfg.opening_clearance, gripper.stroke)
    mid = 0.5 * (pairs.p1 + pairs.p2)[pair_idx]
    lap("poses")

    # the terms of a pair are computed once per pair, then given to each of its poses
    c1, c2 = cone_cosines(pairs.p1, pairs.n1, pairs.p2, pairs.n2)
    com = np.asarray(part.center_mass if closed else part.centroid, dtype=float)
    radius = float(np.linalg.norm(part.vertices - com, axis=1).max())
    R_wp = np.eye(3) if R_world_part is None else np.asarray(R_world_part, float)
    preferred = R_wp.T @ np.asarray(cfg.preferred_approach, float)
    pad_area = 2.0 * gripper.finger_half[1] * gripper.pad_depth
    terms = {
        "alignment": scoring.alignment_term(c1, c2, float(np.cos(cfg.cone_half_angle)))[pair_idx],
        "center_of_mass": scoring.center_of_mass_term(pairs.p1, pairs.p2, com, radius)[pair_idx],
        "facet_area": scoring.facet_area_term(
            facets.face_area_max[pairs.face1], facets.face_area_max[pairs.face2], pad_area
        )[pair_idx],
        "approach": scoring.approach_term(T[:, :3, 2], preferred),
        "hold": hold[pair_idx],
    }
    # pairs on planar facets keep `weights.hold`; pairs touching a curved surface rank by
    # `weights.curved_hold`
    curved_weights = dataclasses.replace(cfg.weights, hold=cfg.weights.curved_hold)
    quality = np.where(
        on_curve[pair_idx],
        scoring.combine(terms, curved_weights),
        scoring.combine(terms, cfg.weights),
    ) * scoring.depth_factor(depth, 0.5 * gripper.pad_depth)
    lap("scoring")

    checker = GripperCollisionChecker(
        part, obst, gripper=gripper, part_closed=closed, part_scene=scene
    )
    stats = CollisionStats()
    asymmetric = not all(is_mirror_symmetric(gripper, float(w)) for w in (0.0, gripper.stroke))

    def is_free(idx: NDArray[np.int64]) -> NDArray[np.bool_]:
        bad = checker.colliding(
            T[idx], opening[idx], interior_points=mid[idx] if closed else None, stats=stats
        )
        if cfg.approach_distance > 0 and (~bad).any():
            ok = np.flatnonzero(~bad)
            T_pre = retreat(T[idx[ok]], cfg.approach_distance)
            bad[ok] |= checker.colliding(T_pre, opening[idx[ok]], stats=stats)
        if asymmetric and (~bad).any():
            # the twins' collision differs: keep a grasp only if both finger orders are free
            ok = np.flatnonzero(~bad)
            bad[ok] |= checker.colliding(T[idx[ok]] @ FLIP_Z, opening[idx[ok]], stats=stats)
        return ~bad

    # distinct pairs first: every pair's best collision-free pose, then every pair's second
    # best, ...; only the poses that can make the list are checked
    order, n_checked, n_free = lazy_diverse_order(
        pair_idx, quality, is_free, limit=cfg.max_candidates
    )
    lap("collision")

    n = len(order)
    rows = np.repeat(order, 2)
    twin = np.tile([0, 1], n)
    T_out = T[rows].copy()
    T_out[twin == 1] = T_out[twin == 1] @ FLIP_Z
    pr = pair_idx[rows]
    cont = np.stack([pairs.p1[pr], pairs.p2[pr]], axis=1)
    norm = np.stack([pairs.n1[pr], pairs.n2[pr]], axis=1)
    cont[twin == 1] = cont[twin == 1][:, ::-1]
    norm[twin == 1] = norm[twin == 1][:, ::-1]
    meta = {
        "planner_version": PLANNER_VERSION,
        "config": cfg.to_dict(),
        "closed_mesh": closed,
        "faces": len(part.faces),
        "obstacles": len(obst),
        "counts": {
            "facets": len(facets),
            "samples": len(samples),
            "samples_facets": n_facet_samples,
            "samples_surface": len(samples) - n_facet_samples,
            "antipodal_pairs": n_antipodal,
            "rejected_patch": n_rejected_patch,
            "merged_repeats": n_antipodal - n_rejected_patch - n_unique,
            "rejected_unlikely_hold": n_unique - len(pairs),
            "pairs_on_curved_surface": int(on_curve.sum()),
            "spacing_m": samples.spacing,
            "pairs": len(pairs),
            "poses": len(T),
            "checked_poses": n_checked,
            "collision_free": n_free,
            "rejected_palm_ray": stats.palm_ray,
            "rejected_lattice": stats.lattice,
            "checked_fcl": stats.fcl_checked,
            "rejected_fcl": stats.fcl,
            "rejected_containment": stats.containment,
            "grasps": n,
            "distinct_pairs": int(np.unique(pair_idx[order]).size),
        },
        "timings_s": timings,
    }
    lap("output")
    meta["timings_s"] = dict(timings)
    return GraspSet(
        T_part_gripper=T_out,
        width=width[rows],
        opening=opening[rows],
        contacts=cont,
        normals=norm,
        quality=quality[rows],
        grasp_id=np.repeat(np.arange(n), 2).astype(np.int64),
        finger_order=twin.astype(np.int64),
        depth_offset=depth[rows],
        part=part_name,
        meta=meta,
    )


class GraspPlanner:
    """`plan_grasps` with its settings and a cache (memory, plus disk if `cache_dir`).

    >>> planner = GraspPlanner(GraspPlannerConfig(rotation_steps=8))
    >>> grasps = planner.plan(trimesh.creation.box((0.04, 0.03, 0.1)))  # doctest: +SKIP
    """

    def __init__(
        self,
        config: GraspPlannerConfig | None = None,
        *,
        gripper: HandEGeometry = HANDE,
        cache_dir: str | Path | None = None,
        cache: GraspCache | None = None,
    ) -> None:
        self.config = config or GraspPlannerConfig()
        self.gripper = gripper
        self.cache = cache if cache is not None else GraspCache(cache_dir)

    def plan(
        self,
        mesh: trimesh.Trimesh,
        *,
        obstacles: Sequence[trimesh.Trimesh] = (),
        R_world_part: F64 | None = None,
        part_name: str = "part",
        use_cache: bool = True,
    ) -> GraspSet:
        """Cached `plan_grasps`; `meta["cache"]` says "memory", "disk" or "miss"."""
        R = np.eye(3) if R_world_part is None else np.asarray(R_world_part, float)
        key = cache_key(
            mesh,
            obstacles,
            self.gripper,
            self.config,
            {"R_world_part": np.round(R, 9).tolist(), "part": part_name},
        )
        before = dict(self.cache.hits)
        if use_cache:
            hit = self.cache.get(key)
            if hit is not None:
                source = "memory" if self.cache.hits["memory"] > before["memory"] else "disk"
                return GraspSet(
                    **{k: getattr(hit, k) for k in hit.__dataclass_fields__ if k != "meta"},
                    meta={**hit.meta, "cache": source, "cache_key": key},
                )
        gs = plan_grasps(
            mesh,
            obstacles=obstacles,
            config=self.config,
            gripper=self.gripper,
            R_world_part=R,
            part_name=part_name,
        )
        gs.meta["cache_key"] = key
        if use_cache:
            self.cache.put(key, gs)
        return GraspSet(
            **{k: getattr(gs, k) for k in gs.__dataclass_fields__ if k != "meta"},
            meta={**gs.meta, "cache": "miss"},
        )


_DEFAULT: GraspPlanner | None = None


def default_planner() -> GraspPlanner:
    """A process-wide planner with default settings and a memory cache, so that the viewer,
    the session and the CLI planning the same part share one result."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = GraspPlanner()
    return _DEFAULT
