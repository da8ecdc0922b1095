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


def _skew(w: F64) -> F64:
    """(3,) -> (3, 3) with _skew(w) @ r == cross(w, r)."""
    x, y, z = w
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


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
    displacement: (3,) load point relative to its assembled place, (s, d, s x d) [m].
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

    def push(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        R: F64,
        p: F64,
        force: F64,
        torque: F64,
        qfrc: F64,
    ) -> None:
        """Add the wrench (force, torque about the body origin p) to qfrc (nv,)."""
        if self.static:
            return
        if self.free:
            qfrc[self.dadr : self.dadr + 3] += force
            qfrc[self.dadr + 3 : self.dadr + 6] += R.T @ torque
            return
        mujoco.mj_applyFT(model, data, force, torque, p, self.id, qfrc)


class SnapFitForces:
    """The snap-fit force law between `hook_body` and `catch_body` of a MuJoCo model.

    mates: the mates whose hook is on the hook body's part; their frames are in that part's
        frame, `T_hookbody_hookpart` (4, 4) maps it to the body frame (identity: the same).
    lateral: each mate's resolved mode, "guided" or "free" (see `resolve_lateral_modes`).
    stiffness: penalty stiffness [N/m] of the seat, guide, face and stops (default: a stable
        value for the bodies' masses and the time step); friction_stiffness likewise.
    damping_ratio: of the penalty springs and of the hook springs [-].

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
        k_hook = max(1.0 / k.compliance for k in self.mechs)
        self.stiffness = (
            float(stiffness) if stiffness else min(0.3 * m_eff / (n * dt * dt), 100.0 * k_hook)
        )
        self.friction_stiffness = (
            float(friction_stiffness) if friction_stiffness else self.stiffness
        )
        self._c_stiff = 2.0 * damping_ratio * math.sqrt(self.stiffness * m_eff / n)
        self._c_soft = [
            2.0 * damping_ratio * math.sqrt(m_eff / (n * k.compliance)) for k in self.mechs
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
        self._anchor_catch = (tips - pc) @ Rc  # (n, 3) in the catch body frame
        self._R_catch_mate = np.einsum("ij,njk->nik", Rc.T @ Rh, self._R_body_root)
        n = len(self.mates)
        self._state = [HookState.ENGAGED] * n
        self._friction_anchor = [0.0] * n
        self._force_world = np.zeros((n, 3))
        self._u = np.zeros((n, 3))
        self._deflection = np.zeros(n)
        self._strain = np.zeros(n)
        self._peak = np.zeros(n)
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
        """Evaluate every engaged hook at the current state and apply the forces."""
        m, d = self.model, self.data
        if self._refresh:
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
        Rh, ph = self.hook.pose(m, d)
        Rc, pc = self.catch.pose(m, d)
        vh, wh = self.hook.velocity(m, d, Rh)
        vc, wc = self.catch.velocity(m, d, Rc)
        tips = self._tip_body @ Rh.T + ph  # (n, 3) world
        r_h, r_c = tips - ph, tips - pc
        R_wm = np.matmul(Rc, self._R_catch_mate)  # (n, 3, 3) world <- mate
        vel = (vh - vc) + r_h @ _skew(wh).T - r_c @ _skew(wc).T  # load point, hook rel. catch
        diff = tips - (self._anchor_catch @ Rc.T + pc)
        u_all = np.einsum("nji,nj->ni", R_wm, diff)
        v_all = np.einsum("nji,nj->ni", R_wm, vel)
        self._u = u_all
        U, V, RW, RH, RC = u_all.tolist(), v_all.tolist(), R_wm.tolist(), r_h.tolist(), r_c.tolist()
        n = len(self.mates)
        forces = [[0.0, 0.0, 0.0] for _ in range(n)]
        Fx = Fy = Fz = 0.0
        th = [0.0, 0.0, 0.0]
        tc = [0.0, 0.0, 0.0]
        k, kf, cs = self.stiffness, self.friction_stiffness, self._c_stiff
        for i in range(n):
            if self._state[i] is not HookState.ENGAGED:
                continue
            mech = self.mechs[i]
            us, ud, uw = U[i]
            vs, vd, vw = V[i]
            lf = mate_force_local(
                mech,
                us,
                ud,
                guided=self.guided[i],
                stiffness=k,
                friction_anchor=self._friction_anchor[i],
                friction_stiffness=kf,
                u_w=uw,
                side_play=self.side_play,
            )
            self._deflection[i], self._strain[i] = lf.deflection, lf.strain
            if lf.strain > mech.permissible_strain or lf.released:
                state = (
                    HookState.DAMAGED if lf.strain > mech.permissible_strain else HookState.RELEASED
                )
                self._state[i] = state
                last = float(np.linalg.norm(self._force_world[i]))
                self.events.append(
                    HookEvent(float(d.time), self.mates[i].name, state, last, lf.strain)
                )
                continue
            self._friction_anchor[i] = lf.next_anchor(kf)
            c_soft = self._c_soft[i]
            fs = lf.f_s - c_soft * vs
            fd = lf.f_d - c_soft * vd
            fw = lf.f_w
            if us < 0.0:
                fs -= cs * vs
            if self.guided[i] or ud < 0.0:
                fd -= cs * vd
            if abs(uw) > self.side_play:
                fw -= cs * vw
            if lf.normal > 0.0 and not self.guided[i]:
                n_s, n_d = -mech.sin_return, mech.cos_return
                vn = vs * n_s + vd * n_d
                fs -= cs * vn * n_s
                fd -= cs * vn * n_d
            (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = RW[i]
            fx = r00 * fs + r01 * fd + r02 * fw
            fy = r10 * fs + r11 * fd + r12 * fw
            fz = r20 * fs + r21 * fd + r22 * fw
            forces[i] = [fx, fy, fz]
            self._peak[i] = max(self._peak[i], math.sqrt(fx * fx + fy * fy + fz * fz))
            Fx, Fy, Fz = Fx + fx, Fy + fy, Fz + fz
            for tq, (ax, ay, az) in ((th, RH[i]), (tc, RC[i])):
                tq[0] += ay * fz - az * fy
                tq[1] += az * fx - ax * fz
                tq[2] += ax * fy - ay * fx
        self._force_world = np.array(forces)
        F = np.array([Fx, Fy, Fz])
        d.qfrc_applied[:] -= self._qfrc
        self._qfrc[:] = 0.0
        self.hook.push(m, d, Rh, ph, F, np.array(th), self._qfrc)
        self.catch.push(m, d, Rc, pc, -F, -np.array(tc), self._qfrc)
        d.qfrc_applied[:] += self._qfrc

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
        return np.asarray(self._force_world.sum(axis=0))

    @property
    def force_world_per_hook(self) -> F64:
        """(n, 3) force of the catch on each hook now [N] (zero once released); read-only."""
        return self._force_world

    @property
    def state_values(self) -> list[str]:
        """Each hook's state as its string value, in mate order."""
        return [s.value for s in self._state]

    def readings(self) -> list[HookReading]:
        return [
            HookReading(
                mate=m.name,
                state=self._state[i],
                force_world=self._force_world[i].copy(),
                displacement=self._u[i].copy(),
                deflection=float(self._deflection[i]),
                strain=float(self._strain[i]),
                peak_force=float(self._peak[i]),
            )
            for i, m in enumerate(self.mates)
        ]
