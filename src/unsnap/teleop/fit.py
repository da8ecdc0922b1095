"""Does an assembly fit the work cell? Checked before a session starts, from the assembly
and its affordances alone, so a part that cannot be taken off is named with its reason
instead of failing seconds into the run.

What is checked (each a `Misfit`; all are reported together):
- a grasp within the gripper's stroke on the part each arm must hold (the planner only
  proposes pinches that fit between the open jaws);
- a release direction: the affordance's quasi-static pull frees the target part;
- the pulling arm's load: the predicted peak pull along the release direction and the
  part's weight across it within the mount's rating (`monitors.mount_force_limit`, which
  the session also enforces);
- the grip: friction of both pads at the session's grip force holds that load;
- the arm's payload: the part and the gripper within the iiwa 14's rated payload.

Reach (can the arm's IK reach a candidate) is checked by the session itself as it starts
(`Session._keep_reachable`), with the arm and the part named the same way.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from unsnap.assembly.model import Assembly
from unsnap.errors import ConfigError
from unsnap.teleop.session import PartAffordance
from unsnap.teleop.session_config import SessionConfig

G = 9.81  # [m/s^2]
IIWA14_PAYLOAD = 14.0  # [kg] rated payload of the LBR iiwa 14 R820 (KUKA's data sheet)


@dataclass(frozen=True)
class Misfit:
    """One reason `part` cannot be taken off in this cell."""

    part: str
    reason: str

    def __str__(self) -> str:
        return f"{self.part}: {self.reason}"


class CellFitError(ConfigError):
    """The assembly does not fit the cell; `misfits` says which part and why."""

    def __init__(self, assembly: Assembly, misfits: Sequence[Misfit]):
        self.misfits = tuple(misfits)
        super().__init__(
            f"{assembly.name!r} does not fit the cell: " + "; ".join(map(str, self.misfits)),
            source=assembly.source,
        )


def fixation_part_of(assembly: Assembly) -> str:
    """The part the fixation arm holds: the one the target part's hooks catch on (the
    heaviest if several), else the heaviest other part."""
    catches = {m.catch_part for m in assembly.mates if m.hook_part == assembly.target}
    catches |= {m.hook_part for m in assembly.mates if m.catch_part == assembly.target}
    others = [p for p in assembly.parts if p != assembly.target]
    pool = [p for p in others if p in catches] or others
    if not pool:
        raise ConfigError(
            f"assembly {assembly.name!r} has only its target part {assembly.target!r}; the "
            "cell needs a part to hold and one to take off",
            field="parts",
        )
    return max(pool, key=lambda p: (assembly.parts[p].mass, -others.index(p)))


def for_assembly(config: SessionConfig, assembly: Assembly) -> SessionConfig:
    """`config` with the parts of `assembly`: its target part taken off, the part its hooks
    catch on held (`fixation_part_of`)."""
    fix = fixation_part_of(assembly)
    if (config.fixation_part, config.target_part) == (fix, assembly.target):
        return config
    return replace(config, fixation_part=fix, target_part=assembly.target)


def pull_direction(assembly: Assembly, part: str, affordance: PartAffordance) -> np.ndarray | None:
    """(3,) the world direction the pull of `part` starts along (its first arrow, at the
    assembled pose), or None without arrows."""
    if not affordance.arrows:
        return None
    return assembly.parts[part].T_world_part[:3, :3] @ affordance.arrows[0].direction


def pull_load(peak: float, mass: float, direction: np.ndarray | None) -> float:
    """The force [N] on the pulling arm's mount at the peak of the pull: `peak` along the
    pull `direction` (3,) (the affordance's peak already counts the weight's component
    along it) and the part's weight across it; without a direction, peak + weight."""
    weight = np.array([0.0, 0.0, -G * mass])
    if direction is None:
        return peak + G * mass
    d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    across = weight - (weight @ d) * d
    return float(np.linalg.norm(peak * d - across))


def misfits(
    assembly: Assembly,
    affordances: Mapping[str, PartAffordance],
    config: SessionConfig,
    *,
    gripper_mass: float,
    stroke: float,
    pad_friction: float | None = None,
) -> list[Misfit]:
    """Every reason the cell cannot take `config.target_part` off `assembly` (empty: it
    fits). gripper_mass [kg] and stroke [m]: the gripper's; pad_friction: the pads'
    friction coefficient where known (None: the grip is not checked)."""
    out: list[Misfit] = []
    target = config.target_part
    holders = [(target, "the pulling arm")]
    if config.dual_arm:
        holders.insert(0, (config.fixation_part, "the fixation arm"))
    for held, who in holders:
        if len(affordances[held].quality) == 0:
            out.append(
                Misfit(
                    held, f"no grasp for {who} within the gripper's {stroke * 1e3:.0f} mm stroke"
                )
            )
    aff = affordances[target]
    peak = aff.peak_force
    part = assembly.parts[target]
    mass = part.mass
    limit = config.monitors.mount_force_limit
    if not math.isfinite(peak):
        out.append(
            Misfit(
                target,
                "no pull direction releases it (every hook self-locks or the path is blocked)",
            )
        )
    else:
        load = pull_load(peak, mass, pull_direction(assembly, target, aff))
        if load > limit:
            out.append(
                Misfit(
                    target,
                    f"pulling it off loads the mount with {load:.0f} N (the predicted peak pull "
                    f"of {peak:.0f} N and the part's weight across it), above the mount's "
                    f"rating of {limit:.0f} N (monitors.mount_force_limit)",
                )
            )
        if pad_friction is not None:
            hold = 2.0 * pad_friction * config.grip_force
            if load > hold:
                out.append(
                    Misfit(
                        target,
                        f"the grip holds {hold:.0f} N (2 pads x friction {pad_friction:g} x "
                        f"{config.grip_force:.0f} N grip_force), less than the {load:.0f} N "
                        "the pull needs",
                    )
                )
    if mass + gripper_mass > IIWA14_PAYLOAD:
        out.append(
            Misfit(
                target,
                f"{mass:.1f} kg + the gripper's {gripper_mass:.2f} kg is above the iiwa 14's "
                f"payload of {IIWA14_PAYLOAD:.0f} kg",
            )
        )
    return out


def check_fit(
    assembly: Assembly,
    affordances: Mapping[str, PartAffordance],
    config: SessionConfig,
    **kwargs: float | None,
) -> None:
    """Raise `CellFitError` naming every part that does not fit and why (see `misfits`)."""
    found = misfits(assembly, affordances, config, **kwargs)  # type: ignore[arg-type]
    if found:
        raise CellFitError(assembly, found)
