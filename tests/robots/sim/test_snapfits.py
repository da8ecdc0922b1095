"""Snap-fits in MuJoCo: scripted, force-controlled pulls (xfrc_applied ramps, no robot)
against the closed forms and the direction estimate; hook states as ground truth."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from unsnap.affordance.directions import (
    Resolved,
    estimate_directions,
    mate_direction,
    resolve_lateral_modes,
)
from unsnap.affordance.snapfit import SnapFitMechanics
from unsnap.assembly import Assembly, SnapFitMate, load_builtin
from unsnap.errors import ConfigError
from unsnap.geometry.se3 import make_transform, matrix_to_quat
from unsnap.robots.sim.snapfits import HookState, SnapFitForces

DEG = math.pi / 180

TWO_BODIES = """
<mujoco>
  <option timestep="0.001" gravity="0 0 0" integrator="implicitfast"/>
  <worldbody>
    <body name="catch" pos="0 0 0.05"><geom type="box" size="0.1 0.1 0.05" contype="0" conaffinity="0"/></body>
    <body name="hook" pos="0 0 0.2">
      <freejoint/>
      <inertial pos="0 0 0" mass="0.5" diaginertia="0.002 0.002 0.002"/>
      <geom type="box" size="0.05 0.05 0.005" contype="0" conaffinity="0" mass="0"/>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def builtin() -> Assembly:
    return load_builtin()


@pytest.fixture(scope="module")
def modes(builtin: Assembly) -> dict[str, Resolved]:
    return resolve_lateral_modes(builtin)


def _one_hook(
    mate: SnapFitMate, lateral: Resolved
) -> tuple[mujoco.MjModel, mujoco.MjData, SnapFitForces]:
    """The hook body carries `mate` with its load point at the body's centre of mass (so a
    pull there turns nothing); the catch body is fixed."""
    m = mujoco.MjModel.from_xml_string(TWO_BODIES)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    T = make_transform(p=-mate.tip_position)  # hook part frame -> body frame
    sf = SnapFitForces(
        m,
        d,
        hook_body="hook",
        catch_body="catch",
        mates=[mate],
        lateral={mate.name: lateral},
        T_hookbody_hookpart=T,
    )
    return m, d, sf


def _ramp(
    m: mujoco.MjModel,
    d: mujoco.MjData,
    sf: SnapFitForces,
    body: str,
    direction: np.ndarray,
    *,
    rate: float,
    f_max: float = math.inf,
    hold: float = 0.0,
    point_local: np.ndarray | None = None,
    t_max: float = 30.0,
) -> float | None:
    """Pull `body` along `direction` with a force growing at `rate` [N/s] up to `f_max` and
    held there for `hold` [s]; returns the applied force when the last hook let go (None
    if they held). The force acts at `point_local` (body frame; default: the COM)."""
    bid = m.body(body).id
    u = direction / np.linalg.norm(direction)
    t0 = d.time
    t_end = t0 + (f_max / rate + hold if math.isfinite(f_max) else t_max)
    while d.time < t_end:
        F = min(rate * (d.time - t0), f_max)
        d.xfrc_applied[bid, :3] = F * u
        if point_local is not None:
            p = d.xpos[bid] + d.xmat[bid].reshape(3, 3) @ point_local
            d.xfrc_applied[bid, 3:] = np.cross(p - d.xipos[bid], F * u)
        sf.apply()
        mujoco.mj_step(m, d)
        if sf.all_released:
            return F
    return None


def _tilted(mate_dir, phi: float) -> np.ndarray:
    return math.cos(phi) * mate_dir.separation_world + math.sin(phi) * mate_dir.deflection_world


# ----------------------------------------------------------------- one hook


@pytest.mark.parametrize("name", ["side_tab_right_lower", "top_hook_centre"])
def test_straight_pull_on_one_hook_peaks_at_w_prime(builtin: Assembly, modes, name: str) -> None:
    mate = builtin.mate(name)
    mech = SnapFitMechanics.from_mate(mate)
    m, d, sf = _one_hook(mate, modes[name])
    s = builtin.T_world_root(mate)[:3, 0]
    F = _ramp(m, d, sf, "hook", s, rate=2.0 * mech.straight_pull_force)
    assert F is not None
    assert pytest.approx(mech.straight_pull_force, rel=0.10) == F
    assert sf.states[name] is HookState.RELEASED
    (ev,) = sf.events
    assert ev.state is HookState.RELEASED and ev.force == pytest.approx(F, rel=0.1)


@pytest.mark.parametrize("name", ["side_tab_right_lower", "top_hook_centre"])
def test_sampled_directions_are_cheapest_near_the_estimate(
    builtin: Assembly, modes, name: str
) -> None:
    mate = builtin.mate(name)
    md = mate_direction(builtin, mate, builtin.target, modes[name])
    coupling = 1.0 if modes[name] == "free" else 0.0
    mech = SnapFitMechanics.from_mate(mate)
    phis = np.arange(-40.0, 91.0, 10.0) * DEG  # 14 directions, straight to square
    peaks = []
    for phi in phis:
        expected = mech.pull_force(float(phi), coupling)
        if not math.isfinite(expected) or expected > 4 * mech.straight_pull_force:
            peaks.append(math.inf)
            continue
        m, d, sf = _one_hook(mate, modes[name])
        F = _ramp(m, d, sf, "hook", _tilted(md, float(phi)), rate=2.0 * expected)
        assert F is not None, f"{name} did not come off at {math.degrees(phi):.0f} deg"
        assert pytest.approx(expected, rel=0.10) == F, math.degrees(phi)
        peaks.append(F)
    assert sum(math.isfinite(p) for p in peaks) >= 8
    best = phis[int(np.argmin(peaks))]
    assert abs(best - md.angle) <= 10 * DEG, (math.degrees(best), math.degrees(md.angle))


def test_a_hook_pulled_beyond_its_permissible_strain_is_damaged(builtin: Assembly) -> None:
    # a short, stiff ABS hook: 12 % root strain at full deflection, 2.5 % allowed
    from dataclasses import replace

    from unsnap.assembly import MATERIALS

    mate = replace(
        builtin.mate("side_tab_right_lower"), length=0.005, thickness=0.002, undercut=0.001
    )
    mate = replace(
        mate, material=MATERIALS["ABS"], root=replace(mate.root, k_t=math.inf, k_r=math.inf)
    )
    mech = SnapFitMechanics.from_mate(mate)
    assert mech.damaged_at_release
    m, d, sf = _one_hook(mate, "guided")
    s = builtin.T_world_root(mate)[:3, 0]
    F = _ramp(m, d, sf, "hook", s, rate=2.0 * mech.straight_pull_force)
    assert F is not None and sf.any_damaged
    (ev,) = sf.events
    assert ev.state is HookState.DAMAGED
    assert ev.strain == pytest.approx(mech.permissible_strain, rel=0.05)
    assert mech.straight_pull_force > F  # it broke before it would have released
    # broken: no force any more, the part moves off
    z0 = d.qpos[:3].copy()
    for _ in range(200):
        sf.apply()
        mujoco.mj_step(m, d)
    assert np.allclose(sf.total_force_world, 0.0)
    assert np.linalg.norm(d.qpos[:3] - z0) > 0.005


def test_a_self_locking_hook_holds_a_pull_but_not_a_deflection(builtin: Assembly) -> None:
    from dataclasses import replace

    mate = replace(builtin.mate("top_hook_centre"), return_angle=75 * DEG)
    mech = SnapFitMechanics.from_mate(mate)
    assert mech.self_locking
    m, d, sf = _one_hook(mate, "free")
    T = builtin.T_world_root(mate)
    assert (
        _ramp(m, d, sf, "hook", T[:3, 0], rate=40.0, f_max=3 * mech.deflection_force, hold=0.5)
        is None
    )
    assert sf.states[mate.name] is HookState.ENGAGED
    m, d, sf = _one_hook(mate, "free")
    F = _ramp(m, d, sf, "hook", T[:3, 1], rate=2 * mech.deflection_force)
    assert pytest.approx(mech.deflection_force, rel=0.10) == F


# ----------------------------------------------------------------- mechanism


def test_free_body_forces_equal_mj_applyft(builtin: Assembly, modes) -> None:
    mate = builtin.mate("top_hook_centre")
    m, d, sf = _one_hook(mate, "free")
    d.qpos[3:7] = matrix_to_quat(make_transform()[:3, :3])
    d.qpos[:3] += [0.0, -0.001, 0.0015]  # on the return face, lifted
    d.qvel[:] = [0.01, -0.02, 0.03, 0.1, -0.2, 0.3]
    mujoco.mj_forward(m, d)
    sf.apply()
    ours = sf._qfrc.copy()
    ref = np.zeros(m.nv)
    bid = m.body("hook").id
    tip = d.xpos[bid]  # the load point is the body origin here
    mujoco.mj_applyFT(m, d, sf.total_force_world, np.zeros(3), tip, bid, ref)
    np.testing.assert_allclose(ours, ref, atol=1e-9)
    assert np.linalg.norm(ours) > 1.0


def test_other_applied_forces_are_left_alone(builtin: Assembly) -> None:
    m, d, sf = _one_hook(builtin.mate("top_hook_centre"), "free")
    d.qpos[:3] += [0.0, -0.0005, 0.0005]
    mine = np.zeros(m.nv)
    d.qfrc_applied[:] = 7.0  # someone else's
    for _ in range(3):
        sf.apply()
        mine = sf._qfrc.copy()
    np.testing.assert_allclose(d.qfrc_applied, 7.0 + mine)
    sf.remove()
    np.testing.assert_allclose(d.qfrc_applied, 7.0)


def test_bad_construction_is_refused(builtin: Assembly) -> None:
    m = mujoco.MjModel.from_xml_string(TWO_BODIES)
    d = mujoco.MjData(m)
    mate = builtin.mate("top_hook_centre")
    with pytest.raises(ConfigError, match="no body named 'lid'"):
        SnapFitForces(
            m, d, hook_body="lid", catch_body="catch", mates=[mate], lateral={mate.name: "free"}
        )
    with pytest.raises(ConfigError, match="'guided' or 'free'"):
        SnapFitForces(m, d, hook_body="hook", catch_body="catch", mates=[mate], lateral={})
    with pytest.raises(ConfigError, match="at least one mate"):
        SnapFitForces(m, d, hook_body="hook", catch_body="catch", mates=[], lateral={})


# ----------------------------------------------------------------- the whole cover


def _assembly_model(asm: Assembly, *, cover_joint: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The built-in parts in MuJoCo: the housing fixed (held by the other arm), the cover
    on a free joint or on three slide joints (a pull that holds its orientation, as a
    gripper on a stiff arm does: the estimate's assumption). Gravity on, no contacts (the
    snap-fit law is the only link)."""
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for name, part in asm.parts.items():
        T = part.T_world_part
        b = spec.worldbody.add_body(
            name=name, pos=T[:3, 3].tolist(), quat=matrix_to_quat(T[:3, :3]).tolist()
        )
        if name == asm.target:
            if cover_joint == "free":
                b.add_freejoint()
            else:
                for axis in ([1, 0, 0], [0, 1, 0], [0, 0, 1]):
                    b.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis)
        I = part.mesh.moment_inertia * (part.mass / part.mesh.volume)
        w, V = np.linalg.eigh(I)
        if np.linalg.det(V) < 0:
            V[:, 0] *= -1
        b.mass, b.ipos, b.inertia = part.mass, part.mesh.center_mass.tolist(), w.tolist()
        b.iquat = matrix_to_quat(V).tolist()
        b.explicitinertial = True
        mesh = spec.add_mesh(name=f"{name}_mesh")
        mesh.uservert = part.mesh.vertices.ravel().tolist()
        mesh.userface = part.mesh.faces.ravel().tolist()
        b.add_geom(
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=f"{name}_mesh",
            contype=0,
            conaffinity=0,
            mass=0,
        )
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return m, d


@pytest.fixture(scope="module")
def estimate(builtin: Assembly):
    return estimate_directions(builtin)


def _cover_pull(
    builtin, modes, estimate, direction, *, cover_joint="slide", **kw
) -> tuple[float | None, SnapFitForces]:
    m, d = _assembly_model(builtin, cover_joint=cover_joint)
    sf = SnapFitForces.from_assembly(
        m, d, builtin, hook_body="front_cover", catch_body="housing", lateral=modes
    )
    bid = m.body("front_cover").id
    p_local = d.xmat[bid].reshape(3, 3).T @ (estimate.direction.pull_point_world - d.xpos[bid])
    return _ramp(m, d, sf, "front_cover", direction, point_local=p_local, **kw), sf


def test_the_cover_rests_on_its_hooks(builtin: Assembly, modes) -> None:
    m, d = _assembly_model(builtin, cover_joint="free")
    sf = SnapFitForces.from_assembly(
        m, d, builtin, hook_body="front_cover", catch_body="housing", lateral=modes
    )
    p0 = d.qpos[:3].copy()
    for _ in range(1000):
        sf.apply()
        mujoco.mj_step(m, d)
    assert all(s is HookState.ENGAGED for s in sf.states.values())
    assert np.linalg.norm(d.qpos[:3] - p0) < 2e-4  # sags under its weight by less than 0.2 mm
    assert sf.total_force_world[2] == pytest.approx(
        builtin.part("front_cover").mass * 9.81, rel=0.02
    )
    # the float sum the monitors read is the sum of the per-hook forces in the world
    np.testing.assert_allclose(
        sf.total_force_world_floats, sf.force_world_per_hook.sum(axis=0), atol=1e-12
    )


def test_the_cover_comes_off_at_the_predicted_force_and_not_at_half(
    builtin, modes, estimate
) -> None:
    d = estimate.direction
    F_pred = d.peak_force
    # a slow ramp along the estimate peaks where the estimate says
    F, _ = _cover_pull(builtin, modes, estimate, d.direction_world, rate=0.5 * F_pred)
    assert pytest.approx(F_pred, rel=0.10) == F
    # force-controlled to the predicted force and held: it comes off
    F, sf = _cover_pull(
        builtin, modes, estimate, d.direction_world, rate=F_pred, f_max=F_pred, hold=2.0
    )
    assert F is not None and sf.all_released and not sf.any_damaged
    # half of it, held: every hook still engaged
    F, sf = _cover_pull(
        builtin, modes, estimate, d.direction_world, rate=F_pred, f_max=0.5 * F_pred, hold=2.0
    )
    assert F is None and all(s is HookState.ENGAGED for s in sf.states.values())


def _driven_pull(builtin, modes, estimate, speed: float, **law) -> float:
    """Pull the free cover off as an arm does: the estimate's pull point on a stiff spring
    (2e4 N/m, critically damped) whose anchor moves at `speed` [m/s] along the estimate,
    the orientation held by a torsion spring. Returns the release force the monitors
    read: the largest pull of the hooks and the weight against the direction [N]."""
    m, d = _assembly_model(builtin, cover_joint="free")
    sf = SnapFitForces.from_assembly(
        m, d, builtin, hook_body="front_cover", catch_body="housing", lateral=modes, **law
    )
    bid = m.body("front_cover").id
    u = estimate.direction.direction_world
    start = estimate.direction.pull_point_world.copy()
    p_local = d.xmat[bid].reshape(3, 3).T @ (start - d.xpos[bid])
    mass = builtin.part("front_cover").mass
    k, c = 2e4, 2.0 * math.sqrt(2e4 * mass)
    R0 = d.xmat[bid].reshape(3, 3).copy()
    weight = mass * m.opt.gravity
    peak = 0.0
    while not sf.all_released and d.time < 0.05 / speed:
        p = d.xpos[bid] + d.xmat[bid].reshape(3, 3) @ p_local
        F = k * (start + speed * d.time * u - p) + c * (speed * u - d.qvel[:3])
        R = d.xmat[bid].reshape(3, 3)
        w = R0 @ R.T  # the turn back to the start, as a small rotation vector
        back = 0.5 * np.array([w[2, 1] - w[1, 2], w[0, 2] - w[2, 0], w[1, 0] - w[0, 1]])
        d.xfrc_applied[bid, :3] = F
        d.xfrc_applied[bid, 3:] = np.cross(p - d.xipos[bid], F) + 50.0 * back
        sf.apply()
        mujoco.mj_step(m, d)
        peak = max(peak, float(-(u @ (np.asarray(sf.total_force_world_floats) + weight))))
    assert sf.all_released and not sf.any_damaged
    return peak


def test_a_driven_pull_releases_at_the_predicted_force_at_any_pull_speed(
    builtin, modes, estimate
) -> None:
    """The hook's spring damps with its material (loss factor / 2, ABS: 0.0075), so the
    release force an arm measures is the quasi-static one at a slow and at a brisk pull
    (measured: -6 % at 5 mm/s, +2 % at 40 mm/s). Damped like the penalty springs (ratio 1
    against the cover's mass) the brisk pull needs 17 % more: a dashpot no polymer beam
    has."""
    law = {"stiffness": 20000.0, "damping_ratio": 1.0}
    F_pred = estimate.direction.peak_force
    slow = _driven_pull(builtin, modes, estimate, 0.005, **law)
    brisk = _driven_pull(builtin, modes, estimate, 0.04, **law)
    assert slow == pytest.approx(F_pred, rel=0.10)
    assert brisk == pytest.approx(F_pred, rel=0.10)
    dashpot = _driven_pull(builtin, modes, estimate, 0.04, hook_damping_ratio=1.0, **law)
    assert dashpot > 1.12 * F_pred


def test_the_free_cover_comes_off_along_the_estimate(builtin, modes, estimate) -> None:
    # no orientation held: the cover may also turn; it still comes off at the predicted force
    d = estimate.direction
    F, sf = _cover_pull(
        builtin,
        modes,
        estimate,
        d.direction_world,
        cover_joint="free",
        rate=d.peak_force,
        f_max=d.peak_force,
        hold=2.0,
    )
    assert F is not None and sf.all_released
    F, sf = _cover_pull(
        builtin,
        modes,
        estimate,
        d.direction_world,
        cover_joint="free",
        rate=d.peak_force,
        f_max=0.5 * d.peak_force,
        hold=1.0,
    )
    assert F is None


@pytest.mark.slow
def test_the_whole_cover_is_cheapest_to_pull_near_the_estimate(builtin, modes, estimate) -> None:
    d = estimate.direction
    tilts = np.arange(0.0, 71.0, 10.0) * DEG  # 8 directions
    up = np.array([0.0, 0.0, 1.0])
    peaks = []
    for t in tilts:
        u = math.cos(float(t)) * d.separation_world + math.sin(float(t)) * up
        F, _ = _cover_pull(builtin, modes, estimate, u, rate=0.5 * d.peak_force)
        assert F is not None
        peaks.append(F)
    best = tilts[int(np.argmin(peaks))]
    assert abs(best - d.tilt) <= 10 * DEG, ([round(p, 1) for p in peaks], math.degrees(d.tilt))
    assert min(peaks) == pytest.approx(d.peak_force, rel=0.10)


# ----------------------------------------------------------------- in the work cell


def _pull_in_the_cell(
    builtin: Assembly, modes, estimate, frac: float
) -> tuple[SnapFitForces, float]:
    """The built-in assembly in the simulated cell, the weld that stands in for the hooks
    switched off and the snap-fits on; 0.3 s at rest, then a 1 s ramp along the estimate to
    `frac` of the predicted force, held. Returns the snap-fits and the ramp's start [s]."""
    from unsnap.robots.sim.appliance import appliance_welds
    from unsnap.robots.sim.sim import SimCell

    est = estimate.direction
    cell = SimCell()
    for w in appliance_welds(builtin):
        cell.set_weld_active(w.name, False)
    sf = SnapFitForces.from_assembly(
        cell.model, cell.data, builtin, hook_body="front_cover", catch_body="housing", lateral=modes
    )
    cell.add_step_hook(sf)
    p0 = cell.body_pose("front_cover")[0] - cell.body_pose("housing")[0]
    cell.run_for(0.3)
    assert all(s is HookState.ENGAGED for s in sf.states.values())
    sag = cell.body_pose("front_cover")[0] - cell.body_pose("housing")[0] - p0
    assert np.linalg.norm(sag) < 3e-4

    m, d = cell.model, cell.data
    bid = m.body("front_cover").id
    p_local = d.xmat[bid].reshape(3, 3).T @ (est.pull_point_world - d.xpos[bid])
    u, F_top, t0 = est.direction_world, frac * est.peak_force, cell.t

    def pull(c: SimCell) -> None:
        F = min(est.peak_force * (c.t - t0), F_top)
        p = d.xpos[bid] + d.xmat[bid].reshape(3, 3) @ p_local
        d.xfrc_applied[bid, :3] = F * u
        d.xfrc_applied[bid, 3:] = np.cross(p - d.xipos[bid], F * u)

    cell.add_step_hook(pull)
    for _ in range(20):
        cell.run_for(0.1)
        if sf.all_released:
            break
    return sf, t0


def test_in_the_work_cell_the_cover_holds_then_comes_off(builtin, modes, estimate) -> None:
    """The snap-fits hold the cover in the cell on their own, and a scripted pull along the
    estimate takes it off at the predicted force, not at half of it."""
    assert not _pull_in_the_cell(builtin, modes, estimate, 0.5)[0].all_released
    sf, t0 = _pull_in_the_cell(builtin, modes, estimate, 1.0)
    assert sf.all_released and not sf.any_damaged
    F_pred = estimate.direction.peak_force
    t_release = max(e.time for e in sf.events)
    assert (t_release - t0) * F_pred == pytest.approx(F_pred, rel=0.10)
