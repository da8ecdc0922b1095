"""The work cell as a MuJoCo model, built in code with MjSpec.

World frame (DESIGN §3): z up, origin on the table top under the appliance. The appliance's
front (its cover) faces -y, toward the two arms, which stand side by side on the table at
y < 0 facing +y. Everything here is geometry and parameters; stepping is in `sim.py`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from unsnap.errors import ConfigError, check_range
from unsnap.models.hande_spec import add_hande
from unsnap.models.iiwa import (
    IIWA14,
    WORLD_BIT,
    IiwaParams,
    add_iiwa,
    add_servos,
    yaw_quat,
)
from unsnap.robots.cell import ArmMount
from unsnap.robots.sim.hande import add_ft_sensor, add_gripper_actuators
from unsnap.robots.sim.specs import BodySpec, GeomSpec, WeldSpec


def condenser_boxes(
    *, housing_mass: float = 15.0, cover_mass: float = 1.5
) -> tuple[tuple[BodySpec, ...], tuple[WeldSpec, ...]]:
    """The condenser unit as two boxes: a 0.8 x 0.3 x 0.55 m housing and a 20 mm front cover
    on its -y face, welded together (the snap-fit model replaces the weld)."""
    hx, hy, hz = 0.40, 0.15, 0.275
    t = 0.01
    housing = BodySpec(
        name="housing",
        mass=housing_mass,
        pos=(0.0, 0.0, hz),
        geoms=(
            GeomSpec(
                "box", (hx, hy, hz), rgba=(0.85, 0.86, 0.84, 1.0), friction=(0.5, 0.005, 0.0001)
            ),
        ),
    )
    cover = BodySpec(
        name="cover",
        mass=cover_mass,
        pos=(0.0, -hy - t, hz + 0.002),
        geoms=(
            GeomSpec(
                "box",
                (hx, t, hz - 0.002),
                rgba=(0.92, 0.92, 0.9, 0.6),
                friction=(0.5, 0.005, 0.0001),
            ),
        ),
    )
    return (housing, cover), (WeldSpec("cover_weld", "housing", "cover"),)


def _default_bodies() -> tuple[BodySpec, ...]:
    """The built-in condenser unit (assembly/data/condenser_unit.yaml), box-decomposed."""
    from unsnap.robots.sim.appliance import builtin_appliance

    return builtin_appliance()[0]


def _default_welds() -> tuple[WeldSpec, ...]:
    from unsnap.robots.sim.appliance import builtin_appliance

    return builtin_appliance()[1]


@dataclass(frozen=True)
class CellConfig:
    """Everything that defines the simulated cell. Timestep 1 ms = the iiwa's FRI rate."""

    timestep: float = 0.001  # [s]
    arms: tuple[ArmMount, ...] = (
        ArmMount("left", (-0.55, -0.75, 0.0)),
        ArmMount("right", (0.55, -0.75, 0.0)),
    )
    bodies: tuple[BodySpec, ...] = field(default_factory=_default_bodies)
    welds: tuple[WeldSpec, ...] = field(default_factory=_default_welds)
    table_half: tuple[float, float, float] = (1.0, 0.8, 0.02)  # [m] table top at z = 0
    table_center_xy: tuple[float, float] = (0.0, -0.3)
    table_friction: float = 0.5
    ft_noise_std: tuple[float, float] = (0.05, 0.005)  # [N], [N m] white noise on the F/T
    seed: int = 0
    arm_params: IiwaParams = IIWA14

    def __post_init__(self) -> None:
        check_range(self.timestep, field="timestep", low=1e-4, high=0.01, unit="s")
        if len(self.arms) not in (1, 2):
            raise ConfigError(f"expected 1 or 2 arms, got {len(self.arms)}", field="arms")
        names = [a.name for a in self.arms]
        if len(set(names)) != len(names):
            raise ConfigError(f"arm names must be unique, got {names}", field="arms")
        for i, a in enumerate(self.arms):
            if len(a.q_home) != 7:
                raise ConfigError("q_home needs 7 joint angles", field=f"arms[{i}].q_home")
        bnames = {b.name for b in self.bodies}
        for w in self.welds:
            for n in (w.body_a, w.body_b):
                if n not in bnames:
                    raise ConfigError(
                        f"unknown body {n!r}; bodies are {sorted(bnames)}", field=f"welds.{w.name}"
                    )
        for b in self.bodies:
            check_range(
                b.mass,
                field=f"bodies.{b.name}.mass",
                low=0.0,
                low_inclusive=False,
                high=100.0,
                unit="kg",
            )


def _add_geom(body: mujoco.MjsBody, spec: mujoco.MjSpec, name: str, g: GeomSpec) -> None:
    kw: dict = dict(
        name=name,
        pos=list(g.pos),
        quat=list(g.quat),
        rgba=list(g.rgba),
        friction=list(g.friction),
        contype=WORLD_BIT,
        conaffinity=0xFFFF,
        condim=4,
        solref=list(g.solref),
        solimp=list(g.solimp),
        priority=g.priority,
    )
    if g.kind == "box":
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=list(g.size), **kw)
    elif g.kind == "cylinder":
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[*g.size, 0], **kw)
    elif g.kind == "sphere":
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[g.size[0], 0, 0], **kw)
    elif g.kind == "mesh":
        if g.vertices is None or g.faces is None:
            raise ConfigError("a mesh geom needs vertices and faces", field=name)
        mesh = spec.add_mesh(name=f"{name}_mesh")
        mesh.uservert = np.asarray(g.vertices, dtype=float).ravel().tolist()
        mesh.userface = np.asarray(g.faces, dtype=int).ravel().tolist()
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"{name}_mesh", **kw)
    else:
        raise ConfigError(
            f"unknown geom kind {g.kind!r}; use box, cylinder, sphere or mesh", field=name
        )


def build_spec(config: CellConfig) -> mujoco.MjSpec:
    """The cell as an MjSpec (not yet compiled)."""
    spec = mujoco.MjSpec()
    spec.modelname = "unsnap_cell"
    spec.compiler.degree = False
    spec.option.timestep = config.timestep
    # Euler, semi-implicit in the joint damping (MuJoCo's default eulerdamp): every stiff
    # velocity term of this cell is joint damping (the servos' and the fingers' kv are moved
    # into the joints once compiled, `_servo_damping_as_joint_damping`), so Euler integrates
    # them implicitly and exactly as `implicit` does; `implicit` adds only the derivative of
    # the Coriolis and centripetal forces, and costs twice the step (mj_step at the pull's
    # start: about 37 us against 65-73 us). `implicitfast` is not an option: it made a
    # grasped box unstable while the arm lifted it (tests/robots/sim/test_gripper.py), which
    # Euler and implicit both lift and hold alike.
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.option.gravity = [0.0, 0.0, -9.81]
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960

    wb = spec.worldbody
    cx, cy = config.table_center_xy
    tx, ty, tz = config.table_half
    wb.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[cx, cy, -tz],
        size=[tx, ty, tz],
        rgba=[0.45, 0.36, 0.28, 1],
        friction=[config.table_friction, 0.005, 0.0001],
        contype=WORLD_BIT,
        conaffinity=0xFFFF,
    )
    wb.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        pos=[0, 0, -0.8],
        size=[3, 3, 0.1],
        rgba=[0.3, 0.3, 0.32, 1],
        contype=WORLD_BIT,
        conaffinity=0xFFFF,
    )
    wb.add_light(
        name="sun",
        pos=[0, -1.0, 3.0],
        dir=[0, 0.3, -1],
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
    )
    wb.add_camera(name="overview", pos=[0.0, -2.2, 1.5], xyaxes=[1, 0, 0, 0, 0.55, 0.83], fovy=50)

    n = len(config.arms)
    for i, arm in enumerate(config.arms):
        flange = add_iiwa(
            wb,
            prefix=arm.prefix,
            pos=arm.base_pos,
            quat=yaw_quat(arm.base_yaw),
            arm_index=i,
            n_arms=n,
            params=config.arm_params,
        )
        add_hande(flange, prefix=arm.prefix, arm_index=i, n_arms=n)

    for b in config.bodies:
        body = wb.add_body(name=b.name, pos=list(b.pos), quat=list(b.quat))
        if b.free:
            body.add_freejoint(name=f"{b.name}_free")
        for k, g in enumerate(b.geoms):
            _add_geom(body, spec, f"{b.name}_geom{k}", g)
        # Give the body the stated mass by scaling the geoms' inferred density.
        body.explicitinertial = False
    # One body-pair exclusion per two free bodies, disarmed once compiled (`build_model`):
    # robots.sim.contact_gate switches it on while the two cannot touch.
    free = [body.name for body in config.bodies if body.free]
    for i, first in enumerate(free):
        for second in free[i + 1 :]:
            spec.add_exclude(bodyname1=first, bodyname2=second)
    for i, arm in enumerate(config.arms):
        del i
        add_servos(spec, prefix=arm.prefix, params=config.arm_params)
        add_gripper_actuators(spec, prefix=arm.prefix)
        add_ft_sensor(spec, prefix=arm.prefix)
    spec.add_key(name="home", qpos=home_qpos(config, spec.compile()).tolist())  # needs ids
    for w in config.welds:
        e = spec.add_equality(
            name=w.name,
            type=mujoco.mjtEq.mjEQ_WELD,
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            name1=w.body_a,
            name2=w.body_b,
        )
        e.solref = [0.002, 1.0]
    return spec


def build_model(config: CellConfig) -> mujoco.MjModel:
    """Compile the cell; body masses are set to the configured values after compilation.

    qpos0 stays the zero configuration (MuJoCo measures hinge angles from it); the arms'
    home poses are the keyframe "home".
    """
    spec = build_spec(config)
    model = spec.compile()
    for b in config.bodies:
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b.name)
        scale = b.mass / model.body_mass[bid]
        model.body_mass[bid] = b.mass
        model.body_inertia[bid] *= scale
    _servo_damping_as_joint_damping(model, config)
    disarm_exclusions(model)
    return model


def disarm_exclusions(model: mujoco.MjModel) -> None:
    """Every free-body pair back in MuJoCo's collision test: the exclusions `build_spec`
    compiles get signature 0, which no body pair has."""
    free = model.jnt_bodyid[model.jnt_type == mujoco.mjtJoint.mjJNT_FREE]
    for k, sig in enumerate(model.exclude_signature):
        b1, b2 = int(sig) >> 16, int(sig) & 0xFFFF
        if b1 in free and b2 in free:
            model.exclude_signature[k] = 0


def home_qpos(config: CellConfig, model: mujoco.MjModel) -> np.ndarray:
    """qpos with every arm at its home pose, grippers open, bodies where the spec put them."""
    qpos = model.qpos0.copy()
    for arm in config.arms:
        for k, qk in enumerate(arm.q_home):
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{arm.prefix}A{k + 1}")
            qpos[model.jnt_qposadr[jid]] = qk
        for side in ("left", "right"):
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{arm.prefix}finger_{side}")
            qpos[model.jnt_qposadr[jid]] = model.jnt_range[jid, 1]
    return qpos


def _servo_damping_as_joint_damping(model: mujoco.MjModel, config: CellConfig) -> None:
    """Move each servo's damping from the actuator into the joint, critically damped.

    A position actuator's kv term is clamped together with kp by the actuator's force range;
    `implicitfast` integrates that kv as if it were never clamped, and a force-saturated
    servo (a finger squeezing an object, an arm pushing on an obstacle) then went unstable
    in tests. Joint damping is integrated implicitly and exactly. `SimArm` feeds the
    setpoint velocity forward so the damping acts on the tracking error, not on the motion.
    """
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    for a in range(model.nu):
        jid = model.actuator_trnid[a, 0]
        dof = model.jnt_dofadr[jid]
        kp = model.actuator_gainprm[a, 0]
        model.dof_damping[dof] += 2.0 * np.sqrt(kp * M[dof, dof])
        model.actuator_biasprm[a, 2] = 0.0
