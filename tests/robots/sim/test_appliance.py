"""The appliance's collision bodies: which boxes of the built-in cover are flexible walls,
and the contact time constant each gets from plate bending (robots/sim/appliance.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unsnap.assembly.builtin import load_builtin
from unsnap.robots.sim.appliance import WALL_PRIORITY, appliance_for
from unsnap.robots.sim.specs import GeomSpec

PP_MODULUS = 1.3e9  # [Pa] the cover's hooks (and so the cover) are PP
COVER_MASS = 1.5  # [kg]


@pytest.fixture(scope="module")
def bodies():
    b, _ = appliance_for(load_builtin())
    return {body.name: body for body in b}


def _walls(body):
    return [g for g in body.geoms if g.priority == WALL_PRIORITY]


def test_only_the_covers_flanges_behind_its_front_face_are_flexible(bodies):
    cover, housing = bodies["front_cover"], bodies["housing"]
    assert not _walls(housing)  # the housing carries no hooks
    walls = _walls(cover)
    assert len(walls) >= 8
    for g in walls:
        pos, half = np.array(g.pos), np.array(g.size)
        thin = int(np.argmin(half))
        # Side flanges (thin along x, at |x| ~ 0.402 m) or the top flange (thin along z, at
        # z ~ 0.552 m); all over the housing (y > 0 in the cover's frame), none across the
        # pull (y is the separation axis).
        assert thin in (0, 2)
        assert (thin == 0 and abs(pos[0]) > 0.4) or (thin == 2 and pos[2] > 0.55)
        assert pos[1] > 0.0
    stiff = [g for g in cover.geoms if g.priority != WALL_PRIORITY]
    assert all(g.solref == GeomSpec.solref for g in stiff)
    # The front plate (thin along y) and the pull lip (in front of the face, y < 0, where the
    # gripper pinches it) stay stiff.
    assert any(np.argmin(g.size) == 1 and abs(g.pos[1]) < 0.003 for g in stiff)
    lip = [g for g in stiff if g.pos[1] < -0.005 and g.pos[2] > 0.55]
    assert lip


def test_a_walls_time_constant_is_that_of_the_cover_on_its_bending_stiffness(bodies):
    # The side flange's free edge strip, 58 mm from the housing's face: a 3 mm PP plate
    # cantilever there is k = E t^3 / (2 d^2) ~ 5 kN/m, tau = sqrt(m / k) ~ 17-18 ms.
    walls = _walls(bodies["front_cover"])
    edge = max((g for g in walls if abs(g.pos[0]) > 0.4), key=lambda g: g.pos[1])
    t, d = 2.0 * min(edge.size), edge.pos[1]
    k = PP_MODULUS * t**3 / (2.0 * d * d)
    assert 4e3 < k < 7e3
    assert edge.solref[0] == pytest.approx(math.sqrt(COVER_MASS / k), rel=1e-6)
    assert edge.solref[1] == 1.0
    # Nearer the face the wall is stiffer, so its time constant is shorter.
    near = min((g for g in walls if abs(g.pos[0]) > 0.4), key=lambda g: g.pos[1])
    assert near.pos[1] < edge.pos[1] and near.solref[0] < edge.solref[0]
