"""Two arms = two `ArmController`s (composition, not a copy): typically the fixation arm
LOCKED after its grasp and the pulling arm in HYBRID."""

from __future__ import annotations

from collections.abc import Mapping

from numpy.typing import ArrayLike

from unsnap.control.arm_controller import ArmCommand, ArmController, ArmControllerConfig
from unsnap.control.kinematics import ArmKinematics
from unsnap.control.modes import ArmMode
from unsnap.errors import ConfigError
from unsnap.robots.base import ArmState


class DualArmController:
    """`controllers` by arm name; every call takes and returns mappings by the same names."""

    def __init__(self, controllers: Mapping[str, ArmController]):
        if not controllers:
            raise ConfigError("needs at least one arm controller", field="controllers")
        self.arms: dict[str, ArmController] = dict(controllers)

    @classmethod
    def build(
        cls,
        kinematics: Mapping[str, ArmKinematics],
        config: ArmControllerConfig | Mapping[str, ArmControllerConfig] | None = None,
        *,
        dt: float = 0.001,
    ) -> DualArmController:
        """One controller per kinematic model; `config` shared or per arm."""
        out = {}
        for name, kin in kinematics.items():
            c = config.get(name) if isinstance(config, Mapping) else config
            out[name] = ArmController(kin, c, dt=dt, name=name)
        return cls(out)

    def _arm(self, name: str) -> ArmController:
        try:
            return self.arms[name]
        except KeyError:
            raise ConfigError(
                f"no arm {name!r}; arms are {sorted(self.arms)}", field="arm"
            ) from None

    def reset(self, states: Mapping[str, ArmState]) -> None:
        for name, ctl in self.arms.items():
            ctl.reset(states[name])

    def set_mode(self, name: str, mode: ArmMode | str) -> None:
        self._arm(name).set_mode(mode)

    def tick(
        self,
        t: float,
        targets: Mapping[str, ArrayLike | None],
        states: Mapping[str, ArmState],
        wrenches: Mapping[str, ArrayLike | None],
        *,
        target_times: Mapping[str, float | None] | None = None,
    ) -> dict[str, ArmCommand]:
        """One cycle of every arm; a missing target means hold, a missing wrench no sensor."""
        missing = set(self.arms) - set(states)
        if missing:
            raise ConfigError(f"no state for arms {sorted(missing)}", field="states")
        times = target_times or {}
        return {
            name: ctl.tick(
                t,
                targets.get(name),
                states[name],
                wrenches.get(name),
                target_time=times.get(name),
            )
            for name, ctl in self.arms.items()
        }
