"""Batch collision of the Hand-E's boxes (housing, mount, fingers) with a part and its
obstacles, exact, in three stages that each only ever prove collisions:

1. palm ray (closed part only): from a point known to be inside the part (the contacts'
   midpoint) toward the palm; if it leaves no surface before the housing, material fills the
   space between the pads up to the housing;
2. segment lattice: the boxes' edges and centre lines as Embree any-hit rays; a hit means
   the surface passes through a box;
3. python-fcl on what is left: a broad-phase manager of every remaining box against the
   meshes' BVHs, plus containment (a box wholly inside a closed mesh, or a mesh wholly inside
   a box), which surface tests cannot see.

Stages 1-2 are cheap filters; stage 3 decides every pose they do not reject.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh
from numpy.typing import NDArray

from unsnap.affordance.grasp_rays import RayScene
from unsnap.models.hande import HANDE, HandEGeometry

F64 = NDArray[np.float64]
B = NDArray[np.bool_]

_CORNERS = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
_EDGES = [
    (a, b)
    for a in range(8)
    for b in range(a + 1, 8)
    if np.abs(_CORNERS[a] - _CORNERS[b]).sum() == 2
]


def gripper_boxes(gripper: HandEGeometry, opening: float) -> tuple[F64, F64]:
    """(centres (4, 3) [m], half sizes (4, 3) [m]) of the gripper's collision boxes in the
    gripper frame at jaw `opening` [m]; all are axis-aligned in that frame."""
    boxes = gripper.collision_boxes(min(max(opening, 0.0), gripper.stroke))
    c = np.array([T[:3, 3] for T, _ in boxes])
    h = np.array([np.asarray(hs, float) for _, hs in boxes])
    if any(np.abs(T[:3, :3] - np.eye(3)).max() > 1e-12 for T, _ in boxes):
        raise ValueError("collision boxes must be axis-aligned in the gripper frame")
    return c, h


def gripper_boxes_batch(gripper: HandEGeometry, openings: F64) -> tuple[F64, F64]:
    """(centres (m, b, 3), half sizes (b, 3)) for (m,) openings [m].

    The box centres move linearly with the opening (the fingers travel symmetrically);
    this is checked against the geometry, and each opening is evaluated alone otherwise.
    """
    w = np.clip(np.asarray(openings, float), 0.0, gripper.stroke)
    c0, h0 = gripper_boxes(gripper, 0.0)
    c1, h1 = gripper_boxes(gripper, gripper.stroke)
    cm, hm = gripper_boxes(gripper, 0.37 * gripper.stroke)
    linear = (
        np.allclose(h0, h1)
        and np.allclose(h0, hm)
        and np.allclose(cm, c0 + 0.37 * (c1 - c0), atol=1e-12)
    )
    if linear:
        return c0[None] + (w / gripper.stroke)[:, None, None] * (c1 - c0)[None], h0
    cs = np.array([gripper_boxes(gripper, float(x))[0] for x in w]).reshape(len(w), *c0.shape)
    return cs, h0


def is_mirror_symmetric(gripper: HandEGeometry, opening: float) -> bool:
    """True when the collision boxes are unchanged by the finger swap (180 deg about z), so
    that both finger orders share one collision result."""
    c, h = gripper_boxes(gripper, opening)
    flipped = c * np.array([-1.0, -1.0, 1.0])
    key = {(tuple(np.round(a, 9)), tuple(np.round(b, 9))) for a, b in zip(c, h, strict=True)}
    return key == {
        (tuple(np.round(a, 9)), tuple(np.round(b, 9))) for a, b in zip(flipped, h, strict=True)
    }


def box_segments(center: F64, half: F64) -> tuple[F64, F64]:
    """(starts (s, 3), ends (s, 3)): the 12 edges and 3 centre lines of a box, in its frame."""
    corners = center + _CORNERS * half
    a = [corners[i] for i, _ in _EDGES]
    b = [corners[j] for _, j in _EDGES]
    for ax in range(3):
        e = np.zeros(3)
        e[ax] = half[ax]
        a.append(center - e)
        b.append(center + e)
    return np.array(a), np.array(b)


@dataclass
class CollisionStats:
    """How many poses each stage rejected, and how many reached python-fcl."""

    palm_ray: int = 0
    lattice: int = 0
    fcl_checked: int = 0
    fcl: int = 0
    containment: int = 0


class GripperCollisionChecker:
    """Collision of the gripper with `part` and `obstacles`, all in the part frame [m].

    part_closed: whether the part is a closed, outward-oriented surface (enables the palm
    ray and containment tests for it); obstacles that are not closed skip containment.
    part_scene: an existing `RayScene` of the part alone, to share.
    """

    def __init__(
        self,
        part: trimesh.Trimesh,
        obstacles: Sequence[trimesh.Trimesh] = (),
        *,
        gripper: HandEGeometry = HANDE,
        part_closed: bool | None = None,
        part_scene: RayScene | None = None,
    ) -> None:
        import fcl

        self._fcl = fcl
        self.gripper = gripper
        self.meshes = [part, *obstacles]
        self.closed = [
            bool(part.is_watertight and part.is_winding_consistent)
            if part_closed is None
            else part_closed,
            *(bool(m.is_watertight and m.is_winding_consistent) for m in obstacles),
        ]
        self.part_scene = part_scene if part_scene is not None else RayScene([part])
        self.all_scene = RayScene(self.meshes) if obstacles else self.part_scene
        self.scenes = [self.part_scene, *(RayScene([m]) for m in obstacles)]
        # BVHs are built on first use: python-fcl copies every vertex and triangle in
        # Python (~0.4 s for 1e5 faces), which a call that the ray stages settle never needs
        self._manager: tuple[Any, list[Any]] | None = None
        self._probe = np.array([np.asarray(m.vertices[0], float) for m in self.meshes])

    # ------------------------------------------------------------------ stages
    def palm_ray(self, T: F64, interior: F64) -> B:
        """(m,) True where the part's material reaches the housing between the pads.

        interior: (m, 3) points inside the part that lie on each pose's z axis between the
        pads (the contacts' midpoints) [m]."""
        g = self.gripper
        z = T[:, :3, 2]
        local = np.einsum("mji,mj->mi", T[:, :3, :3], interior - T[:, :3, 3])
        gap = local[:, 2] - (g.body_center_z + g.body_half[2])
        # the segment's end, just past the housing's face, must lie inside the housing
        under = (np.abs(local[:, 0]) < g.body_half[0]) & (np.abs(local[:, 1]) < g.body_half[1])
        hit = self.part_scene.occluded(interior, -z, np.maximum(gap, 0.0) + 1e-6)
        return (~hit) & (gap > 0) & under

    def lattice(self, T: F64, openings: F64) -> B:
        """(m,) True where an edge or centre line of a gripper box crosses a surface.

        Two passes: the boxes' centre lines first (most collisions cross them), then every
        edge for the poses still clear."""
        m = len(T)
        centres, halves = gripper_boxes_batch(self.gripper, openings)  # (m, b, 3), (b, 3)
        rel = [box_segments(np.zeros(3), h) for h in halves]  # per box, relative to its centre
        box_of = np.concatenate([np.full(len(r[0]), k) for k, r in enumerate(rel)])
        a = np.concatenate([r[0] for r in rel])
        b = np.concatenate([r[1] for r in rel])
        first = np.concatenate([np.arange(len(r[0])) >= 12 for r in rel])  # the centre lines
        out = np.zeros(m, dtype=bool)
        live = np.arange(m)
        for sel in (first, ~first):
            if live.size == 0:
                break
            hit = self._segments_hit(T[live], centres[live][:, box_of[sel]], a[sel], b[sel])
            out[live[hit]] = True
            live = live[~hit]
        return out

    def _segments_hit(self, T: F64, centres: F64, a: F64, b: F64) -> B:
        """(m,) any of the segments a -> b (s, 3), offset by per-pose centres (m, s, 3) in the
        gripper frame, crosses a surface."""
        m = len(T)
        length = np.linalg.norm(b - a, axis=1)
        d = (b - a) / length[:, None]
        Rt = T[:, :3, :3].transpose(0, 2, 1)
        o = np.matmul(centres + a[None], Rt) + T[:, None, :3, 3]
        dw = np.matmul(d[None], Rt)
        hit = self.all_scene.occluded(o.reshape(-1, 3), dw.reshape(-1, 3), np.tile(length, m))
        return hit.reshape(m, -1).any(axis=1)

    def exact(self, T: F64, openings: F64) -> tuple[B, B]:
        """(fcl surface hits (m,), containment (m,)) for every pose, no shortcuts."""
        fcl = self._fcl
        m = len(T)
        hits = np.zeros(m, dtype=bool)
        contained = np.zeros(m, dtype=bool)
        if m == 0:
            return hits, contained
        objs = []
        owner: dict[int, int] = {}
        local, half = gripper_boxes_batch(self.gripper, openings)
        centres = np.einsum("mij,mbj->mbi", T[:, :3, :3], local) + T[:, None, :3, 3]
        halves = np.broadcast_to(half, centres.shape)
        sizes = [tuple(2.0 * h) for h in half]
        for i in range(m):
            R = T[i, :3, :3]
            for k in range(centres.shape[1]):
                geom = fcl.Box(*sizes[k])
                owner[id(geom)] = i
                objs.append(fcl.CollisionObject(geom, fcl.Transform(R, centres[i, k])))
        boxes = fcl.DynamicAABBTreeCollisionManager()
        boxes.registerObjects(objs)
        boxes.setup()
        request = fcl.CollisionRequest(num_max_contacts=1, enable_contact=True)

        def callback(o1: object, o2: object, _data: object) -> bool:
            result = fcl.CollisionResult()
            if fcl.collide(o1, o2, request, result) and result.contacts:
                c = result.contacts[0]
                i = owner.get(id(c.o1), owner.get(id(c.o2)))
                if i is not None:
                    hits[i] = True
            return False

        boxes.collide(self._mesh_manager(), None, callback)
        # containment: box centres inside a closed mesh, or a mesh's vertex inside a box
        flat = centres.reshape(-1, 3)
        for scene, closed in zip(self.scenes, self.closed, strict=True):
            if closed:
                contained |= scene.inside(flat).reshape(m, -1).any(axis=1)
        R = T[:, :3, :3]
        for p in self._probe:
            d = p[None, None, :] - centres  # (m, 4, 3) in part frame
            loc = np.einsum("mji,mbj->mbi", R, d)  # rotate into the gripper frame
            contained |= (np.abs(loc) < halves).all(axis=2).any(axis=1)
        return hits, contained

    def _mesh_manager(self) -> Any:
        """The broad-phase manager of every mesh's BVH (built once)."""
        if self._manager is None:
            fcl = self._fcl
            objs = []
            for m in self.meshes:
                bvh = fcl.BVHModel()
                bvh.beginModel(len(m.vertices), len(m.faces))
                bvh.addSubModel(np.asarray(m.vertices, float), np.asarray(m.faces, np.int64))
                bvh.endModel()
                objs.append(fcl.CollisionObject(bvh, fcl.Transform()))
            manager = fcl.DynamicAABBTreeCollisionManager()
            manager.registerObjects(objs)
            manager.setup()
            self._manager = (manager, objs)
        return self._manager[0]

    # ------------------------------------------------------------------ all together
    def colliding(
        self,
        T_part_gripper: F64,
        openings: F64 | float,
        *,
        interior_points: F64 | None = None,
        stats: CollisionStats | None = None,
    ) -> B:
        """(m,) True where the gripper at (m, 4, 4) `T_part_gripper` with jaw openings (m,)
        [m] intersects the part or an obstacle.

        interior_points: (m, 3) points inside the part on each pose's axis between the pads
        (enables the palm-ray stage; only valid for a closed part)."""
        T = np.asarray(T_part_gripper, dtype=float).reshape(-1, 4, 4)
        m = len(T)
        w = np.broadcast_to(np.asarray(openings, dtype=float), (m,)).copy()
        st = stats if stats is not None else CollisionStats()
        out = np.zeros(m, dtype=bool)
        live = np.arange(m)
        if interior_points is not None and self.closed[0] and m:
            hit = self.palm_ray(T, np.asarray(interior_points, float).reshape(-1, 3))
            out[hit] = True
            st.palm_ray += int(hit.sum())
            live = np.flatnonzero(~hit)
        if live.size:
            hit = self.lattice(T[live], w[live])
            out[live[hit]] = True
            st.lattice += int(hit.sum())
            live = live[~hit]
        if live.size:
            st.fcl_checked += int(live.size)
            hits, contained = self.exact(T[live], w[live])
            st.fcl += int(hits.sum())
            st.containment += int((contained & ~hits).sum())
            out[live[hits | contained]] = True
        return out
