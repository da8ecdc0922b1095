"""Snap-fits in the MuJoCo simulation: the hook force law between a hook body and a catch body.

Mechanism (documented choice): before every physics step (`apply()`, or the object itself
as a `SimCell` step hook) each engaged hook is evaluated with the same quasi-static contact
law the affordance uses (`unsnap.affordance.snapfit.mate_force_local`): the displacement of
the hook's load point from its assembled place on the catch body, in the mate's frame
(s, d, s x d) fixed to the catch body, gives the force of the seat, the guide or lateral
hook spring, the return face and the window's side stops. Friction on the return face is
elasto-plastic (stick-slip: a stiff spring to an anchor that slides when the Coulomb bound
is reached), so it is rate-independent and stable with explicit forces. Damping acts on the
relative velocity of the load point. The force acts at the load point on the hook body and
its opposite on the catch body, as generalized forces added to `data.qfrc_applied` (this
object removes its own previous contribution each step and leaves everyone else's, and
`xfrc_applied`, alone).

States: engaged -> released when the tip clears the undercut, or -> damaged when the root
strain passes the material's permissible strain (the hook is broken: a destructive
disassembly). Released and damaged hooks exert no force. Hook states, forces, strains and
events are ground truth for metrics.

Poses of free bodies come from qpos/qvel (exact at hook time: MuJoCo's xpos is one step
stale before mj_step); for other moving bodies the kinematics is refreshed first.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum

import mujoco
import numpy as np
from numpy.typing import NDArray

from unsnap.affordance.directions import Resolved, resolve_lateral_modes
from unsnap.affordance.snapfit import SnapFitMechanics, mate_force_local
from unsnap.assembly.hook_geometry import WINDOW_SIDE_PLAY
from unsnap.assembly.model import Assembly, SnapFitMate
from unsnap.errors import ConfigError
from unsnap.geometry.se3 import quat_to_matrix, transform_inverse

F64 = NDArray[np.float64]


def _mul(R: tuple[float, ...], x: float, y: float, z: float) -> tuple[float, float, float]:
    """R v for R a row-major 3x3 as 9 python floats."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R
    return (
        r00 * x + r01 * y + r02 * z,
        r10 * x + r11 * y + r12 * z,
        r20 * x + r21 * y + r22 * z,
    )


def _mul_t(R: tuple[float, ...], x: float, y: float, z: float) -> tuple[float, float, float]:
    """R^T v for R a row-major 3x3 as 9 python floats."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R
    return (
        r00 * x + r10 * y + r20 * z,
        r01 * x + r11 * y + r21 * z,
        r02 * x + r12 * y + r22 * z,
    )


class HookState(StrEnum):
    ENGAGED = "engaged"
    RELEASED = "released"
    DAMAGED = "damaged"


@dataclass(frozen=True)
class HookEvent:
    """A hook changed state at `time` [s]; force: its force magnitude just before [N]."""

    time: float
    mate: str
    state: HookState
    force: float
    strain: float


@dataclass(frozen=True)
class HookReading:
    """Ground truth of one hook now.

    force_world: (3,) force of the catch on the hook body at the load point [N].
    displacement: (3,) load point relative to its assembled place, (s, d, s x d) [m] (once
        every hook has let go, as of the last step one was engaged).
    deflection: elastic tip deflection [m]; strain: root strain [-];
    peak_force: largest force magnitude while engaged [N].
    """

    mate: str
    state: HookState
    force_world: F64
    displacement: F64
    deflection: float
    strain: float
    peak_force: float


class _Body:
    """Pose and velocity of one MuJoCo body at hook time, and how to push it."""

    def __init__(self, model: mujoco.MjModel, name: str):
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if bid < 0:
            raise ConfigError(f"the MuJoCo model has no body named {name!r}")
        self.id = bid
        self.name = name
        jnt0 = model.body_jntadr[bid]
        self.free = (
            model.body_jntnum[bid] == 1
            and model.jnt_type[jnt0] == mujoco.mjtJoint.mjJNT_FREE
            and model.body_parentid[bid] == 0
        )
        if self.free:
            self.qadr = int(model.jnt_qposadr[jnt0])
            self.dadr = int(model.jnt_dofadr[jnt0])
        # a body that neither has dofs nor moves with one (welded to the world)
        self.static = model.body_weldid[bid] == 0
        self._res = np.zeros(6)

    def pose(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple[F64, F64]:
        """(R_world_body (3, 3), p_world_body (3,))."""
        if self.free:
            q = data.qpos[self.qadr : self.qadr + 7]
            return quat_to_matrix(q[3:7]), np.array(q[0:3])
        return data.xmat[self.id].reshape(3, 3).copy(), data.xpos[self.id].copy()

    def velocity(self, model: mujoco.MjModel, data: mujoco.MjData, R: F64) -> tuple[F64, F64]:
        """(linear velocity of the body origin, angular velocity), world frame."""
        if self.static:
            return np.zeros(3), np.zeros(3)
        if self.free:
            v = data.qvel[self.dadr : self.dadr + 6]
            return np.array(v[0:3]), R @ v[3:6]
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, self.id, self._res, 0)
        return self._res[3:].copy(), self._res[:3].copy()

    def state(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple[float, ...]:
        """R_world_body row-major (9), the origin (3), its linear velocity (3) and the
        angular velocity (3), world frame, as 18 python floats."""
        if self.free:
            x, y, z, qw, qx, qy, qz = data.qpos[self.qadr : self.qadr + 7].tolist()
            vx, vy, vz, lx, ly, lz = data.qvel[self.dadr : self.dadr + 6].tolist()
            n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
            if not math.isfinite(n) or n < 1e-12:
                raise ValueError(
                    f"body {self.name!r} has no valid orientation (quaternion norm {n})"
                )
            qw, qx, qy, qz = qw / n, qx / n, qy / n, qz / n
            r00, r01, r02 = (
                1 - 2 * (qy * qy + qz * qz),
                2 * (qx * qy - qw * qz),
                2 * (qx * qz + qw * qy),
            )
            r10, r11, r12 = (
                2 * (qx * qy + qw * qz),
                1 - 2 * (qx * qx + qz * qz),
                2 * (qy * qz - qw * qx),
            )
            r20, r21, r22 = (
                2 * (qx * qz - qw * qy),
                2 * (qy * qz + qw * qx),
                1 - 2 * (qx * qx + qy * qy),
            )
            return (
                r00, r01, r02, r10, r11, r12, r20, r21, r22, x, y, z, vx, vy, vz,
                r00 * lx + r01 * ly + r02 * lz,
                r10 * lx + r11 * ly + r12 * lz,
                r20 * lx + r21 * ly + r22 * lz,
            )  # fmt: skip
        R, p = self.pose(model, data)
        v, w = self.velocity(model, data, R)
        return (*R.ravel().tolist(), *p.tolist(), *v.tolist(), *w.tolist())

    def push_floats(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        R: tuple[float, ...],
        p: tuple[float, float, float],
        force: tuple[float, float, float],
        torque: tuple[float, float, float],
        qfrc: F64,
        sign: float,
    ) -> None:
        """`push` of sign * (force, torque about the origin p), world frame, given as floats;
        R: R_world_body row-major."""
        if self.static:
            return
        fx, fy, fz = force
        tx, ty, tz = torque
        if self.free:
            a = self.dadr
            lx, ly, lz = _mul_t(R, tx, ty, tz)
            qfrc[a : a + 6] += (sign * fx, sign * fy, sign * fz, sign * lx, sign * ly, sign * lz)
            return
        F = sign * np.array(force)
        mujoco.mj_applyFT(model, data, F, sign * np.array(torque), np.array(p), self.id, qfrc)


class SnapFitForces:
    """The snap-fit force law between `hook_body` and `catch_body` of a MuJoCo model.

    mates: the mates whose hook is on the hook body's part; their frames are in that part's
        frame, `T_hookbody_hookpart` (4, 4) maps it to the body frame (identity: the same).
    lateral: each mate's resolved mode, "guided" or "free" (see `resolve_lateral_modes`).
    stiffness: penalty stiffness [N/m] of the seat, guide, face and stops (default: a stable
        value for the bodies' masses and the time step); friction_stiffness likewise.
    damping_ratio: of the penalty springs (seat, guide, return face, side stops) [-]: a
        numerical choice that keeps the stiff explicit springs from ringing.
    hook_damping_ratio: of each hook's own spring (its beam bending) [-]; None: the hook
        material's, loss factor / 2 (`assembly.materials`). The beam damps with its
        material, not with the part's mass: a larger value adds a rate-dependent force to
        every pull, which the quasi-static release force does not have.

    The current relative pose of the two bodies is taken as the assembled one (all hooks
    engaged); `reset()` takes it again.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        *,
        hook_body: str,
        catch_body: str,
        mates: Sequence[SnapFitMate],
        lateral: Mapping[str, Resolved],
        T_hookbody_hookpart: F64 | None = None,
        stiffness: float | None = None,
        friction_stiffness: float | None = None,
        damping_ratio: float = 0.3,
        hook_damping_ratio: float | None = None,
        side_play: float = WINDOW_SIDE_PLAY,
    ):
        if not mates:
            raise ConfigError("SnapFitForces needs at least one mate")
        hook_parts = {m.hook_part for m in mates}
        if len(hook_parts) != 1:
            raise ConfigError(
                f"all mates must have their hook on one part, got {sorted(hook_parts)}"
            )
        for m in mates:
            if lateral.get(m.name) not in ("guided", "free"):
                raise ConfigError(
                    f"lateral mode of mate {m.name!r} must be 'guided' or 'free', got {lateral.get(m.name)!r}"
                )
        self.model, self.data = model, data
        self.hook = _Body(model, hook_body)
        self.catch = _Body(model, catch_body)
        if self.hook.id == self.catch.id:
            raise ConfigError("hook_body and catch_body must be different bodies")
        self.mates = tuple(mates)
        self.mechs = tuple(SnapFitMechanics.from_mate(m) for m in mates)
        self.guided = tuple(lateral[m.name] == "guided" for m in mates)
        T = (
            np.eye(4)
            if T_hookbody_hookpart is None
            else np.asarray(T_hookbody_hookpart, dtype=float)
        )
        self._tip_body = np.array([T[:3, :3] @ m.tip_position + T[:3, 3] for m in mates])  # (n, 3)
        self._R_body_root = np.array(
            [T[:3, :3] @ m.T_part_root[:3, :3] for m in mates]
        )  # (n, 3, 3)
        n = len(mates)
        dt = float(model.opt.timestep)
        masses = [
            float(model.body_subtreemass[b.id]) for b in (self.hook, self.catch) if not b.static
        ]
        m_eff = min(masses) if masses else 1.0
        if m_eff <= 0.0:
            raise ConfigError(
                f"bodies {hook_body!r} and {catch_body!r}: a moving body has no mass, so the "
                "snap-fit's penalty stiffness cannot be sized for it"
            )
        k_hook = max(1.0 / k.compliance for k in self.mechs)
        self.stiffness = (
            float(stiffness) if stiffness else min(0.3 * m_eff / (n * dt * dt), 100.0 * k_hook)
        )
        self.friction_stiffness = (
            float(friction_stiffness) if friction_stiffness else self.stiffness
        )
        self._c_stiff = 2.0 * damping_ratio * math.sqrt(self.stiffness * m_eff / n)
        self._c_soft = [
            2.0
            * (0.5 * k.loss_factor if hook_damping_ratio is None else hook_damping_ratio)
            * math.sqrt(m_eff / (n * k.compliance))
            for k in self.mechs
        ]
        self.side_play = float(side_play)
        # bodies that are neither free nor static read data.xpos, which mj_step leaves one
        # step stale: refresh the kinematics for them
        self._refresh = not all(b.free or b.static for b in (self.hook, self.catch))
        self._qfrc = np.zeros(model.nv)
        self.events: list[HookEvent] = []
        self.reset()

    # ------------------------------------------------------------ construction helpers

    @classmethod
    def from_assembly(
        cls,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        assembly: Assembly,
        *,
        hook_body: str,
        catch_body: str,
        hook_part: str | None = None,
        catch_part: str | None = None,
        lateral: Mapping[str, Resolved] | None = None,
        **kwargs: float,
    ) -> SnapFitForces:
        """The snap-fits between two parts of `assembly`, on two bodies of a model whose
        current pose is the assembled one (the hook part's frame is placed on the hook body
        from the assembly's pose of the part and the body's pose now).

        hook_part: the part carrying the hooks (default: the assembly's target);
        catch_part: the part carrying the catches (default: the other part of those mates);
        lateral: modes per mate (default: `resolve_lateral_modes(assembly)`)."""
        hook_part = hook_part or assembly.target
        mates = [
            m
            for m in assembly.mates
            if m.hook_part == hook_part and (catch_part in (None, m.catch_part))
        ]
        if not mates:
            raise ConfigError(
                f"assembly {assembly.name!r} has no mates with hooks on {hook_part!r}"
            )
        catch_parts = {m.catch_part for m in mates}
        if len(catch_parts) != 1:
            raise ConfigError(
                f"the hooks on {hook_part!r} catch on several parts {sorted(catch_parts)}: name catch_part"
            )
        modes = dict(lateral) if lateral is not None else resolve_lateral_modes(assembly)
        body = _Body(model, hook_body)
        R, p = body.pose(model, data)
        T_world_body = np.eye(4)
        T_world_body[:3, :3], T_world_body[:3, 3] = R, p
        T_body_part = transform_inverse(T_world_body) @ assembly.part(hook_part).T_world_part
        return cls(
            model,
            data,
            hook_body=hook_body,
            catch_body=catch_body,
            mates=mates,
            lateral=modes,
            T_hookbody_hookpart=T_body_part,
            **kwargs,
        )

    def reset(self) -> None:
        """Take the bodies' current relative pose as assembled: every hook engaged."""
        m, d = self.model, self.data
        Rh, ph = self.hook.pose(m, d)
        Rc, pc = self.catch.pose(m, d)
        tips = self._tip_body @ Rh.T + ph
        anchor = (tips - pc) @ Rc  # (n, 3) in the catch body frame
        R_catch_mate = np.einsum("ij,njk->nik", Rc.T @ Rh, self._R_body_root)
        # per hook, as python floats (indexing them is far cheaper than numpy's): the tip in
        # the hook body frame, its assembled place in the catch body frame, and the mate
        # frame's axes (s, d, s x d) in the catch body frame, row-major (catch <- mate)
        self._hooks = [
            (tuple(t), tuple(a), tuple(R.ravel().tolist()))
            for t, a, R in zip(self._tip_body.tolist(), anchor.tolist(), R_catch_mate, strict=True)
        ]
        n = len(self.mates)
        self._state = [HookState.ENGAGED] * n
        self._engaged = n
        self._friction_anchor = [0.0] * n
        self._f_catch = [(0.0, 0.0, 0.0)] * n  # each hook's force, catch body frame [N]
        self._R_world_catch = tuple(Rc.ravel().tolist())
        self._u = [(0.0, 0.0, 0.0)] * n
        self._deflection = [0.0] * n
        self._strain = [0.0] * n
        self._peak = [0.0] * n
        self.events = []
        self.remove()

    # ------------------------------------------------------------ stepping

    def __call__(self, cell: object) -> None:
        """Step-hook form (`SimCell.add_step_hook(snapfits)`)."""
        self.apply()

    def remove(self) -> None:
        """Take this object's forces out of data.qfrc_applied."""
        self.data.qfrc_applied[:] -= self._qfrc
        self._qfrc[:] = 0.0

    def apply(self) -> None:
        """Evaluate every engaged hook at the current state and apply the forces.

        Every hook is evaluated in the catch body's frame, on python floats: with A = Rc^T Rh
        and b = Rc^T (ph - pc), the tip is at t = A tip + b, its displacement in the mate
        frame is u = Rm^T (t - anchor), its velocity relative to the catch is
        Rc^T (vh - vc) + (Rc^T wh) x (t - b) - (Rc^T wc) x t, and the force goes back to
        the world through Rm and Rc once for the sum (rotations keep cross products)."""
        if not self._engaged:
            if self._qfrc.any():
                self.remove()
                self._f_catch = [(0.0, 0.0, 0.0)] * len(self.mates)
            return
        m, d = self.model, self.data
        if self._refresh:
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
        h00, h01, h02, h10, h11, h12, h20, h21, h22, phx, phy, phz, vhx, vhy, vhz, whx, why, whz = (
            self.hook.state(m, d)
        )
        c00, c01, c02, c10, c11, c12, c20, c21, c22, pcx, pcy, pcz, vcx, vcy, vcz, wcx, wcy, wcz = (
            self.catch.state(m, d)
        )
        # A = Rc^T Rh (catch <- hook body)
        a00 = c00 * h00 + c10 * h10 + c20 * h20
        a01 = c00 * h01 + c10 * h11 + c20 * h21
        a02 = c00 * h02 + c10 * h12 + c20 * h22
        a10 = c01 * h00 + c11 * h10 + c21 * h20
        a11 = c01 * h01 + c11 * h11 + c21 * h21
        a12 = c01 * h02 + c11 * h12 + c21 * h22
        a20 = c02 * h00 + c12 * h10 + c22 * h20
        a21 = c02 * h01 + c12 * h11 + c22 * h21
        a22 = c02 * h02 + c12 * h12 + c22 * h22
        Rc = (c00, c01, c02, c10, c11, c12, c20, c21, c22)
        bx, by, bz = _mul_t(Rc, phx - pcx, phy - pcy, phz - pcz)
        vx0, vy0, vz0 = _mul_t(Rc, vhx - vcx, vhy - vcy, vhz - vcz)
        ohx, ohy, ohz = _mul_t(Rc, whx, why, whz)
        ocx, ocy, ocz = _mul_t(Rc, wcx, wcy, wcz)

        k, kf, cs, play = self.stiffness, self.friction_stiffness, self._c_stiff, self.side_play
        state, anchors, f_catch, us_, peak = (
            self._state,
            self._friction_anchor,
            self._f_catch,
            self._u,
            self._peak,
        )
        Fx = Fy = Fz = 0.0  # the sum, and the torques about the hook and catch origins
        thx = thy = thz = tcx = tcy = tcz = 0.0
        for i, ((tbx, tby, tbz), (ax, ay, az), R) in enumerate(self._hooks):
            tx = a00 * tbx + a01 * tby + a02 * tbz + bx
            ty = a10 * tbx + a11 * tby + a12 * tbz + by
            tz = a20 * tbx + a21 * tby + a22 * tbz + bz
            m00, m01, m02, m10, m11, m12, m20, m21, m22 = R
            ex, ey, ez = tx - ax, ty - ay, tz - az
            us = m00 * ex + m10 * ey + m20 * ez
            ud = m01 * ex + m11 * ey + m21 * ez
            uw = m02 * ex + m12 * ey + m22 * ez
            us_[i] = (us, ud, uw)
            if state[i] is not HookState.ENGAGED:
                continue
            rx, ry, rz = tx - bx, ty - by, tz - bz
            ex = vx0 + (ohy * rz - ohz * ry) - (ocy * tz - ocz * ty)
            ey = vy0 + (ohz * rx - ohx * rz) - (ocz * tx - ocx * tz)
            ez = vz0 + (ohx * ry - ohy * rx) - (ocx * ty - ocy * tx)
            vs = m00 * ex + m10 * ey + m20 * ez
            vd = m01 * ex + m11 * ey + m21 * ez
            vw = m02 * ex + m12 * ey + m22 * ez
            mech, guided = self.mechs[i], self.guided[i]
            lf = mate_force_local(
                mech,
                us,
                ud,
                guided=guided,
                stiffness=k,
                friction_anchor=anchors[i],
                friction_stiffness=kf,
                u_w=uw,
                side_play=play,
            )
            self._deflection[i], self._strain[i] = lf.deflection, lf.strain
            if lf.strain > mech.permissible_strain or lf.released:
                new = (
                    HookState.DAMAGED if lf.strain > mech.permissible_strain else HookState.RELEASED
                )
                state[i] = new
                self._engaged -= 1
                fx, fy, fz = f_catch[i]
                last = math.sqrt(fx * fx + fy * fy + fz * fz)
                self.events.append(
                    HookEvent(float(d.time), self.mates[i].name, new, last, lf.strain)
                )
                f_catch[i] = (0.0, 0.0, 0.0)
                continue
            anchors[i] = lf.next_anchor(kf)
            c_soft = self._c_soft[i]
            fs = lf.f_s - c_soft * vs
            fd = lf.f_d - c_soft * vd
            fw = lf.f_w
            if us < 0.0:
                fs -= cs * vs
            if guided or ud < 0.0:
                fd -= cs * vd
            if abs(uw) > play:
                fw -= cs * vw
            if lf.normal > 0.0 and not guided:
                n_s, n_d = -mech.sin_return, mech.cos_return
                vn = vs * n_s + vd * n_d
                fs -= cs * vn * n_s
                fd -= cs * vn * n_d
            fx = m00 * fs + m01 * fd + m02 * fw
            fy = m10 * fs + m11 * fd + m12 * fw
            fz = m20 * fs + m21 * fd + m22 * fw
            f_catch[i] = (fx, fy, fz)
            f = math.sqrt(fx * fx + fy * fy + fz * fz)
            if f > peak[i]:
                peak[i] = f
            Fx, Fy, Fz = Fx + fx, Fy + fy, Fz + fz
            thx += ry * fz - rz * fy
            thy += rz * fx - rx * fz
            thz += rx * fy - ry * fx
            tcx += ty * fz - tz * fy
            tcy += tz * fx - tx * fz
            tcz += tx * fy - ty * fx
        self._R_world_catch = Rc
        # to the world: F, the hook's torque (about its origin) and the catch's
        Fw, Th, Tc = _mul(Rc, Fx, Fy, Fz), _mul(Rc, thx, thy, thz), _mul(Rc, tcx, tcy, tcz)
        qfrc = self._qfrc
        d.qfrc_applied[:] -= qfrc
        qfrc[:] = 0.0
        self.hook.push_floats(
            m, d, (h00, h01, h02, h10, h11, h12, h20, h21, h22), (phx, phy, phz), Fw, Th, qfrc, 1.0
        )
        self.catch.push_floats(m, d, Rc, (pcx, pcy, pcz), Fw, Tc, qfrc, -1.0)
        d.qfrc_applied[:] += qfrc

    # ------------------------------------------------------------ ground truth

    @property
    def states(self) -> dict[str, HookState]:
        return {m.name: s for m, s in zip(self.mates, self._state, strict=True)}

    @property
    def all_released(self) -> bool:
        """Every hook let go (released or broken): the part is free."""
        return all(s is not HookState.ENGAGED for s in self._state)

    @property
    def any_damaged(self) -> bool:
        return any(s is HookState.DAMAGED for s in self._state)

    @property
    def total_force_world(self) -> F64:
        """(3,) sum of the hooks' forces on the hook body [N]."""
        return np.array(self.total_force_world_floats)

    @property
    def total_force_world_floats(self) -> tuple[float, float, float]:
        """`total_force_world` as three python floats: the sum in the catch frame, rotated
        once (what the monitors read every control tick)."""
        x = y = z = 0.0
        for fx, fy, fz in self._f_catch:
            x += fx
            y += fy
            z += fz
        return _mul(self._R_world_catch, x, y, z)

    @property
    def force_world_per_hook(self) -> F64:
        """(n, 3) force of the catch on each hook now [N] (zero once released)."""
        R = np.array(self._R_world_catch).reshape(3, 3)
        return np.asarray(np.array(self._f_catch) @ R.T)

    @property
    def force_per_hook(self) -> list[float]:
        """Each hook's force magnitude now [N] (0 once released), in mate order."""
        return [math.sqrt(x * x + y * y + z * z) for x, y, z in self._f_catch]

    @property
    def state_values(self) -> list[str]:
        """Each hook's state as its string value, in mate order."""
        return [s.value for s in self._state]

    def readings(self) -> list[HookReading]:
        forces = self.force_world_per_hook
        return [
            HookReading(
                mate=m.name,
                state=self._state[i],
                force_world=forces[i].copy(),
                displacement=np.array(self._u[i]),
                deflection=float(self._deflection[i]),
                strain=float(self._strain[i]),
                peak_force=float(self._peak[i]),
            )
            for i, m in enumerate(self.mates)
        ]
