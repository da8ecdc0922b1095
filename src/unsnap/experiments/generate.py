"""Random but valid snap-fit cover-on-housing assemblies, drawn from documented ranges.

`generate_assembly(seed)` draws a housing and a front cover (the parametric
`condenser_housing` / `condenser_cover` generators), hooks on the cover's top flange and
side flanges, their beams, angles and the cover's material, and keeps only a draw whose
hooks release within the gripper's and the mount's force budget, below the permissible
strain and without self-locking. The same seed gives the same bytes (Python's
`random.Random`, whose `random()` sequence is guaranteed across Python versions, and nothing
but `random()` is used).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from unsnap.affordance.snapfit import SnapFitMechanics
from unsnap.assembly.hook_geometry import SLOT_WIDTH, tongue_length
from unsnap.assembly.materials import material_by_name
from unsnap.assembly.model import RootCompliance, SnapFitMate
from unsnap.errors import ConfigError


@dataclass(frozen=True)
class Range:
    """A quantity's allowed range [low, high] in `unit`, and where the numbers come from."""

    low: float
    high: float
    unit: str
    source: str

    def draw(self, rng: random.Random) -> float:
        return self.low + (self.high - self.low) * rng.random()

    def draw_int(self, rng: random.Random) -> int:
        n = int(self.high) - int(self.low) + 1
        return int(self.low) + min(int(rng.random() * n), n - 1)


_BUILTIN = "the built-in condenser unit (assembly/data/condenser_unit.yaml)"
_GUIDES = (
    "the cantilever formulas of the Bayer (Covestro) snap-fit design guide, as restated in "
    "Synectic's 'How to Design a Snap Fit Joint' and NovaSolver's cantilever snap-fit notes"
)

RANGES: dict[str, Range] = {
    # -- the housing (an outdoor air-conditioner unit, like the built-in one)
    "housing_width": Range(
        0.55,
        0.95,
        "m",
        "residential split-AC outdoor units, our order-of-magnitude estimate (no catalogue read); "
        + _BUILTIN,
    ),
    "housing_depth": Range(0.25, 0.40, "m", "as housing_width (built-in: 0.30 m)"),
    "housing_height": Range(0.40, 0.70, "m", "as housing_width (built-in: 0.55 m)"),
    "housing_wall": Range(0.002, 0.003, "m", _BUILTIN + " (2.5 mm)"),
    "housing_density": Range(
        80.0,
        150.0,
        "kg/m^3",
        "mass over outer volume of a unit with its internals; built-in 15 kg / 0.132 m^3 = 114",
    ),
    # -- the cover (one injection-moulded part; its hooks share its material)
    "cover_wall": Range(
        0.002, 0.0035, "m", "nominal walls of moulded ABS/PP covers of this size; built-in 3 mm"
    ),
    "flange_depth": Range(0.05, 0.07, "m", _BUILTIN + " (60 mm)"),
    "fan_radius_ratio": Range(
        0.28, 0.38, "-", "fan opening radius / min(width, height); built-in 0.19 / 0.55 = 0.35"
    ),
    "root_offset": Range(0.008, 0.015, "m", "root behind the front face; built-in 12 mm"),
    # -- hooks: how many and where
    "top_hooks": Range(1, 4, "count", "built-in: 3 on the top flange"),
    "side_tabs_per_side": Range(0, 3, "count", "built-in: 2 per side flange"),
    "placement_jitter": Range(
        -0.2, 0.2, "fraction of the spacing", "hooks need not be evenly spaced"
    ),
    # -- one hook design per group (top / sides), as a mould repeats one hook
    "hook_thickness_ratio": Range(
        0.6,
        1.0,
        "of the cover wall",
        "a hook is no thicker than the wall it is cut from (sink marks otherwise); built-in 1.0",
    ),
    "beam_slenderness": Range(
        5.0,
        10.0,
        "L/h",
        "L >= ~5 h is a design-guide rule of thumb (not checked against a guide's text here); "
        "the strain it limits, eps = 1.5 h y / L^2, is from " + _GUIDES + "; built-in 6.7 and 8.3",
    ),
    "beam_width_ratio": Range(2.0, 5.0, "b/h", "built-in 3.3 and 4.0"),
    "undercut": Range(0.0008, 0.0025, "m", "built-in 1.5 and 2 mm"),
    "entry_angle": Range(
        15.0,
        30.0,
        "deg",
        "common lead-in angles (rule of thumb, not checked against a guide's text here); built-in 30",
    ),
    "return_angle": Range(
        30.0,
        48.0,
        "deg",
        "a separable (reversible) hook's return face is a counter-ramp of ~30-45 deg, 90 deg "
        "is inseparable (KapyCAD's 'Reversible snap-fit' notes; NovaSolver); built-in 40 and 45",
    ),
    "magnification": Range(
        1.2,
        1.8,
        "Q",
        "deflection magnification of the flexible root (Suri et al. 2000, the mechanics "
        "module's root springs); built-in 1.41 and 1.79",
    ),
}
"""The range of every drawn quantity, with its source."""

MATERIAL_CHOICES = ("PP", "ABS", "PC/ABS", "POM")
"""The materials table's thermoplastics (not spring steel: the cover is one moulded part)."""

DENSITY = {"PP": 905.0, "ABS": 1050.0, "PC/ABS": 1150.0, "POM": 1410.0}
"""[kg/m^3] typical datasheet densities of the cover materials, for the cover's mass."""

GRAVITY = 9.81  # [m/s^2]
GAP = 0.0005  # [m] cover-housing play, as the built-in unit
K_T = 1.0e5  # [N/m] root springs along d and the beam, as the built-in unit
K_A = 2.0e5
EDGE_MARGIN = 0.06  # [m] hooks stay this far from the flanges' ends and corners
TIP_MARGIN = 0.003  # [m] a tongue's slot ends this far before the flange's back edge
STRAIN_USE_MAX = 0.7
"""A hook's root strain at release stays under this share of the permissible strain."""
WEDGE_MARGIN_DEG = 20.0
"""alpha' + atan(mu) stays this far under 90 deg: self-locking at 90 deg, and a steeper
wedge multiplies any extra load on the hook (the cover's weight, a tilt) by tan beta."""
RELEASE_ORDER_RATIO = 0.8
"""The group that releases first needs at most this share of the other's pull travel."""
PAD_FRICTION = 0.5
"""Hand-E pad on moulded plastic, a conservative friction coefficient (the simulation's
pads use 1.0, models/hande_spec.PAD_FRICTION)."""
BUDGET_SAFETY = 0.8
"""Share of the hold / mount limit the quasi-static estimate may use (dynamic peaks)."""
MIN_RELEASE_FORCE = 15.0
"""[N] floor of the estimate: a cover a knock would remove is no test (our choice)."""
MAX_DRAWS = 2000


class GenerateError(ConfigError):
    """No valid assembly came out of the draws (a bug in the ranges, not bad input)."""


def release_force_budget() -> float:
    """[N] what the pulling gripper can apply to the cover: the smaller of its friction hold
    (two pads, `PAD_FRICTION`, the session's grip force capped at the Hand-E's maximum) and
    the mount's rating (`MonitorConfig.mount_force_limit`), times `BUDGET_SAFETY`."""
    from unsnap.models.hande import HandEGeometry
    from unsnap.teleop.session_config import SessionConfig

    cfg = SessionConfig()
    grip = min(cfg.grip_force, HandEGeometry().grip_force_range[1])
    return BUDGET_SAFETY * min(2.0 * PAD_FRICTION * grip, cfg.monitors.mount_force_limit)


def straight_pull_estimate(mates: list[SnapFitMate], cover_mass: float) -> float:
    """[N] a straight pull's peak if every hook peaks at once: the sum of the hooks'
    straight-pull forces W' (`SnapFitMechanics.straight_pull_force`), plus the cover's
    weight cammed up the top hooks' return faces (m g tan beta, the steepest top hook):
    the top hooks release by lifting the cover's top edge."""
    total = sum(SnapFitMechanics.from_mate(m).straight_pull_force for m in mates)
    tops = [SnapFitMechanics.from_mate(m) for m in mates if m.kind == "top_hook"]
    if tops:
        total += cover_mass * GRAVITY * max(math.tan(k.wedge_angle) for k in tops)
    return total


@dataclass(frozen=True)
class GeneratedAssembly:
    """A drawn assembly: the document (as written), its summary and the YAML text.

    release_first: "top" or "sides", the group with the shorter pull travel.
    release_force: `straight_pull_estimate` [N]; budget: `release_force_budget` [N].
    """

    seed: int
    doc: dict[str, Any]
    release_first: str
    release_force: float
    budget: float
    text: str


def _r(x: float, nd: int = 4) -> float:
    return round(float(x), nd)


@dataclass(frozen=True)
class _Hook:
    length: float
    thickness: float
    width: float
    undercut: float
    entry_deg: float
    return_deg: float
    k_r: float

    def mate(self, material: str, T: np.ndarray | None = None, name: str = "h") -> SnapFitMate:
        return SnapFitMate(
            name=name,
            hook_part="front_cover",
            catch_part="housing",
            T_part_root=np.eye(4) if T is None else T,
            length=self.length,
            thickness=self.thickness,
            width=self.width,
            undercut=self.undercut,
            entry_angle=math.radians(self.entry_deg),
            return_angle=math.radians(self.return_deg),
            material=material_by_name(material),
            root=RootCompliance(k_t=K_T, k_a=K_A, k_r=self.k_r),
        )

    def travel(self) -> float:
        """[m] pull along s that cams the tip over the undercut: y / tan(alpha')."""
        return self.undercut / math.tan(math.radians(self.return_deg))


def _draw_hook(rng: random.Random, *, wall: float, material: str, room: float) -> _Hook | None:
    """One hook design, rounded as written, or None when it breaks a rule."""
    R = RANGES
    mat = material_by_name(material)
    h = _r(wall * R["hook_thickness_ratio"].draw(rng))
    L = _r(h * R["beam_slenderness"].draw(rng))
    b = _r(h * R["beam_width_ratio"].draw(rng))
    y = _r(R["undercut"].draw(rng))
    a = round(R["entry_angle"].draw(rng), 1)
    ar = round(R["return_angle"].draw(rng), 1)
    q = R["magnification"].draw(rng)
    if L / h < R["beam_slenderness"].low - 1e-9 or h <= 0 or b <= 0:
        return None
    c_beam = L**3 / (3.0 * mat.youngs_modulus * b * h**3 / 12.0)
    rot = (q - 1.0) * c_beam - 1.0 / K_T  # compliance left for the root's rotation
    if rot <= 0:
        return None
    hook = _Hook(L, h, b, y, a, ar, float(f"{L**2 / rot:.3g}"))
    mate = hook.mate(material)
    mech = SnapFitMechanics.from_mate(mate)
    if mech.strain_at_release > STRAIN_USE_MAX * mech.permissible_strain:
        return None
    if math.degrees(mech.wedge_angle) > 90.0 - WEDGE_MARGIN_DEG or mech.self_locking:
        return None
    if tongue_length(mate, GAP) + SLOT_WIDTH + TIP_MARGIN > room:
        return None
    return hook


def _spread(rng: random.Random, n: int, lo: float, hi: float) -> list[float]:
    step = (hi - lo) / n
    return [_r(lo + step * (i + 0.5 + RANGES["placement_jitter"].draw(rng))) for i in range(n)]


def _mate_doc(
    name: str, kind: str, hook: _Hook, material: str, pos: list[float], d: list[int]
) -> dict[str, Any]:
    return {
        "name": name,
        "kind": kind,
        "hook_part": "front_cover",
        "catch_part": "housing",
        "root": {"position": pos, "separation_axis": [0, -1, 0], "deflection_axis": d},
        "beam": {"length": hook.length, "thickness": hook.thickness, "width": hook.width},
        "undercut": hook.undercut,
        "entry_angle_deg": hook.entry_deg,
        "return_angle_deg": hook.return_deg,
        "material": material,
        "root_compliance": {"k_t": K_T, "k_a": K_A, "k_r": hook.k_r},
    }


def _draw_once(rng: random.Random, budget: float) -> tuple[dict[str, Any], str, float] | None:
    R = RANGES
    W = _r(R["housing_width"].draw(rng), 3)
    D = _r(R["housing_depth"].draw(rng), 3)
    H = _r(R["housing_height"].draw(rng), 3)
    wall = _r(R["housing_wall"].draw(rng))
    t = _r(R["cover_wall"].draw(rng))
    fd = _r(R["flange_depth"].draw(rng), 3)
    root_y = _r(R["root_offset"].draw(rng))
    material = MATERIAL_CHOICES[min(int(rng.random() * len(MATERIAL_CHOICES)), 3)]
    fan_r = _r(R["fan_radius_ratio"].draw(rng) * min(W, H), 3)
    # fan left of centre, as in the built-in unit (the compressor sits on the right)
    fan_x = _r(-(W / 2 - fan_r - 0.05) * rng.random(), 3)
    fan_z = _r(H / 2 + (rng.random() - 0.5) * (H - 2 * fan_r - 0.08), 3)
    n_top = R["top_hooks"].draw_int(rng)
    n_side = R["side_tabs_per_side"].draw_int(rng)
    if n_top + 2 * n_side < 2:
        n_top = 2
    release_first = "sides" if n_side and rng.random() < 0.5 else "top"
    room = fd - root_y
    top = _draw_hook(rng, wall=t, material=material, room=room)
    side = _draw_hook(rng, wall=t, material=material, room=room) if n_side else None
    if top is None or (n_side and side is None):
        return None
    if side is not None:
        first, then = (top, side) if release_first == "top" else (side, top)
        if first.travel() > RELEASE_ORDER_RATIO * then.travel():
            return None

    mates: list[dict[str, Any]] = []
    x_lo, x_hi = -W / 2 + EDGE_MARGIN, W / 2 - EDGE_MARGIN
    for i, x in enumerate(_spread(rng, n_top, x_lo, x_hi)):
        pos = [x, root_y, _r(H + GAP + top.thickness / 2)]
        mates.append(_mate_doc(f"top_hook_{i + 1}", "top_hook", top, material, pos, [0, 0, 1]))
    if side is not None:
        zb = 0.01  # the cover generator's default bottom clearance
        zs = _spread(rng, n_side, zb + EDGE_MARGIN, H - EDGE_MARGIN)
        x_side = _r(W / 2 + GAP + side.thickness / 2)
        for label, sx in (("right", 1), ("left", -1)):
            for j, z in enumerate(zs):
                pos = [_r(sx * x_side), root_y, z]
                mates.append(
                    _mate_doc(
                        f"side_tab_{label}_{j + 1}", "side_tab", side, material, pos, [sx, 0, 0]
                    )
                )

    area = W * H + 2 * H * fd + W * fd  # front plate, side flanges, top flange
    cover_mass = _r(area * t * DENSITY[material], 2)
    models = [replace(top.mate(material), kind="top_hook")] * n_top
    if side is not None:
        models += [side.mate(material)] * 2 * n_side
    force = straight_pull_estimate(models, cover_mass)
    if not (MIN_RELEASE_FORCE <= force <= budget):
        return None

    housing_mass = _r(W * D * H * R["housing_density"].draw(rng), 1)
    hcy = _r(D / 2 - 0.07, 3)  # carrying handles behind the flanges, as the built-in unit
    doc: dict[str, Any] = {
        "name": "",
        "target": "front_cover",
        "parts": [
            {
                "name": "housing",
                "mass": housing_mass,
                "pose": {"position": [0.0, 0.0, 0.0], "quat": [1.0, 0.0, 0.0, 0.0]},
                "generator": {
                    "name": "condenser_housing",
                    "params": {
                        "size": [W, D, H],
                        "wall": wall,
                        "fan_center_xz": [fan_x, fan_z],
                        "fan_radius": _r(fan_r - 0.01, 3),
                        "handle_center_yz": [hcy, _r(H - 0.1, 3)],
                        "tab_center_yz": [_r(-D / 2 + 0.1, 3), _r(H - 0.13, 3)],
                    },
                },
            },
            {
                "name": "front_cover",
                "mass": cover_mass,
                "pose": {"position": [0.0, _r(-D / 2), 0.0], "quat": [1.0, 0.0, 0.0, 0.0]},
                "generator": {
                    "name": "condenser_cover",
                    "params": {
                        "housing_size": [W, D, H],
                        "gap": GAP,
                        "thickness": t,
                        "flange_depth": fd,
                        "fan_center_xz": [fan_x, fan_z],
                        "fan_radius": fan_r,
                    },
                },
            },
        ],
        "mates": mates,
    }
    return doc, release_first, force


def _header(seed: int, release_first: str, force: float, budget: float, n: int) -> str:
    first = (
        "the top hooks release first (the shorter pull travel; the cover's top edge can lift)"
        if release_first == "top"
        else "the side tabs release first (the shorter pull travel)"
    )
    return (
        f"# Generated by `unsnap assembly generate --seed {seed}` (unsnap.experiments.generate):\n"
        "# a cover-on-housing snap-fit assembly drawn from the documented ranges there.\n"
        "# SI units (m, kg, N); angles in degrees where the field name ends in _deg.\n"
        "# World: z up, origin on the table top under the housing; the cover is on the -y face.\n"
        f"# {n} hooks; {first}.\n"
        f"# Straight pull, all hooks peaking at once (the cover's weight included): {force:.1f} N "
        f"(budget {budget:.1f} N).\n"
    )


def generate_assembly(seed: int) -> GeneratedAssembly:
    """Draw the assembly for `seed` (an int >= 0); raises `ConfigError` for a bad seed."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"must be an integer >= 0, got {seed!r}", field="--seed")
    rng = random.Random(seed)
    budget = release_force_budget()
    for _ in range(MAX_DRAWS):
        got = _draw_once(rng, budget)
        if got is not None:
            break
    else:
        raise GenerateError(f"no valid assembly in {MAX_DRAWS} draws for seed {seed}")
    doc, release_first, force = got
    doc["name"] = f"generated_{seed}"
    body = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100)
    text = _header(seed, release_first, force, budget, len(doc["mates"])) + body
    return GeneratedAssembly(seed, doc, release_first, force, budget, text)


def write_generated(seed: int, out: str | Path) -> GeneratedAssembly:
    """Generate the assembly for `seed` and write it to `out` (UTF-8 YAML; missing folders
    are made)."""
    gen = generate_assembly(seed)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(gen.text, encoding="utf-8")
    return gen
