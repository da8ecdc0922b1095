"""Skip MuJoCo's collision test between two bodies while they cannot touch: an exact gate.

The appliance's parts sit nested (the cover's walls 0.5 mm outside the housing's), so the
midphase between their 70-odd collision boxes each descends nearly to the leaves every
step: measured with callgrind on the built-in cell, half the instructions of `mj_step`,
although the two touch only when the cover is pulled off. While the cover sits on its
hooks nothing can touch: this gate then switches a compiled body-pair exclusion on, and
off again before any contact is possible. The physics is unchanged, bit for bit.

The bound (exact): let c be the smallest distance between any collision geom of body A and
any of body B at a reference pose (python-fcl, less the geoms' contact margins), rho the
largest distance of B's geometry from B's origin, and (dp, theta) B's displacement relative
to A since the reference (origin translation, rotation angle). Every point of B has moved
at most dp + 2 sin(theta / 2) rho <= dp + theta rho relative to A, and a distance changes by
no more than the motion of its points: while dp + theta rho < c (less a rounding margin)
no contact can exist at the state MuJoCo is about to collide. The gate decides before every
physics step on the state that step collides, so no velocity or look-ahead enters.

The reference is re-measured (the exact distance at the current pose) when the bound has
used up its margin while the bodies are at rest relative to each other (a cover that has
settled on its hooks), at most every `remeasure_period` of simulated time, and twice as
seldom after each measurement that finds them touching; while they move (a pull) the pair
simply stays in MuJoCo's hands.

The model must carry an exclusion for the pair (`cell.build_spec` compiles one for every
two free bodies, disarmed: its signature 0 never matches a body pair, and MuJoCo scans the
sorted list linearly, so a 0 blocks no other entry).
"""

from __future__ import annotations

import math

import fcl
import mujoco
import numpy as np

from unsnap.errors import ConfigError
from unsnap.geometry.se3 import F64

ROUNDING = 1e-6  # [m] kept in hand against rounding in the bound and in fcl's distance
REST_SPEED = 1e-3  # [m/s] points of B slower than this relative to A: the pair is at rest
MAX_BACKOFF = 1.0  # [s] longest wait between measurements that found the bodies touching


def exclusion_signature(b1: int, b2: int) -> int:
    """MuJoCo's signature of a body pair (smaller id first)."""
    lo, hi = sorted((b1, b2))
    return (lo << 16) + hi


def _fcl_geometry(model: mujoco.MjModel, g: int) -> fcl.CollisionGeometry:
    t = model.geom_type[g]
    s = model.geom_size[g]
    if t == mujoco.mjtGeom.mjGEOM_BOX:
        return fcl.Box(2 * s[0], 2 * s[1], 2 * s[2])
    if t == mujoco.mjtGeom.mjGEOM_SPHERE:
        return fcl.Sphere(s[0])
    if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return fcl.Capsule(s[0], 2 * s[1])
    if t == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return fcl.Cylinder(s[0], 2 * s[1])
    raise ConfigError(
        f"contact gate: geom {g} is a {mujoco.mjtGeom(t).name}; boxes, spheres, capsules "
        "and cylinders only"
    )


def _reach(model: mujoco.MjModel, g: int) -> float:
    """Largest distance of geom g's points from its body's origin (body frame) [m]."""
    p = model.geom_pos[g]
    return float(np.linalg.norm(p)) + float(model.geom_rbound[g])


class ContactGate:
    """The exact collision gate between free bodies `body_a` and `body_b` of a cell's model
    (see the module docstring); a `SimCell` step hook. `armed_steps` / `steps` count how
    often the pair was skipped."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        body_a: str,
        body_b: str,
        *,
        remeasure_period: float = 0.05,
    ):
        ids = []
        for name in (body_a, body_b):
            b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
            if b < 0:
                raise ConfigError(f"contact gate: the model has no body named {name!r}")
            j = model.body_jntadr[b]
            if model.body_jntnum[b] != 1 or model.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE:
                raise ConfigError(f"contact gate: body {name!r} is not a free body")
            ids.append(b)
        self.model, self.data = model, data
        sig = exclusion_signature(*ids)
        slots = np.flatnonzero(model.exclude_signature == 0)
        known = np.flatnonzero(model.exclude_signature == sig)
        if len(known):
            raise ConfigError(f"contact gate: {body_a!r}-{body_b!r} is already excluded")
        if not len(slots):
            raise ConfigError(
                "contact gate: the model has no disarmed exclusion slot (build the cell with "
                "robots.sim.cell, which compiles one per pair of free bodies)"
            )
        self._slot, self._signature = int(slots[0]), sig
        geoms = [
            [
                g
                for g in range(model.body_geomadr[b], model.body_geomadr[b] + model.body_geomnum[b])
                if model.geom_contype[g] or model.geom_conaffinity[g]
            ]
            for b in ids
        ]
        if not geoms[0] or not geoms[1]:
            raise ConfigError(f"contact gate: {body_a!r} or {body_b!r} has no collision geoms")
        # B is the body whose points move the least for a turn: the smaller reach
        reach = [max(_reach(model, g) for g in gs) for gs in geoms]
        if reach[0] < reach[1]:
            ids, geoms, reach = ids[::-1], geoms[::-1], reach[::-1]
        self._a, self._b = ids
        self.rho = reach[1]
        self._margin = max(float(model.geom_margin[g]) for g in geoms[0]) + max(
            float(model.geom_margin[g]) for g in geoms[1]
        )
        self._geoms = geoms
        self._objects = self._fcl_objects()
        self._qadr = [int(model.jnt_qposadr[model.body_jntadr[b]]) for b in ids]
        self._dadr = [int(model.jnt_dofadr[model.body_jntadr[b]]) for b in ids]
        self.remeasure_period = float(remeasure_period)
        self.steps = 0
        self.armed_steps = 0
        self.remeasures = 0
        self._armed = False
        self._next_check = -math.inf
        self._backoff = self.remeasure_period
        self._bind()
        self._managers_in_body_frames()
        self._measure()

    def _fcl_objects(self) -> list[list[tuple[int, fcl.CollisionObject]]]:
        return [
            [(g, fcl.CollisionObject(_fcl_geometry(self.model, g), fcl.Transform())) for g in gs]
            for gs in self._geoms
        ]

    # ------------------------------------------------------------ state

    def _pose(self, k: int) -> tuple[F64, F64]:
        q = self.data.qpos[self._qadr[k] : self._qadr[k] + 7]
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, q[3:7] / np.linalg.norm(q[3:7]))
        return R.reshape(3, 3), q[0:3].copy()

    def _relative(self) -> tuple[F64, F64]:
        """(R_ab, p_ab): B's pose in A's frame."""
        Ra, pa = self._pose(0)
        Rb, pb = self._pose(1)
        return Ra.T @ Rb, Ra.T @ (pb - pa)

    def _measure(self) -> None:
        """The exact clearance at the current pose becomes the reference."""
        R_ab, p_ab = self._relative()
        # B's geoms into A's frame (A's own stay where `_managers` put them)
        for (R_g, p_g), (_, o) in zip(self._local[1], self._objects[1], strict=True):
            o.setTransform(fcl.Transform(R_ab @ R_g, R_ab @ p_g + p_ab))
        self._managers[1].update()
        data = fcl.DistanceData(request=fcl.DistanceRequest())
        self._managers[0].distance(self._managers[1], data, fcl.defaultDistanceCallback)
        self.clearance = float(data.result.min_distance) - self._margin
        qa = self.data.qpos[self._qadr[0] + 3 : self._qadr[0] + 7]
        qb = self.data.qpos[self._qadr[1] + 3 : self._qadr[1] + 7]
        q = np.empty(4)
        mujoco.mju_mulQuat(q, np.array([qa[0], -qa[1], -qa[2], -qa[3]]), qb)
        self._q_ref = tuple((q / np.linalg.norm(q)).tolist())
        self._p_ref_list = tuple(p_ab.tolist())
        self.remeasures += 1

    def _managers_in_body_frames(self) -> None:
        """fcl broad-phase managers of A's and B's geoms, each geom placed in its body's
        frame (A's stay there; B's are moved into A's frame at each measurement)."""
        m = self.model
        self._local: list[list[tuple[F64, F64]]] = []
        self._managers = []
        for objs in self._objects:
            local = []
            for g, o in objs:
                R_g = np.empty(9)
                mujoco.mju_quat2Mat(R_g, m.geom_quat[g])
                local.append((R_g.reshape(3, 3), m.geom_pos[g].copy()))
                o.setTransform(fcl.Transform(*local[-1]))
            man = fcl.DynamicAABBTreeCollisionManager()
            man.registerObjects([o for _, o in objs])
            man.setup()
            self._local.append(local)
            self._managers.append(man)

    def motion_bound(self) -> float:
        """[m] how far any point of B can have moved relative to A since the reference:
        |dp| + 2 sin(theta / 2) rho, on python floats (every physics step). With the
        relative rotation q = conj(q_a) q_b, sin(theta / 2) is the norm of the vector part of
        conj(q_ref) q, and |dp| = |(p_b - p_a) - R_a p_ref|."""
        qp = self._qpos
        a, b = self._qadr
        ax, ay, az, aw, a1, a2, a3 = qp[a : a + 7].tolist()
        bx, by, bz, bw, b1, b2, b3 = qp[b : b + 7].tolist()
        na = 1.0 / math.sqrt(aw * aw + a1 * a1 + a2 * a2 + a3 * a3)
        nb = 1.0 / math.sqrt(bw * bw + b1 * b1 + b2 * b2 + b3 * b3)
        aw, a1, a2, a3 = aw * na, a1 * na, a2 * na, a3 * na
        bw, b1, b2, b3 = bw * nb, b1 * nb, b2 * nb, b3 * nb
        # q = conj(q_a) q_b
        qw = aw * bw + a1 * b1 + a2 * b2 + a3 * b3
        q1 = aw * b1 - a1 * bw - a2 * b3 + a3 * b2
        q2 = aw * b2 + a1 * b3 - a2 * bw - a3 * b1
        q3 = aw * b3 - a1 * b2 + a2 * b1 - a3 * bw
        # e = conj(q_ref) q: its vector part
        rw, r1, r2, r3 = self._q_ref
        e1 = rw * q1 - r1 * qw - r2 * q3 + r3 * q2
        e2 = rw * q2 + r1 * q3 - r2 * qw - r3 * q1
        e3 = rw * q3 - r1 * q2 + r2 * q1 - r3 * qw
        half_sin = math.sqrt(e1 * e1 + e2 * e2 + e3 * e3)
        # R_a p_ref = p + 2 w (u x p) + 2 u x (u x p), u = (a1, a2, a3)
        px, py, pz = self._p_ref_list
        cx, cy, cz = a2 * pz - a3 * py, a3 * px - a1 * pz, a1 * py - a2 * px
        dx = px + 2.0 * (aw * cx + a2 * cz - a3 * cy)
        dy = py + 2.0 * (aw * cy + a3 * cx - a1 * cz)
        dz = pz + 2.0 * (aw * cz + a1 * cy - a2 * cx)
        ex, ey, ez = bx - ax - dx, by - ay - dy, bz - az - dz
        return math.sqrt(ex * ex + ey * ey + ez * ez) + 2.0 * half_sin * self.rho

    def _speed_bound(self) -> float:
        """[m/s] the fastest any point of B moves relative to A now."""
        qv = self.data.qvel
        (Ra, pa), (Rb, pb) = self._pose(0), self._pose(1)
        va, wa = (
            qv[self._dadr[0] : self._dadr[0] + 3],
            Ra @ qv[self._dadr[0] + 3 : self._dadr[0] + 6],
        )
        vb, wb = (
            qv[self._dadr[1] : self._dadr[1] + 3],
            Rb @ qv[self._dadr[1] + 3 : self._dadr[1] + 6],
        )
        v = vb - va - np.cross(wa, pb - pa)
        return float(np.linalg.norm(v) + np.linalg.norm(wb - wa) * self.rho)

    # ------------------------------------------------------------ stepping

    @property
    def armed(self) -> bool:
        """The pair is being skipped (it cannot touch at the current state)."""
        return self._armed

    def _bind(self) -> None:
        # views of the model's and data's buffers (attribute access costs microseconds)
        self._signatures = self.model.exclude_signature
        self._qpos = self.data.qpos

    # A copy (a session branched mid-run) cannot copy python-fcl's objects: it leaves them
    # out and builds its own from the copied model; the views are of the copy's buffers.
    _UNCOPIED = ("_objects", "_local", "_managers", "_signatures", "_qpos")

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        for k in self._UNCOPIED:
            state.pop(k, None)
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._objects = self._fcl_objects()
        self._managers_in_body_frames()
        self._bind()

    def _set(self, armed: bool) -> None:
        if armed != self._armed:
            self._signatures[self._slot] = self._signature if armed else 0
            self._armed = armed

    def on_reset(self) -> None:
        """The cell was reset (`SimCell.reset` disarms every exclusion): in step again, and
        measure again at the first rest. (The bound itself needs no new reference: it holds
        for any pose against the measured one.)"""
        self._armed = False
        self._next_check, self._backoff = -math.inf, self.remeasure_period

    def disarm(self) -> None:
        """Hand the pair back to MuJoCo (call before moving the bodies by hand)."""
        self._set(False)

    def update(self) -> None:
        """Decide for the state the next physics step collides."""
        self.steps += 1
        safe = self.clearance > 0.0 and self.motion_bound() < self.clearance - ROUNDING
        t = float(self.data.time)
        if not safe and t >= self._next_check:
            # at rest relative to each other: measure again from here; a measurement that
            # finds them touching waits twice as long for the next (up to MAX_BACKOFF)
            self._next_check = t + self._backoff
            if self._speed_bound() < REST_SPEED:
                self._measure()
                safe = self.clearance > 0.0 and self.motion_bound() < self.clearance - ROUNDING
                self._backoff = (
                    self.remeasure_period if safe else min(2.0 * self._backoff, MAX_BACKOFF)
                )
        self._set(safe)
        self.armed_steps += int(safe)

    def __call__(self, cell: object) -> None:
        self.update()


def gate_contacts(cell: object, pairs: list[tuple[str, str]]) -> list[ContactGate]:
    """A `ContactGate` for each (body, body) pair, stepping with `cell` (a `SimCell`)."""
    gates = []
    for a, b in pairs:
        gate = ContactGate(cell.model, cell.data, a, b)  # type: ignore[attr-defined]
        cell.add_step_hook(gate)  # type: ignore[attr-defined]
        gates.append(gate)
    return gates
