"""Does an assembly fit the cell (issue 20): the checks that run before a session starts,
each naming the part and the reason, and the parts a session on an assembly file uses."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from unsnap.assembly.builtin import load_builtin
from unsnap.assembly.model import Assembly
from unsnap.errors import ConfigError
from unsnap.models.hande import HANDE
from unsnap.teleop.fit import (
    IIWA14_PAYLOAD,
    CellFitError,
    check_fit,
    fixation_part_of,
    for_assembly,
    misfits,
    pull_load,
)
from unsnap.teleop.session import PartAffordance
from unsnap.teleop.session_config import SessionConfig

GRIP = {"gripper_mass": HANDE.total_mass, "stroke": HANDE.stroke, "pad_friction": 1.0}


def _affordance(n: int = 3, peak: float = 40.0) -> PartAffordance:
    return PartAffordance(
        body="x", T_part_gripper=np.tile(np.eye(4), (n, 1, 1)), quality=np.ones(n), peak_force=peak
    )


def _cfg(asm: Assembly, **kw: object) -> SessionConfig:
    return replace(for_assembly(SessionConfig(), asm), **kw)  # type: ignore[arg-type]


def test_the_fixation_part_is_the_one_the_targets_hooks_catch_on() -> None:
    asm = load_builtin()
    assert fixation_part_of(asm) == "housing"
    cfg = for_assembly(SessionConfig(), asm)
    assert (cfg.fixation_part, cfg.target_part) == ("housing", "front_cover")
    # a third, heavier part the cover does not clip onto is not held
    heavy = replace(asm.parts["housing"], name="stand", mass=80.0)
    three = replace(asm, parts={**asm.parts, "stand": heavy})
    assert fixation_part_of(three) == "housing"


def test_the_builtin_unit_fits() -> None:
    asm = load_builtin()
    affs = {p: _affordance(peak=62.0) for p in asm.parts}
    assert misfits(asm, affs, _cfg(asm), **GRIP) == []


def test_each_misfit_names_the_part_and_the_reason() -> None:
    asm = load_builtin()
    cfg = _cfg(asm)
    limit = cfg.monitors.mount_force_limit
    # no grasp on the housing for the fixation arm
    found = misfits(asm, {"housing": _affordance(0), "front_cover": _affordance()}, cfg, **GRIP)
    assert [m.part for m in found] == ["housing"]
    assert "no grasp for the fixation arm within the gripper's 50 mm stroke" in found[0].reason
    # a pull the mount cannot take: the predicted peak plus the cover's weight over the rating
    w = asm.parts["front_cover"].mass * 9.81
    tight = {"housing": _affordance(), "front_cover": _affordance(peak=limit - w + 1.0)}
    (m,) = misfits(asm, tight, cfg, **GRIP)
    assert m.part == "front_cover" and f"rating of {limit:.0f} N" in m.reason
    # just under the rating fits
    ok = {"housing": _affordance(), "front_cover": _affordance(peak=limit - w - 1.0)}
    assert misfits(asm, ok, cfg, **GRIP) == []
    # a grip too weak for the pull: 2 pads x 0.2 x 100 N = 40 N < 62 N + weight
    (m,) = misfits(
        asm, ok | {"front_cover": _affordance(peak=62.0)}, cfg, **{**GRIP, "pad_friction": 0.2}
    )
    assert "the grip holds 40 N" in m.reason and "grip_force" in m.reason
    # no release direction
    (m,) = misfits(asm, ok | {"front_cover": _affordance(peak=math.inf)}, cfg, **GRIP)
    assert "no pull direction releases it" in m.reason
    # a part too heavy for the arm
    big = replace(asm.parts["front_cover"], mass=IIWA14_PAYLOAD)
    heavy = replace(asm, parts={**asm.parts, "front_cover": big})
    found = misfits(heavy, ok, cfg, **GRIP)
    assert any("payload of 14 kg" in f.reason for f in found)


def test_the_mount_load_counts_the_weight_once() -> None:
    # the affordance's peak already holds the weight's component along the pull
    assert pull_load(62.0, 1.5, np.array([0.0, 0.0, 1.0])) == pytest.approx(62.0)
    w = 1.5 * 9.81
    assert pull_load(62.0, 1.5, np.array([0.0, -2.0, 0.0])) == pytest.approx(math.hypot(62.0, w))
    assert pull_load(62.0, 1.5, None) == pytest.approx(62.0 + w)  # no direction: the bound


def test_check_fit_raises_one_error_with_every_reason_and_the_file() -> None:
    asm = load_builtin()
    affs = {"housing": _affordance(0), "front_cover": _affordance(peak=math.inf)}
    with pytest.raises(CellFitError) as e:
        check_fit(asm, affs, _cfg(asm), **GRIP)
    assert isinstance(e.value, ConfigError)
    text = str(e.value)
    assert str(asm.source) in text and "does not fit the cell" in text
    assert "housing: no grasp" in text and "front_cover: no pull direction" in text
    assert len(e.value.misfits) == 2


def test_a_session_on_a_misfit_assembly_is_refused_before_the_cell_is_built() -> None:
    from unsnap.teleop.build import build_session

    asm = load_builtin()
    big = replace(asm.parts["front_cover"], mass=20.0)
    heavy = replace(asm, parts={**asm.parts, "front_cover": big})
    with pytest.raises(CellFitError, match=r"front_cover: 20\.0 kg .* payload of 14 kg"):
        build_session(seed=0, assembly=heavy)
