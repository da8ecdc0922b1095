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
from unsnap.affordance.snapfit import SnapFitMechanics
from unsnap.assembly.hook_geometry import WINDOW_SIDE_PLAY
from unsnap.assembly.model import Assembly, SnapFitMate
from unsnap.errors import ConfigError
from unsnap.geometry.se3 import quat_to_matrix, transform_inverse
from unsnap.robots.sim import kernels as kern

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
        # step stale: refresh the kinematics for them (their state is read here, not in the
        # compiled step)
        self._refresh = not all(b.free or b.static for b in (self.hook, self.catch))
        self._qfrc = np.zeros(model.nv)
        self.events: list[HookEvent] = []
        # The compiled step's arrays (layouts in `kernels`): per hook constants (the
        # frames are set by reset) and state, how each body is read, and the step's output.
        self._law = np.zeros((n, kern.LAW_COLS))
        for i, (mech, g, c) in enumerate(zip(self.mechs, self.guided, self._c_soft, strict=True)):
            self._law[i, : kern.LAW_TIP] = kern.law_row(mech, guided=g, c_soft=c)
        self._law[:, kern.LAW_TIP : kern.LAW_TIP + 3] = self._tip_body
        self._hs = np.zeros((n, kern.HOOK_COLS))
        self._bodies = np.array(
            [
                [
                    kern.BODY_FREE if b.free else kern.BODY_STATIC if b.static else kern.BODY_GIVEN,
                    b.id,
                    b.qadr if b.free else -1,
                    b.dadr if b.free else -1,
                ]
                for b in (self.hook, self.catch)
            ],
            dtype=np.int64,
        )
        self._consts = np.array([self.stiffness, self.friction_stiffness, self._c_stiff, side_play])
        self._given = np.zeros((2, 18))
        self._out = np.zeros(kern.OUT_COLS)
        self._views = self._data_views()
        self.reset()
        self._compile()

    def _data_views(self) -> tuple[F64, F64, F64, F64, F64]:
        """MjData's arrays that the step reads and writes: views of memory it keeps for its
        life, so taken once (and again for a copy: see __setstate__)."""
        d = self.data
        return (d.qpos, d.qvel, d.xmat, d.xpos, d.qfrc_applied)

    def __getstate__(self) -> dict[str, object]:
        state = self.__dict__.copy()
        del state["_views"]  # a copy of them would not be the copied MjData's memory
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        self._views = self._data_views()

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
        # per hook: the tip's assembled place in the catch body frame, and the mate frame's
        # axes (s, d, s x d) in the catch body frame, row-major (catch <- mate)
        n = len(self.mates)
        self._law[:, kern.LAW_ANCHOR : kern.LAW_ANCHOR + 3] = anchor
        self._law[:, kern.LAW_R : kern.LAW_R + 9] = R_catch_mate.reshape(n, 9)
        self._state = [HookState.ENGAGED] * n
        self._engaged = n
        self._hs[:] = 0.0  # engaged, no force, no displacement, friction anchors at 0
        self._out[kern.OUT_RC : kern.OUT_RC + 9] = Rc.ravel()
        self.events = []
        self.remove()

    def _compile(self) -> None:
        """Have numba compile (or load from its disk cache) the step now, on copies of this
        object's arrays: not in the first physics step, which would stall a real-time
        loop."""
        qpos, qvel, xmat, xpos, qfrc_applied = self._views
        kern.snapfit_step(
            self._law.copy(), self._hs.copy(), self._bodies.copy(), self._consts.copy(),
            qpos.copy(), qvel.copy(), xmat.copy(), xpos.copy(), self._given.copy(),
            qfrc_applied.copy(), self._qfrc.copy(), self._out.copy(),
        )  # fmt: skip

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

        Compiled (`kernels.snapfit_step`); every hook is evaluated in the catch
        body's frame: with A = Rc^T Rh and b = Rc^T (ph - pc), the tip is at t = A tip + b,
        its displacement in the mate frame is u = Rm^T (t - anchor), its velocity relative
        to the catch is Rc^T (vh - vc) + (Rc^T wh) x (t - b) - (Rc^T wc) x t, and the force
        goes back to the world through Rm and Rc once for the sum (rotations keep cross
        products)."""
        if not self._engaged:
            if self._qfrc.any():
                self.remove()
                self._hs[:, kern.HOOK_F : kern.HOOK_F + 3] = 0.0
            return
        m, d = self.model, self.data
        if self._refresh:
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            for row, b in enumerate((self.hook, self.catch)):
                if not (b.free or b.static):
                    self._given[row] = b.state(m, d)
        qpos, qvel, xmat, xpos, qfrc_applied = self._views
        let_go = kern.snapfit_step(
            self._law, self._hs, self._bodies, self._consts, qpos, qvel, xmat, xpos,
            self._given, qfrc_applied, self._qfrc, self._out,
        )  # fmt: skip
        if let_go < 0:
            body = self.hook if let_go == -1 else self.catch
            body.state(m, d)  # raises, naming the body and the quaternion's norm
            raise ValueError(f"body {body.name!r} has no valid orientation")
        if let_go:
            self._note_events()
        if self._refresh:
            self._push_given()

    def _push_given(self) -> None:
        """After the compiled step: its force on the bodies that are neither free nor static
        (through mj_applyFT), then this object's share back into qfrc_applied."""
        m, d = self.model, self.data
        o = self._out.tolist()
        F = (o[kern.OUT_F], o[kern.OUT_F + 1], o[kern.OUT_F + 2])
        for body, sign, r, p, t in (
            (self.hook, 1.0, kern.OUT_RH, kern.OUT_PH, kern.OUT_TH),
            (self.catch, -1.0, kern.OUT_RC, kern.OUT_PC, kern.OUT_TC),
        ):
            if not (body.free or body.static):
                origin = (o[p], o[p + 1], o[p + 2])
                torque = (o[t], o[t + 1], o[t + 2])
                body.push_floats(m, d, tuple(o[r : r + 9]), origin, F, torque, self._qfrc, sign)
        d.qfrc_applied[:] += self._qfrc

    def _note_events(self) -> None:
        """The hooks whose state the compiled step changed: their HookState and event."""
        t = float(self.data.time)
        for i, (code, last, strain) in enumerate(
            self._hs[:, [kern.HOOK_STATE, kern.HOOK_LAST, kern.HOOK_STRAIN]].tolist()
        ):
            if self._state[i] is not HookState.ENGAGED or code == kern.STATE_ENGAGED:
                continue
            new = HookState.DAMAGED if code == kern.STATE_DAMAGED else HookState.RELEASED
            self._state[i] = new
            self._engaged -= 1
            self.events.append(HookEvent(t, self.mates[i].name, new, last, strain))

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
        for fx, fy, fz in self._f_catch():
            x += fx
            y += fy
            z += fz
        return _mul(tuple(self._out[kern.OUT_RC : kern.OUT_RC + 9].tolist()), x, y, z)

    def _f_catch(self) -> list[list[float]]:
        """Each hook's force, catch body frame [N], as python floats."""
        return self._hs[:, kern.HOOK_F : kern.HOOK_F + 3].tolist()

    @property
    def force_world_per_hook(self) -> F64:
        """(n, 3) force of the catch on each hook now [N] (zero once released)."""
        R = self._out[kern.OUT_RC : kern.OUT_RC + 9].reshape(3, 3)
        return np.asarray(np.array(self._f_catch()) @ R.T)

    @property
    def force_per_hook(self) -> list[float]:
        """Each hook's force magnitude now [N] (0 once released), in mate order."""
        return [math.sqrt(x * x + y * y + z * z) for x, y, z in self._f_catch()]

    @property
    def friction_anchors(self) -> list[float]:
        """Each hook's stick-slip friction anchor along its return face [m], in mate order."""
        return self._hs[:, kern.HOOK_ANCHOR].tolist()

    @property
    def state_values(self) -> list[str]:
        """Each hook's state as its string value, in mate order."""
        return [s.value for s in self._state]

    def readings(self) -> list[HookReading]:
        forces = self.force_world_per_hook
        hs = self._hs
        return [
            HookReading(
                mate=m.name,
                state=self._state[i],
                force_world=forces[i].copy(),
                displacement=hs[i, kern.HOOK_U : kern.HOOK_U + 3].copy(),
                deflection=float(hs[i, kern.HOOK_DEFLECTION]),
                strain=float(hs[i, kern.HOOK_STRAIN]),
                peak_force=float(hs[i, kern.HOOK_PEAK]),
            )
            for i, m in enumerate(self.mates)
        ]
