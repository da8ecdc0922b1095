"""The session on an assembly that is not the built-in condenser unit (issue 20): a
generated cover-on-housing assembly, read from its file, taken apart by the proposed
method through release, with the release force measured in the simulation next to the
affordance's prediction."""

from __future__ import annotations

import math

import pytest

from unsnap.assembly.loader import load_assembly
from unsnap.experiments.generate import write_generated
from unsnap.experiments.methods import PROPOSED
from unsnap.teleop.build import build_session
from unsnap.teleop.phases import Phase

GENERATED_SEED = 1  # 8 hooks, the side tabs release first (the file's header says)


@pytest.mark.slow
def test_the_proposed_method_takes_a_generated_cover_off(tmp_path) -> None:
    path = tmp_path / "generated.yaml"
    write_generated(GENERATED_SEED, path)
    asm = load_assembly(path)
    assert asm.name != "condenser_unit"
    session = build_session(PROPOSED.session_config(timeout=30.0), seed=0, assembly=asm)
    # the parts come from the file: its target off the part its hooks catch on
    assert session.config.target_part == asm.target
    assert session.config.fixation_part == {m.catch_part for m in asm.mates}.pop()
    r = session.run()
    assert r.success, (r.summary(), r.notes)
    assert r.phase_log.time_of(Phase.RELEASED) is not None
    limit = session.config.monitors.mount_force_limit
    assert max(r.peak_mount_force.values()) < limit
    # every hook let go without damage, and the pull took about what the affordance said:
    # the hooks' pull-back plus the cover's weight along the arrow (quasi-static model vs
    # the dynamic pull of a compliant grasp: a loose band, the experiment reports the ratio)
    states = session.hook_truth().states
    assert set(states.values()) == {"released"}, states
    predicted = session.affordances[asm.target].peak_force
    assert math.isfinite(predicted) and predicted > 5.0
    assert 0.7 * predicted < r.peak_release_force < 1.5 * predicted, (
        r.peak_release_force,
        predicted,
    )
