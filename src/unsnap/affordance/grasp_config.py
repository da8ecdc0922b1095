"""Typed, validated parameters of the parallel-jaw grasp planner (DESIGN §4.2).

Every field carries its unit in the comment; `GraspPlannerConfig.from_mapping` builds one
from a YAML mapping and names the file, the field and the allowed range when a value is bad.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from unsnap.errors import ConfigError, check_range


@dataclass(frozen=True)
class ScoreWeights:
    """Weights of the quality terms (each term lies in [0, 1]; the quality is their
    weighted mean).

    alignment: how far inside the friction cone both contact normals are.
    center_of_mass: closeness of the grasp axis to the part's centre of mass.
    facet_area: contact facets at least as large as a finger pad.
    approach: approach direction close to `GraspPlannerConfig.preferred_approach`.
    hold: weight of the predicted probability of holding through the physics check's shake
        (`grasp_hold`: squeeze stability, calibrated on generated curved parts) for pairs
        whose contacts both lie on planar facets. Off by default: there the term is ~1
        (a flat pad on a flat face cannot turn without lifting its rim), and the built-in
        cover's grasps, all on planar facets, keep the ranking the session was verified on.
    curved_hold: its weight for pairs with a contact on a curved surface (no planar facet):
        8 ranks them by it, the other terms break its ties. On the generated curved parts
        the ranking by the other terms alone put grasps that roll in the shake first.
    """

    alignment: float = 1.0
    center_of_mass: float = 1.0
    facet_area: float = 0.5
    approach: float = 0.25
    hold: float = 0.0
    curved_hold: float = 8.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            check_range(getattr(self, f.name), field=f"weights.{f.name}", low=0.0, high=100.0)
        if sum(getattr(self, f.name) for f in dataclasses.fields(self)) <= 0:
            raise ConfigError("at least one weight must be positive", field="weights")


@dataclass(frozen=True)
class GraspPlannerConfig:
    """Parameters of `plan_grasps`. Lengths [m], angles [deg] where the name says so.

    facet_angle_deg: faces join a facet while their normal is within this angle of the
        facet's seed normal [deg].
    min_facet_area: facets smaller than this are not sampled [m^2].
    sample_spacing: target distance between contact samples; samples closer than this to
        each other are dropped [m].
    max_samples: cap on the number of contact samples; on a large part the spacing grows
        so that about this many remain [-].
    boundary_margin: samples closer than this to their facet's boundary are dropped [m].
    surface_samples: also sample the faces that no planar facet covers (curved and finely
        tessellated surfaces), area-weighted.
    surface_spacing: target distance between those samples; finer than `sample_spacing`
        because on a curved surface a pair is set by its closing axis, and only a few
        samples per 10 deg of normal (the distinct-pair rule, `grasp_diversity`) find a far
        contact that passes the cone and pad-patch tests. On the generated curved parts
        2.5 mm gave 21-63 distinct pairs, 1 mm 38-88 in about twice the time (the built-in
        cover's grasps are the same at either) [m].
    surface_spacing_per_size: ... and at least this fraction of the part's largest extent,
        so that a large part is not sampled at a small part's density (a 40 mm part: 1 mm;
        a 0.1 m cylinder 2.5 mm; the 0.8 m cover 20 mm) [-].
    patch_tolerance: the pad-patch test's allowance: within the pad's footprint about a
        contact (a disc of the pad's half width, perpendicular to the squeeze), no surface
        point may stand out beyond the pad plane by more than this (pad compliance) [m].
    min_hold_probability: pairs whose predicted probability of holding through the
        physics check's shake (`grasp_hold`) is below this are dropped; 0 keeps all [-].
    min_patch_radius: a contact's patch (where the surface stays within `patch_tolerance` of
        the pad plane) must reach at least this far from it: no pads on ridges or spikes [m].
    friction_coefficient: Coulomb friction between pad and part used for the antipodal
        test; both normals must lie inside the cone of half-angle atan(mu) [-].
    min_width: narrowest contact distance accepted [m].
    max_width: widest contact distance accepted; None means the stroke minus
        `opening_clearance` [m].
    opening_clearance: the jaw opens this much wider than the contact distance before
        closing; the collision check uses that opening [m].
    rotation_steps: number of gripper rotations about the contact axis (over 360 deg) [-].
    depth_offsets: shifts of the grasp along the approach axis, positive = deeper (contact
        nearer the palm), negative = shallower (contact nearer the fingertips, which reaches
        farther from an edge); each pose is tried at every offset, the pad centre (0) is
        preferred in the ranking [m].
    approach_distance: when > 0, the gripper must also be collision-free backed off by this
        distance along its approach axis (the pre-grasp) [m].
    preferred_approach: approach direction (unit vector, part frame) that the `approach`
        score rewards; default: from above (gripper z pointing down).
    max_candidates: keep at most this many grasps (both finger orders count once) [-].
    seed: random seed of the contact sampling.
    """

    facet_angle_deg: float = 15.0
    min_facet_area: float = 2.0e-5
    sample_spacing: float = 0.005
    max_samples: int = 8000
    boundary_margin: float = 0.003
    surface_samples: bool = True
    surface_spacing: float = 0.001
    surface_spacing_per_size: float = 0.025
    patch_tolerance: float = 0.0005
    min_patch_radius: float = 0.0015
    min_hold_probability: float = 0.0
    friction_coefficient: float = 0.4
    min_width: float = 0.001
    max_width: float | None = None
    opening_clearance: float = 0.008
    rotation_steps: int = 12
    depth_offsets: tuple[float, ...] = (0.0, -0.008)
    approach_distance: float = 0.0
    preferred_approach: tuple[float, float, float] = (0.0, 0.0, -1.0)
    max_candidates: int = 400
    seed: int = 0
    weights: ScoreWeights = field(default_factory=ScoreWeights)

    def __post_init__(self) -> None:
        check_range(self.facet_angle_deg, field="facet_angle_deg", low=0.1, high=60.0, unit="deg")
        check_range(self.min_facet_area, field="min_facet_area", low=0.0, high=1.0, unit="m^2")
        check_range(self.sample_spacing, field="sample_spacing", low=1e-4, high=0.5, unit="m")
        check_range(self.max_samples, field="max_samples", low=1, high=10_000_000)
        check_range(self.boundary_margin, field="boundary_margin", low=0.0, high=0.1, unit="m")
        if not isinstance(self.surface_samples, bool):
            raise ConfigError(
                f"expected true or false, got {self.surface_samples!r}", field="surface_samples"
            )
        check_range(self.surface_spacing, field="surface_spacing", low=1e-4, high=0.5, unit="m")
        check_range(
            self.surface_spacing_per_size, field="surface_spacing_per_size", low=0.0, high=1.0
        )
        check_range(self.patch_tolerance, field="patch_tolerance", low=0.0, high=0.01, unit="m")
        check_range(self.min_patch_radius, field="min_patch_radius", low=0.0, high=0.05, unit="m")
        check_range(self.min_hold_probability, field="min_hold_probability", low=0.0, high=1.0)
        check_range(
            self.friction_coefficient,
            field="friction_coefficient",
            low=0.0,
            high=5.0,
            low_inclusive=False,
        )
        check_range(self.min_width, field="min_width", low=0.0, high=1.0, unit="m")
        if self.max_width is not None:
            check_range(
                self.max_width,
                field="max_width",
                low=self.min_width,
                high=1.0,
                low_inclusive=False,
                unit="m",
            )
        check_range(self.opening_clearance, field="opening_clearance", low=0.0, high=0.1, unit="m")
        check_range(self.rotation_steps, field="rotation_steps", low=1, high=360)
        if len(self.depth_offsets) == 0:
            raise ConfigError(
                "needs at least one offset (0.0 is the pad centre)", field="depth_offsets"
            )
        for d in self.depth_offsets:
            check_range(d, field="depth_offsets", low=-0.1, high=0.1, unit="m")
        check_range(self.approach_distance, field="approach_distance", low=0.0, high=0.5, unit="m")
        n = math.sqrt(sum(float(c) ** 2 for c in self.preferred_approach))
        if len(self.preferred_approach) != 3 or not n > 1e-9:
            raise ConfigError("must be a non-zero 3-vector", field="preferred_approach")
        check_range(self.max_candidates, field="max_candidates", low=1, high=10_000_000)
        for name in ("max_samples", "rotation_steps", "max_candidates", "seed"):
            if int(getattr(self, name)) != getattr(self, name):
                raise ConfigError(f"expected an integer, got {getattr(self, name)!r}", field=name)

    @property
    def cone_half_angle(self) -> float:
        """[rad] half-angle of the friction cone, atan(mu)."""
        return math.atan(self.friction_coefficient)

    def width_limits(self, stroke: float) -> tuple[float, float]:
        """(min, max) contact distance [m] for a jaw of `stroke` [m]."""
        hi = stroke - self.opening_clearance if self.max_width is None else self.max_width
        return self.min_width, min(hi, stroke - self.opening_clearance)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_mapping(
        cls, data: Mapping[str, Any], *, source: str | None = None
    ) -> GraspPlannerConfig:
        """Build from a (YAML) mapping; unknown keys and bad values raise `ConfigError`."""
        if not isinstance(data, Mapping):
            raise ConfigError(f"expected a mapping, got {type(data).__name__}", source=source)
        known = {f.name for f in dataclasses.fields(cls)}
        kwargs: dict[str, Any] = {}
        for key, value in data.items():
            if key not in known:
                raise ConfigError(
                    f"unknown field; allowed: {sorted(known)}", source=source, field=str(key)
                )
            if key == "weights":
                wknown = {f.name for f in dataclasses.fields(ScoreWeights)}
                if not isinstance(value, Mapping) or not set(value) <= wknown:
                    raise ConfigError(
                        f"expected a mapping with keys from {sorted(wknown)}",
                        source=source,
                        field="weights",
                    )
                value = _with_source(lambda v=value: ScoreWeights(**v), source)
            elif key in ("depth_offsets", "preferred_approach"):
                if not isinstance(value, list | tuple):
                    raise ConfigError("expected a list of numbers", source=source, field=key)
                value = tuple(float(v) for v in value)
            kwargs[key] = value
        return _with_source(lambda: cls(**kwargs), source)

    @classmethod
    def from_yaml(cls, path: str | Path) -> GraspPlannerConfig:
        import yaml

        p = Path(path)
        try:
            data = yaml.safe_load(p.read_text())
        except OSError as e:
            raise ConfigError(f"cannot read: {e}", source=str(p)) from None
        except yaml.YAMLError as e:
            raise ConfigError(f"not valid YAML: {e}", source=str(p)) from None
        if isinstance(data, Mapping) and "grasps" in data:
            data = data["grasps"]
        return cls.from_mapping(data or {}, source=str(p))


def _with_source(make: Any, source: str | None) -> Any:
    """Call `make()`, re-raising a `ConfigError` with the file name attached."""
    try:
        return make()
    except ConfigError as e:
        if source is None or e.source is not None:
            raise
        raise ConfigError(
            str(e).removeprefix(f"{e.field}: ") if e.field else str(e), source=source, field=e.field
        ) from None
    except TypeError as e:
        raise ConfigError(str(e), source=source) from None
