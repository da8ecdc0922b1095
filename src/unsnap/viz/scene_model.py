"""The model the viewer draws a cell from when no simulator runs (the hardware cell of a
cell file, a remote operator station): the simulated cell's description (arms at their
mounts, Hand-Es, the assembly's parts as the simulator would build them) compiled, never
stepped. The viewer poses it from Ticks (`viz.poser`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from unsnap.robots.cell import ArmMount


def cell_model(mounts: Sequence[ArmMount], assembly: Any) -> Any:
    """(`mujoco.MjModel`) two (or one) iiwa + Hand-E at `mounts` and the parts of
    `assembly` (an `unsnap.assembly.Assembly`) at their assembled poses."""
    from unsnap.robots.sim.appliance import appliance_for
    from unsnap.robots.sim.cell import CellConfig, build_model

    bodies, welds = appliance_for(assembly)
    return build_model(CellConfig(arms=tuple(mounts), bodies=bodies, welds=welds))
