"""Disassembly direction of a part, estimated from its snap-fit mates and the parts' geometry.

1. Each mate's lateral mode (`resolve_lateral_modes`): if moving the hook part a little
   along the mate's deflection axis collides with another part, the part is held sideways
   there (guided: the beam alone deflects, best pulled straight); otherwise the part's own
   motion helps release it (free: best pulled tilted by phi* toward the release direction).
2. Each mate alone: its best direction, angle, peak force and class (`MateDirection`).
3. The part: pulls in candidate directions u, tilted from the mean separation axis toward
   the free mates' release directions, are solved quasi-statically with the same contact law
   the simulation uses (`unsnap.affordance.snapfit.mate_force_local`): the part translates
   (the grasp holds its orientation) under its weight and a force F u, applied at the
   mates' W'-weighted centre (`default_pull_point`), that grows until every mate has
   released; the largest F on the way is the direction's peak force (releases are located
   by bisection; a snap-through past a limit load is followed until hooks clear). The
   direction with the least peak force whose path (release, then withdrawal) does not
   collide with the other parts wins (`PartDirection`).

Horizontal: one arrow along the separation axis. Diagonal (tilt >= 10 deg): two arrows, the
first along the pull until the hooks release, the second from its tip along the separation
axis to withdraw the part, as the paper draws them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import trimesh
from numpy.typing import NDArray

from unsnap.affordance.snapfit import SnapFitMechanics, mate_force_local
from unsnap.assembly.hook_geometry import WINDOW_SIDE_PLAY
from unsnap.assembly.model import Assembly, SnapFitMate
from unsnap.assembly.obstruction import body_meshes
from unsnap.errors import UnsnapError

F64 = NDArray[np.float64]
Resolved = Literal["guided", "free"]
Classification = Literal["horizontal", "diagonal"]

GRAVITY = np.array([0.0, 0.0, -9.81])
"""[m/s^2] in the world frame (z up)."""
DIAGONAL_THRESHOLD = math.radians(10.0)
"""A pull tilted at least this much from the separation axis is drawn as two arrows."""
LATERAL_PROBE_MARGIN = 0.0005
"""The lateral-mode probe moves the hook part by the undercut plus this [m]."""


class DirectionError(UnsnapError):
    """No disassembly direction can be estimated (no mates, or every direction is blocked)."""


@dataclass(frozen=True)
class Arrow:
    """start (3,) and vector (3,) in the world [m]; the vector's length is the travel."""

    start: F64
    vector: F64

    def to_dict(self) -> dict[str, list[float]]:
        return {"start": _l(self.start), "vector": _l(self.vector)}


@dataclass(frozen=True)
class MateDirection:
    """One mate's release, for the part being removed (`part`).

    separation_world, deflection_world: (3,) the mate's axes for that part's motion (signs
    flipped when the part carries the catch). direction_world: (3,) its best pull direction
    alone, at `angle` [rad] from the separation axis toward the deflection axis.
    peak_force: F(angle) [N]; straight_pull_force: W' [N]; deflection_force: P [N].
    """

    mate: str
    kind: str
    part: str
    lateral: Resolved
    separation_world: F64
    deflection_world: F64
    direction_world: F64
    angle: float
    classification: Classification
    deflection_force: float
    straight_pull_force: float
    peak_force: float
    self_locking: bool
    strain_at_release: float
    permissible_strain: float
    destructive: bool
    anchor_world: F64
    arrows: tuple[Arrow, ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "mate": self.mate,
            "kind": self.kind,
            "part": self.part,
            "lateral": self.lateral,
            "separation_world": _l(self.separation_world),
            "deflection_world": _l(self.deflection_world),
            "direction_world": _l(self.direction_world),
            "angle_deg": math.degrees(self.angle),
            "classification": self.classification,
            "deflection_force_N": self.deflection_force,
            "straight_pull_force_N": _f(self.straight_pull_force),
            "peak_force_N": _f(self.peak_force),
            "self_locking": self.self_locking,
            "strain_at_release": self.strain_at_release,
            "permissible_strain": self.permissible_strain,
            "destructive": self.destructive,
            "anchor_world": _l(self.anchor_world),
            "arrows": [a.to_dict() for a in self.arrows],
        }


@dataclass(frozen=True)
class PullResult:
    """A quasi-static pull of a part along `direction` (3,).

    peak_force: the largest pull force on the way [N] (inf: never comes off).
    release_order: (mate, force [N]) in the order the mates released.
    travel: (k, 3) translations of the pull point at the load steps [m].
    mate_peaks: largest force magnitude each mate carried [N].
    pull_point: (3,) where the pull was applied [m].
    """

    direction: F64
    peak_force: float
    release_order: tuple[tuple[str, float], ...]
    travel: F64
    mate_peaks: dict[str, float]
    pull_point: F64

    @property
    def released(self) -> bool:
        return math.isfinite(self.peak_force)


@dataclass(frozen=True)
class PartDirection:
    """The part's estimated disassembly direction.

    direction_world: (3,) unit pull direction; tilt: its angle from the mean separation
    axis [rad]; peak_force: the quasi-static peak pull force along it [N]; pull_point_world:
    (3,) where the pull is applied (`default_pull_point`).
    candidates: (direction (3,), peak force [N], blocked) for every direction evaluated.
    """

    part: str
    direction_world: F64
    separation_world: F64
    tilt: float
    classification: Classification
    peak_force: float
    straight_pull_force: float
    blocked: bool
    pull_point_world: F64
    release_order: tuple[tuple[str, float], ...]
    arrows: tuple[Arrow, ...]
    candidates: tuple[tuple[F64, float, bool], ...] = field(repr=False, default=())

    def to_dict(self) -> dict[str, Any]:
        return {
            "part": self.part,
            "direction_world": _l(self.direction_world),
            "separation_world": _l(self.separation_world),
            "tilt_deg": math.degrees(self.tilt),
            "classification": self.classification,
            "peak_force_N": _f(self.peak_force),
            "straight_pull_force_N": _f(self.straight_pull_force),
            "blocked": self.blocked,
            "pull_point_world": _l(self.pull_point_world),
            "release_order": [{"mate": m, "force_N": f} for m, f in self.release_order],
            "arrows": [a.to_dict() for a in self.arrows],
        }


@dataclass(frozen=True)
class DirectionReport:
    assembly: str
    part: str
    mates: tuple[MateDirection, ...]
    direction: PartDirection

    def to_dict(self) -> dict[str, Any]:
        return {
            "assembly": self.assembly,
            "part": self.part,
            "mates": [m.to_dict() for m in self.mates],
            "direction": self.direction.to_dict(),
        }


def _l(v: F64) -> list[float]:
    return [float(x) for x in v]


def _f(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _unit(v: F64) -> F64:
    return v / np.linalg.norm(v)


# ----------------------------------------------------------------- geometry


def _collision_manager(assembly: Assembly, moving: str) -> trimesh.collision.CollisionManager:
    cm = trimesh.collision.CollisionManager()
    for name, mesh in body_meshes(assembly).items():
        if name != moving:
            cm.add_object(name, mesh)
    return cm


def collides_after(assembly: Assembly, part: str, translations: Sequence[F64] | F64) -> bool:
    """True when translating `part` by any of `translations` ((k, 3) or (3,) [m], world)
    makes its body touch another part's body."""
    cm = _collision_manager(assembly, part)
    mesh = body_meshes(assembly)[part]
    T = np.eye(4)
    for v in np.atleast_2d(np.asarray(translations, dtype=float)):
        T[:3, 3] = v
        if cm.in_collision_single(mesh, T):
            return True
    return False


def resolve_lateral_modes(assembly: Assembly) -> dict[str, Resolved]:
    """Each mate's lateral mode; `auto` mates are probed: the hook part is moved by the
    undercut (+0.5 mm) along the deflection axis, and the mate is `guided` when that
    collides with another part, `free` otherwise."""
    out: dict[str, Resolved] = {}
    for m in assembly.mates:
        if m.lateral != "auto":
            out[m.name] = m.lateral
            continue
        d_world = assembly.T_world_root(m)[:3, 1]
        probe = (m.undercut + LATERAL_PROBE_MARGIN) * d_world
        out[m.name] = "guided" if collides_after(assembly, m.hook_part, probe) else "free"
    return out


# ----------------------------------------------------------------- one mate


def _sign(mate: SnapFitMate, part: str) -> float:
    if part == mate.hook_part:
        return 1.0
    if part == mate.catch_part:
        return -1.0
    raise ValueError(f"part {part!r} is not in mate {mate.name!r}")


def mate_direction(
    assembly: Assembly, mate: SnapFitMate, part: str, lateral: Resolved
) -> MateDirection:
    """The best release of one mate alone, for moving `part`."""
    mech = SnapFitMechanics.from_mate(mate)
    coupling = 1.0 if lateral == "free" else 0.0
    sg = _sign(mate, part)
    T = assembly.T_world_root(mate)
    s, d = sg * T[:3, 0], sg * T[:3, 1]
    phi = mech.best_pull_angle(coupling)
    u = math.cos(phi) * s + math.sin(phi) * d
    cls: Classification = "diagonal" if phi >= DIAGONAL_THRESHOLD else "horizontal"
    anchor = assembly.tip_world(mate)
    withdraw = (mate.length + 0.01) * s
    if cls == "diagonal":
        first = (mate.undercut / max(math.sin(phi), 1e-9)) * u
        arrows: tuple[Arrow, ...] = (Arrow(anchor, first), Arrow(anchor + first, withdraw))
    else:
        arrows = (Arrow(anchor, mate.undercut / math.tan(mate.return_angle) * s + withdraw),)
    return MateDirection(
        mate=mate.name,
        kind=mate.kind,
        part=part,
        lateral=lateral,
        separation_world=s,
        deflection_world=d,
        direction_world=u,
        angle=phi,
        classification=cls,
        deflection_force=mech.deflection_force,
        straight_pull_force=mech.straight_pull_force,
        peak_force=mech.pull_force(phi, coupling),
        self_locking=mech.self_locking,
        strain_at_release=mech.strain_at_release,
        permissible_strain=mech.permissible_strain,
        destructive=mech.damaged_at_release,
        anchor_world=anchor,
        arrows=arrows,
    )


# ----------------------------------------------------------------- quasi-static pull


@dataclass(frozen=True)
class _Term:
    name: str
    mech: SnapFitMechanics
    sign: float  # +1: the moving part carries the hook; -1: the catch
    guided: bool
    anchor: F64
    axes: tuple[tuple[float, float, float], ...]  # world s, d, s x d of the mate, as floats


def _terms(assembly: Assembly, part: str, modes: dict[str, Resolved]) -> list[_Term]:
    out = []
    for m in assembly.mates_of(part):
        R = assembly.T_world_root(m)[:3, :3].copy()
        cols = tuple((float(R[0, j]), float(R[1, j]), float(R[2, j])) for j in range(3))
        out.append(
            _Term(
                m.name,
                SnapFitMechanics.from_mate(m),
                _sign(m, part),
                modes[m.name] == "guided",
                assembly.tip_world(m),
                cols,
            )
        )
    return out


def _penalty_stiffness(terms: Sequence[_Term]) -> float:
    return 1000.0 * max(1.0 / t.mech.compliance for t in terms)


def _forces(
    terms: Sequence[_Term],
    engaged: Sequence[bool],
    v: F64,
    k: float,
    arms: Sequence[tuple[float, float, float]],
) -> tuple[F64, list[float], list[bool]]:
    """Generalized mate force on the moving part at the small motion v, each mate's force
    magnitude, and which mates are past their undercut.

    v: (3,) translation [m], or (6,) translation of the pull point and rotation vector
    [rad] about it; arms: each mate's load point relative to the pull point [m]. Returns
    (3,) force [N], or (6,) force and torque about the pull point [N, N m]."""
    six = len(v) == 6
    tx, ty, tz = float(v[0]), float(v[1]), float(v[2])
    ox, oy, oz = (float(v[3]), float(v[4]), float(v[5])) if six else (0.0, 0.0, 0.0)
    fx = fy = fz = mx = my = mz = 0.0
    mags = []
    past = []
    for t, on, (rx, ry, rz) in zip(terms, engaged, arms, strict=True):
        if not on:
            mags.append(0.0)
            past.append(True)
            continue
        vx = tx + oy * rz - oz * ry
        vy = ty + oz * rx - ox * rz
        vz = tz + ox * ry - oy * rx
        (sx, sy, sz), (dx, dy, dz), (wx, wy, wz) = t.axes
        g = t.sign
        us = g * (sx * vx + sy * vy + sz * vz)
        ud = g * (dx * vx + dy * vy + dz * vz)
        uw = g * (wx * vx + wy * vy + wz * vz)
        lf = mate_force_local(
            t.mech, us, ud, guided=t.guided, stiffness=k, u_w=uw, side_play=WINDOW_SIDE_PLAY
        )
        a, b, c = g * lf.f_s, g * lf.f_d, g * lf.f_w
        ax = a * sx + b * dx + c * wx
        ay = a * sy + b * dy + c * wy
        az = a * sz + b * dz + c * wz
        fx, fy, fz = fx + ax, fy + ay, fz + az
        mx += ry * az - rz * ay
        my += rz * ax - rx * az
        mz += rx * ay - ry * ax
        mags.append(math.hypot(lf.f_s, lf.f_d))
        past.append(lf.released)
    out = np.array([fx, fy, fz, mx, my, mz]) if six else np.array([fx, fy, fz])
    return out, mags, past


def _jacobian(
    terms: Sequence[_Term],
    engaged: Sequence[bool],
    v: F64,
    k: float,
    arms: Sequence[tuple[float, float, float]],
    f0: F64,
) -> F64:
    """(n, n) d(generalized mate force)/dv by forward differences."""
    n = len(v)
    J = np.empty((n, n))
    h = 1e-9
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        J[:, j] = (_forces(terms, engaged, v + e, k, arms)[0] - f0) / h
    return J


def _relax(
    terms: Sequence[_Term],
    engaged: Sequence[bool],
    v0: F64,
    load: F64,
    k: float,
    arms: Sequence[tuple[float, float, float]],
    length: float,
) -> tuple[F64, list[int], bool]:
    """Move the part from v0 under `load` until it is in equilibrium or a mate clears.

    Pseudo-transient continuation: overdamped steps (kappa M - J) dv = r, with kappa
    shrinking as the residual r falls (then these are Newton steps) and each step capped at
    a tenth of the smallest undercut (rotations measured at `length` [m] from the pull
    point), so the path follows the forces: below the limit load it settles; past it the
    part snaps through until some mates clear their undercut.
    Returns (v, mates that cleared, converged); neither cleared nor converged means the part
    runs away along a direction nothing resists."""
    n = len(v0)
    metric = np.ones(n) if n == 3 else np.array([1.0, 1.0, 1.0, length, length, length])
    kappa0 = 0.05 * min(1.0 / t.mech.compliance for t in terms)
    kappa = kappa0
    max_step = 0.1 * min(t.mech.undercut for t in terms)
    v = v0.copy()
    f = _forces(terms, engaged, v, k, arms)[0]
    r = load + f
    nr = float(np.linalg.norm(r / metric))
    tol = 1e-7 * (1.0 + float(np.linalg.norm(load[:3])))
    travelled = 0.0
    M = np.diag(metric**2)
    for _ in range(3000):
        if nr < tol:
            return v, [], True
        J = _jacobian(terms, engaged, v, k, arms, f)
        dv = np.linalg.solve(kappa * M - J, r)
        step = float(np.linalg.norm(dv * metric))
        if step > max_step:
            dv *= max_step / step
            step = max_step
        v = v + dv
        travelled += step
        f, _, past = _forces(terms, engaged, v, k, arms)
        hit = [i for i, (on, p) in enumerate(zip(engaged, past, strict=True)) if on and p]
        if hit:
            return v, hit, False
        r = load + f
        nr_new = float(np.linalg.norm(r / metric))
        kappa = min(max(kappa * nr_new / max(nr, 1e-300), 1e-9 * kappa0), kappa0)
        nr = nr_new
        if travelled > 0.05:
            break
    return v, [], False


def quasi_static_pull(
    assembly: Assembly,
    part: str,
    direction: F64,
    modes: dict[str, Resolved] | None = None,
    *,
    steps: int = 30,
    cap_factor: float = 3.0,
    gravity: F64 | None = GRAVITY,
    rotation: bool = False,
    pull_point: F64 | None = None,
) -> PullResult:
    """Pull `part` along `direction` (3,) with a slowly growing force and report the peak.

    The part moves quasi-statically under F u applied at `pull_point` (3,) [m] (default:
    `default_pull_point`), its weight, and the mates' forces (the same law as the
    simulation, friction sliding outward); a mate past its undercut releases for good.
    By default the part only translates, as when the puller holds its orientation (a
    gripper on a stiff arm). With `rotation` it may also turn (small rotations about the
    pull point); then it can hinge about a line through the mates still engaged, which the
    snap-fit law alone does not stop (the parts' geometry would), and such a pull reports
    inf.
    The load grows in `steps` steps up to `cap_factor` times the sum of the mates' straight-
    pull forces, each release located by bisection; the peak is the force at the last
    release (inf when the part is still held at the cap). The part's weight (mass times
    `gravity` (3,) [m/s^2]; None for none) acts throughout, so the peak is what the puller
    must apply."""
    modes = modes if modes is not None else resolve_lateral_modes(assembly)
    terms = _terms(assembly, part, modes)
    u = _unit(np.asarray(direction, dtype=float))
    p = (
        default_pull_point(assembly, part)
        if pull_point is None
        else np.asarray(pull_point, dtype=float)
    )
    if not terms:
        return PullResult(u, 0.0, (), np.zeros((1, 3)), {}, p)
    k = _penalty_stiffness(terms)
    the_part = assembly.part(part)
    weight = np.zeros(3) if gravity is None else the_part.mass * np.asarray(gravity, dtype=float)
    com = the_part.T_world_part[:3, :3] @ the_part.mesh.center_mass + the_part.T_world_part[:3, 3]
    arms = [(float(a[0]), float(a[1]), float(a[2])) for a in (t.anchor - p for t in terms)]
    length = float(np.sqrt(np.mean([np.dot(a, a) for a in arms]))) or 1.0
    if rotation:
        load0 = np.concatenate([weight, np.cross(com - p, weight)])
        pull = np.concatenate([u, np.zeros(3)])
    else:
        load0, pull = weight, u
    finite = [
        t.mech.straight_pull_force for t in terms if math.isfinite(t.mech.straight_pull_force)
    ]
    scale = sum(finite) + sum(t.mech.deflection_force for t in terms)
    cap = cap_factor * scale
    dF = cap / steps
    engaged = [True] * len(terms)
    v = np.zeros(len(pull))
    F = 0.0
    order: list[tuple[str, float]] = []
    travel = [v[:3].copy()]
    peaks = {t.name: 0.0 for t in terms}

    def settle(F_: float, v_: F64, eng: list[bool]) -> tuple[F64, list[bool], list[float], bool]:
        """Equilibrium at F_, releasing mates (cascades, snap-throughs) until none more
        releases; False when the part runs away without releasing anything."""
        eng = list(eng)
        while True:
            v_, new, ok = _relax(terms, eng, v_, F_ * pull + load0, k, arms, length)
            if not new:
                return v_, eng, _forces(terms, eng, v_, k, arms)[1], ok
            for i in new:
                eng[i] = False
            if not any(eng):
                return v_, eng, [0.0] * len(eng), True

    runaway = False
    while any(engaged) and cap > F:
        F_next = min(F + dF, cap)
        v_try, eng_try, mags, ok = settle(F_next, v, engaged)
        if eng_try != engaged:
            lo, hi = F, F_next
            for _ in range(10):
                mid = 0.5 * (lo + hi)
                _, eng_mid, _, _ = settle(mid, v, engaged)
                if eng_mid != engaged:
                    hi = mid
                else:
                    lo = mid
            v_try, eng_try, mags, ok = settle(hi, v, engaged)
            F_next = hi
            for i, (was, now) in enumerate(zip(engaged, eng_try, strict=True)):
                if was and not now:
                    order.append((terms[i].name, F_next))
        for t, mg in zip(terms, mags, strict=True):
            peaks[t.name] = max(peaks[t.name], mg)
        F, v, engaged = F_next, v_try, eng_try
        travel.append(v[:3].copy())
        if not ok:
            runaway = True  # a load component nothing resists: not a release
            break
    if runaway:
        return PullResult(u, math.inf, tuple(order), np.array(travel), peaks, p)
    peak = F if not any(engaged) else math.inf
    return PullResult(u, peak, tuple(order), np.array(travel), peaks, p)


# ----------------------------------------------------------------- the part


def _tilt_axes(mds: Sequence[MateDirection], s_bar: F64) -> list[F64]:
    """Distinct release directions of the free mates, perpendicular to s_bar."""
    axes: list[F64] = []
    for md in mds:
        if md.lateral != "free":
            continue
        e = md.deflection_world - (md.deflection_world @ s_bar) * s_bar
        n = float(np.linalg.norm(e))
        if n < 1e-6:
            continue
        e = e / n
        if all(float(e @ a) < math.cos(math.radians(15.0)) for a in axes):
            axes.append(e)
    return axes


def _candidates(s_bar: F64, axes: Sequence[F64], step_deg: float) -> list[F64]:
    out = [s_bar]
    tilts = np.arange(step_deg, 90.0 + 1e-9, step_deg)
    if len(axes) == 1:
        e = axes[0]
        out += [math.cos(math.radians(t)) * s_bar + math.sin(math.radians(t)) * e for t in tilts]
    elif len(axes) > 1:
        a = axes[0]
        b = np.cross(s_bar, a)
        for az in np.arange(0.0, 360.0, 15.0):
            e = math.cos(math.radians(az)) * a + math.sin(math.radians(az)) * b
            out += [
                math.cos(math.radians(t)) * s_bar + math.sin(math.radians(t)) * e
                for t in tilts[::2]
            ]
    return [_unit(c) for c in out]


def _withdraw_length(assembly: Assembly, part: str, s_bar: F64) -> float:
    """How far the part travels along s_bar before its extent clears the others' [m]."""
    meshes = body_meshes(assembly)
    mine = meshes[part].vertices @ s_bar
    others = np.concatenate([m.vertices @ s_bar for n, m in meshes.items() if n != part])
    return float(min(max(others.max() - mine.min(), 0.0) + 0.01, 0.5))


def default_pull_point(assembly: Assembly, part: str) -> F64:
    """(3,) where to pull `part` [m]: its mates' load points weighted by their straight-pull
    forces (deflection forces for self-locking ones), so the pull does not favour a side."""
    pts, w = [], []
    for m in assembly.mates_of(part):
        mech = SnapFitMechanics.from_mate(m)
        pts.append(assembly.tip_world(m))
        w.append(
            mech.straight_pull_force
            if math.isfinite(mech.straight_pull_force)
            else mech.deflection_force
        )
    if not pts:
        return np.asarray(assembly.part(part).mesh_world().center_mass)
    wa = np.asarray(w)
    return np.asarray((wa[:, None] * np.asarray(pts)).sum(0) / wa.sum())


def _refine(
    assembly: Assembly,
    part: str,
    modes: dict[str, Resolved],
    gravity: F64 | None,
    s_bar: F64,
    e: F64,
    t0: float,
    span: float,
) -> tuple[F64, PullResult]:
    """Golden-section search of the tilt angle in [t0 - span, t0 + span] [deg] toward e."""
    g = 0.5 * (math.sqrt(5.0) - 1.0)

    def at(t: float) -> tuple[F64, PullResult]:
        r = math.radians(t)
        u = _unit(math.cos(r) * s_bar + math.sin(r) * e)
        return u, quasi_static_pull(assembly, part, u, modes, gravity=gravity)

    lo, hi = max(0.0, t0 - span), min(90.0, t0 + span)
    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    ra, rb = at(a), at(b)
    for _ in range(6):
        if ra[1].peak_force < rb[1].peak_force:
            hi, b, rb = b, a, ra
            a = hi - g * (hi - lo)
            ra = at(a)
        else:
            lo, a, ra = a, b, rb
            b = lo + g * (hi - lo)
            rb = at(b)
    return ra if ra[1].peak_force < rb[1].peak_force else rb


def estimate_directions(
    assembly: Assembly,
    part: str | None = None,
    *,
    step_deg: float = 5.0,
    modes: dict[str, Resolved] | None = None,
    gravity: F64 | None = GRAVITY,
) -> DirectionReport:
    """Per-mate releases and the part's disassembly direction (module docstring).

    gravity: (3,) [m/s^2]; the part's weight is part of the load (None: weightless).
    part: the part to take off (default: the assembly's target).
    step_deg: tilt step of the candidate search before refinement [deg]."""
    part = part or assembly.target
    assembly.part(part)
    mates = assembly.mates_of(part)
    if not mates:
        raise DirectionError(
            f"part {part!r} has no mates: nothing holds it, no direction to estimate"
        )
    modes = modes if modes is not None else resolve_lateral_modes(assembly)
    mds = tuple(mate_direction(assembly, m, part, modes[m.name]) for m in mates)
    s_bar = _unit(np.sum([md.separation_world for md in mds], axis=0))
    axes = _tilt_axes(mds, s_bar)
    evaluated: list[tuple[F64, PullResult]] = [
        (c, quasi_static_pull(assembly, part, c, modes, gravity=gravity))
        for c in _candidates(s_bar, axes, step_deg)
    ]
    if len(axes) == 1:
        best_c, _ = min(evaluated, key=lambda cr: cr[1].peak_force)
        t_best = math.degrees(math.acos(min(1.0, float(best_c @ s_bar))))
        evaluated.append(_refine(assembly, part, modes, gravity, s_bar, axes[0], t_best, step_deg))
    withdraw = _withdraw_length(assembly, part, s_bar)
    straight = next(r for c, r in evaluated if float(c @ s_bar) > 1 - 1e-12)
    cands: list[tuple[F64, float, bool]] = []
    chosen: tuple[F64, PullResult, tuple[Arrow, ...]] | None = None
    for c, r in sorted(evaluated, key=lambda cr: cr[1].peak_force):
        if not r.released:
            cands.append((c, r.peak_force, False))
            continue
        arrows = _arrows(assembly, part, c, s_bar, r, withdraw)
        path = _path_points(arrows)
        blocked = chosen is None and collides_after(assembly, part, path)
        cands.append((c, r.peak_force, blocked))
        if chosen is None and not blocked:
            chosen = (c, r, arrows)
    if chosen is None:
        raise DirectionError(
            f"every candidate direction for {part!r} is blocked or never releases it"
        )
    c, r, arrows = chosen
    tilt = math.acos(min(1.0, max(-1.0, float(c @ s_bar))))
    direction = PartDirection(
        part=part,
        direction_world=c,
        separation_world=s_bar,
        tilt=tilt,
        classification="diagonal" if tilt >= DIAGONAL_THRESHOLD else "horizontal",
        peak_force=r.peak_force,
        straight_pull_force=straight.peak_force,
        blocked=False,
        pull_point_world=r.pull_point,
        release_order=r.release_order,
        arrows=arrows,
        candidates=tuple(cands),
    )
    return DirectionReport(assembly=assembly.name, part=part, mates=mds, direction=direction)


def _arrows(
    assembly: Assembly, part: str, u: F64, s_bar: F64, r: PullResult, withdraw: float
) -> tuple[Arrow, ...]:
    start = r.pull_point
    release = r.travel[-1]
    tilt = math.acos(min(1.0, float(u @ s_bar)))
    if tilt >= DIAGONAL_THRESHOLD:
        first = max(float(release @ u), 1e-4) * u
        return Arrow(start, first), Arrow(start + first, withdraw * s_bar)
    return (Arrow(start, max(float(release @ s_bar), 0.0) * s_bar + withdraw * s_bar),)


def _path_points(arrows: Sequence[Arrow], spacing: float = 0.005) -> F64:
    """Translations of the part along the arrows (relative to the first arrow's start)."""
    pts = [np.zeros(3)]
    origin = arrows[0].start
    for a in arrows:
        n = max(1, math.ceil(float(np.linalg.norm(a.vector)) / spacing))
        for i in range(1, n + 1):
            pts.append(a.start - origin + a.vector * (i / n))
    return np.array(pts)
