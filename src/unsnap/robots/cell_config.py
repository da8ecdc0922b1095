"""The hardware cell file: where each arm stands and how to reach its iiwa (FRI) and its
Hand-E (Modbus), in YAML, validated with messages naming the file, the field and what is
allowed. `unsnap teleop --robot sim|iiwa --gripper sim|hande --cell FILE` reads it; the
simulator uses the same base poses.

Nothing here imports a hardware library; `build_arm` / `build_gripper` construct the
adapters, which import theirs only when they connect.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from unsnap.errors import ConfigError
from unsnap.geometry.se3 import F64, make_transform, quat_normalize, quat_to_matrix
from unsnap.robots.kuka.config import FRIConfig
from unsnap.robots.robotiq.config import HandEConfig

EXAMPLE_CELL_YAML = """\
# unsnap hardware cell: two iiwa 14 R820 over FRI, two Robotiq Hand-E over Modbus RTU.
# Units: metres, seconds, degrees where a name ends in _deg. World frame: z up, origin on
# the table top under the object.
name: example-cell
arms:
  left:
    base:
      position: [-0.55, -0.75, 0.0]   # [m]
      rpy_deg: [0.0, 0.0, 90.0]       # roll, pitch, yaw [deg] (or quat_wxyz: [w, x, y, z])
    iiwa:
      host: 192.170.10.2              # the robot controller (KONI port)
      port: 30200                     # FRI UDP port of this client
      sample_time: 0.005              # [s] FRI send period set in the Sunrise app
      receive_timeout: 1.0            # [s] a robot silent this long ends the session
    hande:
      transport: serial               # RS-485 adapter
      serial_device: /dev/ttyUSB0
      baudrate: 115200
      slave_id: 9
  right:
    base:
      position: [0.55, -0.75, 0.0]
      rpy_deg: [0.0, 0.0, 90.0]
    iiwa:
      host: 192.170.10.3
      port: 30201
      sample_time: 0.005
    hande:
      transport: tcp                  # Modbus RTU frames through a serial-to-Ethernet converter
      host: 192.168.1.50
      port: 502
      slave_id: 9
"""


class BasePose(BaseModel):
    """Pose of an arm's base in the world: position (3,) [m] and either rpy_deg (roll, pitch,
    yaw about fixed x, y, z) [deg] or quat_wxyz (4,)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy_deg: tuple[float, float, float] | None = None
    quat_wxyz: tuple[float, float, float, float] | None = None

    @field_validator("position")
    @classmethod
    def _finite_within_10m(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if not all(math.isfinite(x) and abs(x) <= 10.0 for x in v):
            raise ValueError(f"position {v} must be finite and within 10 m of the origin")
        return v

    @model_validator(mode="after")
    def _one_orientation(self) -> BasePose:
        if self.rpy_deg is not None and self.quat_wxyz is not None:
            raise ValueError("give rpy_deg or quat_wxyz, not both")
        if self.quat_wxyz is not None:
            n = math.sqrt(sum(x * x for x in self.quat_wxyz))
            if not (math.isfinite(n) and abs(n - 1.0) < 1e-3):
                raise ValueError(f"quat_wxyz must be a unit quaternion (norm {n:.6g})")
        return self

    def rotation(self) -> F64:
        """(3, 3) R_world_base."""
        if self.quat_wxyz is not None:
            return quat_to_matrix(quat_normalize(self.quat_wxyz))
        r, p, y = np.radians(self.rpy_deg or (0.0, 0.0, 0.0))
        cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
        Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
        Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
        Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
        return Rz @ Ry @ Rx

    def T_world_base(self) -> F64:
        """(4, 4) the transform mapping base coordinates to world coordinates."""
        return make_transform(self.rotation(), self.position)

    def yaw(self) -> float:
        """Yaw about world z [rad]; ConfigError when the base is tilted (the simulator only
        mounts arms upright)."""
        R = self.rotation()
        if abs(R[2, 2] - 1.0) > 1e-9:
            raise ConfigError(
                "the simulator needs an upright base (roll = pitch = 0)", field="base"
            )
        return math.atan2(R[1, 0], R[0, 0])


class ArmCell(BaseModel):
    """One arm of the cell: its base pose, its iiwa's FRI settings and its Hand-E's."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    base: BasePose = BasePose()
    iiwa: FRIConfig | None = None
    hande: HandEConfig | None = None

    @field_validator("iiwa")
    @classmethod
    def _process_runner(cls, v: FRIConfig | None) -> FRIConfig | None:
        if v is not None and v.runner != "process":
            raise ValueError(
                f"runner {v.runner!r} is for tests with a fake FRI client; a cell file runs "
                "the FRI loop in its own process (leave runner out, or write 'process')"
            )
        return v


class CellFile(BaseModel):
    """The whole cell: one or two arms by name."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str = "cell"
    arms: dict[str, ArmCell] = Field(min_length=1, max_length=2)

    @field_validator("arms")
    @classmethod
    def _names(cls, v: dict[str, ArmCell]) -> dict[str, ArmCell]:
        for n in v:
            if not n.isidentifier():
                raise ValueError(f"arm name {n!r} must be a plain identifier (letters, digits, _)")
        return v

    @model_validator(mode="after")
    def _no_shared_endpoints(self) -> CellFile:
        fri = [(n, a.iiwa.port) for n, a in self.arms.items() if a.iiwa is not None]
        ports = [p for _, p in fri]
        if len(set(ports)) != len(ports):
            raise ValueError(
                f"two arms use the same FRI client port {ports}: each FRI client needs its own"
            )
        seen: dict[str, str] = {}
        for n, a in self.arms.items():
            h = a.hande
            if h is None:
                continue
            key = (
                f"{h.serial_device}#{h.slave_id}"
                if h.transport == "serial"
                else f"{h.host}:{h.port}#{h.slave_id}"
            )
            if key in seen:
                raise ValueError(f"arms {seen[key]!r} and {n!r} use the same Hand-E ({key})")
            seen[key] = n
        return self

    def arm(self, name: str) -> ArmCell:
        if name not in self.arms:
            raise ConfigError(f"no arm {name!r}; the cell has {sorted(self.arms)}", field="arms")
        return self.arms[name]


# ---------------------------------------------------------------------- loading


def _field(loc: tuple[Any, ...]) -> str:
    return ".".join(str(x) for x in loc) or "(top level)"


def parse_cell(data: Any, *, source: str | None = None) -> CellFile:
    """Validate a parsed YAML document; ConfigError names the source, field(s) and the rule."""
    if not isinstance(data, dict):
        raise ConfigError("a cell file must be a mapping with an 'arms' key", source=source)
    try:
        return CellFile.model_validate(data)
    except ValidationError as exc:
        errs = exc.errors(include_url=False)
        first = _field(tuple(errs[0]["loc"]))
        detail = "; ".join(f"{_field(tuple(e['loc']))}: {e['msg']}" for e in errs)
        raise ConfigError(
            detail if len(errs) > 1 else errs[0]["msg"], source=source, field=first
        ) from None


def load_cell_file(path: str | Path) -> CellFile:
    """Read and validate a cell file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read the cell file: {exc.strerror}", source=str(p)) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"not valid YAML: {exc}", source=str(p)) from None
    return parse_cell(data, source=str(p))


def example_cell() -> CellFile:
    return parse_cell(yaml.safe_load(EXAMPLE_CELL_YAML), source="<example>")


# ---------------------------------------------------------------------- building


def build_arm(cell: CellFile, name: str) -> Any:
    """The `IiwaFRI` of arm `name` (not connected)."""
    from unsnap.robots.kuka.iiwa_fri import IiwaFRI

    a = cell.arm(name)
    if a.iiwa is None:
        raise ConfigError("this arm has no 'iiwa' block", field=f"arms.{name}.iiwa")
    return IiwaFRI(a.iiwa, name=name, R_world_base=a.base.rotation())


def build_gripper(cell: CellFile, name: str) -> Any:
    """The `HandE` of arm `name` (not connected)."""
    from unsnap.robots.robotiq.hande import HandE

    a = cell.arm(name)
    if a.hande is None:
        raise ConfigError("this arm has no 'hande' block", field=f"arms.{name}.hande")
    return HandE(a.hande, name=name)


def sim_mounts(cell: CellFile) -> tuple[Any, ...]:
    """`ArmMount`s for the simulated cell at the cell file's base poses (upright bases)."""
    from unsnap.robots.cell import ArmMount

    out = []
    for n, a in cell.arms.items():
        try:
            yaw = a.base.yaw()
        except ConfigError as exc:
            raise ConfigError(str(exc), field=f"arms.{n}.base") from None
        x, y, z = a.base.position
        out.append(ArmMount(n, (float(x), float(y), float(z)), yaw))
    return tuple(out)


def build_backends(
    cell: CellFile,
    *,
    robot: Literal["sim", "iiwa"],
    gripper: Literal["sim", "hande"],
    sim: Any = None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """({arm name: Robot}, {arm name: Gripper}) for `unsnap teleop --robot R --gripper G`.

    "sim" backends come from `sim`, a `SimCell` built with `CellConfig(arms=sim_mounts(cell))`
    (required when either is "sim"). A simulated gripper needs simulated arms; real Hand-Es
    on simulated arms are allowed (bench tests of the grippers). Nothing is connected yet.
    """
    if robot not in ("sim", "iiwa"):
        raise ConfigError(f"unknown robot backend {robot!r}; use 'sim' or 'iiwa'", field="robot")
    if gripper not in ("sim", "hande"):
        raise ConfigError(
            f"unknown gripper backend {gripper!r}; use 'sim' or 'hande'", field="gripper"
        )
    if gripper == "sim" and robot != "sim":
        raise ConfigError("a simulated gripper needs simulated arms (--robot sim)", field="gripper")
    if "sim" in (robot, gripper) and sim is None:
        raise ConfigError("the sim backends need a SimCell (sim=...)", field="sim")
    names = list(cell.arms)
    if sim is not None and "sim" in (robot, gripper) and set(sim.arms) != set(names):
        raise ConfigError(
            f"the SimCell's arms {sorted(sim.arms)} differ from the cell file's {sorted(names)}",
            field="arms",
        )
    robots = {n: (sim.arms[n] if robot == "sim" else build_arm(cell, n)) for n in names}
    grippers = {n: (sim.grippers[n] if gripper == "sim" else build_gripper(cell, n)) for n in names}
    return robots, grippers
