"""Load and validate an assembly file (YAML) into an `Assembly`.

Every problem raises `ConfigError` (or `AssemblyMeshError`, which is both a `ConfigError`
and a `MeshError`) whose message starts with the file and the field, e.g.
``cover.yaml: mates[2].beam.length: -0.01 m is outside the allowed range (0, inf) m``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
import yaml
from pydantic import ValidationError

from unsnap.assembly.generators import GeneratorContext, get_generator
from unsnap.assembly.materials import DEFAULT_LOSS_FACTOR, Material, material_by_name
from unsnap.assembly.model import Assembly, Part, RootCompliance, SnapFitMate
from unsnap.assembly.schema import AssemblySpec, MaterialSpec, MateSpec, PartSpec, PrimitiveSpec
from unsnap.errors import ConfigError, MeshError, check_range
from unsnap.geometry.se3 import pose_to_transform, transform_inverse

ORTHOGONALITY_TOLERANCE = 1e-3
"""Largest |cos| allowed between a mate's separation and deflection axes."""


class AssemblyMeshError(ConfigError, MeshError):
    """A part's mesh is missing, unreadable, empty or not watertight where it must be."""


def load_assembly(path: str | Path) -> Assembly:
    """Read, validate and build the assembly in the YAML file at `path`.

    Mesh paths in the file are relative to the file's folder."""
    path = Path(path)
    src = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError("no such assembly file", source=src) from None
    except OSError as e:
        raise ConfigError(f"cannot read the assembly file: {e}", source=src) from None
    except UnicodeDecodeError as e:
        raise ConfigError(
            f"not a UTF-8 text file (byte {e.start} is {e.object[e.start : e.start + 1]!r})",
            source=src,
        ) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ConfigError(f"not valid YAML: {e}", source=src) from None
    return parse_assembly(data, source=src, base_dir=path.parent)


def parse_assembly(
    data: Any, *, source: str = "<assembly>", base_dir: str | Path = "."
) -> Assembly:
    """Validate a parsed assembly document (a mapping) and build the `Assembly`."""
    if not isinstance(data, Mapping):
        raise ConfigError("expected a mapping with name, target, parts and mates", source=source)
    try:
        spec = AssemblySpec.model_validate(data)
    except ValidationError as e:
        raise _from_pydantic(e, source) from None
    return _build(spec, source, Path(base_dir))


def _loc(loc: tuple[Any, ...]) -> str:
    out = ""
    for item in loc:
        if isinstance(item, int):
            out += f"[{item}]"
        else:
            out += ("." if out else "") + str(item)
    return out


def _from_pydantic(err: ValidationError, source: str) -> ConfigError:
    first = err.errors()[0]
    loc = tuple(
        x for x in first["loc"] if not (isinstance(x, str) and x in ("str", "MaterialSpec"))
    )
    kind = first["type"]
    if kind == "missing":
        msg = "required field is missing"
    elif kind == "extra_forbidden":
        msg = "unknown field (not part of the assembly format)"
    else:
        msg = f"{first['msg']} (got {first.get('input')!r})"
    more = len(err.errors()) - 1
    if more:
        msg += f" (and {more} more problem{'s' if more > 1 else ''})"
    return ConfigError(msg, source=source, field=_loc(loc))


def _positive(v: float, *, field: str, unit: str, source: str) -> float:
    """A finite number > 0, or ConfigError naming the range (0, inf)."""
    return check_range(
        v,
        field=field,
        low=0.0,
        high=math.inf,
        low_inclusive=False,
        high_inclusive=False,
        unit=unit,
        source=source,
    )


def _unit_vector(v: tuple[float, float, float], *, source: str, field: str) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    n = float(np.linalg.norm(a))
    if not math.isfinite(n) or n < 1e-9:
        raise ConfigError(
            f"must be a non-zero, finite vector, got {list(v)}", source=source, field=field
        )
    return a / n


def _material(spec: str | MaterialSpec, *, source: str, field: str) -> Material:
    if isinstance(spec, str):
        return material_by_name(spec, source=source, field=field)
    base = material_by_name(spec.base, source=source, field=f"{field}.base") if spec.base else None
    values: dict[str, float] = {}
    for key, attr in (
        ("E", "youngs_modulus"),
        ("permissible_strain", "permissible_strain"),
        ("friction", "friction"),
    ):
        v = getattr(spec, key)
        if v is None:
            if base is None:
                raise ConfigError(
                    "a material by value needs E, permissible_strain and friction (or a base material)",
                    source=source,
                    field=f"{field}.{key}",
                )
            v = getattr(base, attr)
        values[attr] = float(v)
    _positive(values["youngs_modulus"], field=f"{field}.E", unit="Pa", source=source)
    check_range(
        values["permissible_strain"],
        field=f"{field}.permissible_strain",
        low=0,
        high=1,
        low_inclusive=False,
        high_inclusive=False,
        source=source,
    )
    check_range(values["friction"], field=f"{field}.friction", low=0, high=10, source=source)
    # optional: a base material's, else a glassy engineering thermoplastic's
    loss = spec.loss_factor
    if loss is None:
        loss = base.loss_factor if base is not None else DEFAULT_LOSS_FACTOR
    check_range(
        float(loss),
        field=f"{field}.loss_factor",
        low=0,
        high=1,
        high_inclusive=False,
        source=source,
    )
    values["loss_factor"] = float(loss)
    name = spec.name or (f"{base.name} (modified)" if base else "custom")
    return Material(name, **values)


def _mate(spec: MateSpec, i: int, part_names: set[str], source: str) -> SnapFitMate:
    f = f"mates[{i}]"
    for key in ("hook_part", "catch_part"):
        name = getattr(spec, key)
        if name not in part_names:
            raise ConfigError(
                f"unknown part {name!r}; parts: {sorted(part_names)}",
                source=source,
                field=f"{f}.{key}",
            )
    if spec.hook_part == spec.catch_part:
        raise ConfigError(
            "hook_part and catch_part must be different parts",
            source=source,
            field=f"{f}.catch_part",
        )

    def length(v: float, name: str) -> float:
        return _positive(v, field=f"{f}.{name}", unit="m", source=source)

    def angle(v: float, name: str) -> float:
        return check_range(
            v,
            field=f"{f}.{name}",
            low=0.0,
            high=90.0,
            low_inclusive=False,
            high_inclusive=False,
            unit="deg",
            source=source,
        )

    L = length(spec.beam.length, "beam.length")
    h = length(spec.beam.thickness, "beam.thickness")
    b = length(spec.beam.width, "beam.width")
    y = length(spec.undercut, "undercut")
    if y >= L:
        raise ConfigError(
            f"undercut {y:g} m must be smaller than the beam length {L:g} m",
            source=source,
            field=f"{f}.undercut",
        )
    alpha = angle(spec.entry_angle_deg, "entry_angle_deg")
    alpha_r = angle(spec.return_angle_deg, "return_angle_deg")
    ks = {}
    for key, unit in (("k_t", "N/m"), ("k_a", "N/m"), ("k_r", "N m/rad")):
        v = getattr(spec.root_compliance, key)
        ks[key] = check_range(
            v,
            field=f"{f}.root_compliance.{key}",
            low=0.0,
            low_inclusive=False,
            unit=unit,
            source=source,
        )
    s = _unit_vector(spec.root.separation_axis, source=source, field=f"{f}.root.separation_axis")
    d = _unit_vector(spec.root.deflection_axis, source=source, field=f"{f}.root.deflection_axis")
    c = float(s @ d)
    if abs(c) > ORTHOGONALITY_TOLERANCE:
        raise ConfigError(
            f"must be perpendicular to the separation axis (|cos| = {abs(c):.3g}, allowed <= {ORTHOGONALITY_TOLERANCE:g})",
            source=source,
            field=f"{f}.root.deflection_axis",
        )
    d = d - c * s
    d /= np.linalg.norm(d)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = s, d, np.cross(s, d)
    T[:3, 3] = np.asarray(spec.root.position, dtype=float)
    if not np.all(np.isfinite(T)):
        raise ConfigError("must be finite", source=source, field=f"{f}.root.position")
    return SnapFitMate(
        name=spec.name,
        hook_part=spec.hook_part,
        catch_part=spec.catch_part,
        T_part_root=T,
        length=L,
        thickness=h,
        width=b,
        undercut=y,
        entry_angle=math.radians(alpha),
        return_angle=math.radians(alpha_r),
        material=_material(spec.material, source=source, field=f"{f}.material"),
        root=RootCompliance(**ks),
        lateral=spec.lateral,
        kind=spec.kind,
    )


def _pose(spec: PartSpec, i: int, source: str) -> np.ndarray:
    q = np.asarray(spec.pose.quat, dtype=float)
    n = float(np.linalg.norm(q))
    if not math.isfinite(n) or abs(n - 1.0) > 1e-3:
        raise ConfigError(
            f"must be a unit quaternion (w, x, y, z), got norm {n:.6g}",
            source=source,
            field=f"parts[{i}].pose.quat",
        )
    return pose_to_transform(spec.pose.position, q / n)


def _primitive_mesh(prim: PrimitiveSpec, i: int, source: str) -> trimesh.Trimesh:
    f = f"parts[{i}].primitive"
    if prim.box is not None and prim.cylinder is None:
        ext = [_positive(v, field=f"{f}.box", unit="m", source=source) for v in prim.box]
        return trimesh.creation.box(extents=ext)
    if prim.cylinder is not None and prim.box is None:
        cyl = prim.cylinder
        r = _positive(cyl.radius, field=f"{f}.cylinder.radius", unit="m", source=source)
        hgt = _positive(cyl.height, field=f"{f}.cylinder.height", unit="m", source=source)
        return trimesh.creation.cylinder(radius=r, height=hgt, sections=48)
    raise ConfigError("give exactly one of box or cylinder", source=source, field=f)


def read_mesh_file(
    path: str | Path, *, source: str | None = None, field: str | None = None
) -> trimesh.Trimesh:
    """The triangle mesh in the file `path` (.stl, .obj, .ply, ...), or `AssemblyMeshError`
    naming the file (and `source`/`field` when given): missing, unreadable, or no triangles."""
    path = Path(path)
    if not path.is_file():
        raise AssemblyMeshError(
            f"mesh file {str(path)!r} does not exist", source=source, field=field
        )
    try:
        loaded = trimesh.load(path, force="mesh")
    except Exception as e:  # trimesh raises many kinds for unreadable files
        raise AssemblyMeshError(
            f"cannot read mesh file {str(path)!r}: {e}", source=source, field=field
        ) from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        # trimesh reads an empty, text or garbage file as a mesh without faces
        raise AssemblyMeshError(
            f"mesh file {str(path)!r} holds no triangle mesh (empty, or not a mesh file)",
            source=source,
            field=field,
        )
    return loaded


def _file_mesh(mesh_path: str, i: int, source: str, base_dir: Path) -> trimesh.Trimesh:
    path = Path(mesh_path)
    if not path.is_absolute():
        path = base_dir / path
    return read_mesh_file(path, source=source, field=f"parts[{i}].mesh")


def _part_mesh(
    spec: PartSpec, i: int, source: str, base_dir: Path, ctx: GeneratorContext
) -> tuple[trimesh.Trimesh, str]:
    given = [k for k in ("mesh", "primitive", "generator") if getattr(spec, k) is not None]
    if len(given) != 1:
        raise ConfigError(
            f"give exactly one of mesh, primitive or generator (got {given or 'none'})",
            source=source,
            field=f"parts[{i}]",
        )
    if spec.mesh is not None:
        mesh, where = _file_mesh(spec.mesh, i, source, base_dir), str(spec.mesh)
    elif spec.primitive is not None:
        mesh, where = _primitive_mesh(spec.primitive, i, source), "primitive"
    elif spec.generator is not None:
        gen_spec = spec.generator
        f = f"parts[{i}].generator"
        try:
            gen = get_generator(gen_spec.name)
        except KeyError as e:
            raise ConfigError(str(e.args[0]), source=source, field=f"{f}.name") from None
        try:
            mesh = gen(gen_spec.params, ctx)
        except ConfigError as e:
            raise ConfigError(
                str(e).split(": ", 1)[-1],
                source=source,
                field=f"parts[{i}].{e.field or 'generator'}",
            ) from None
        where = f"generator {gen_spec.name}"
    else:  # unreachable: exactly one was given
        raise ConfigError(
            "give exactly one of mesh, primitive or generator", source=source, field=f"parts[{i}]"
        )
    f = f"parts[{i}]"
    if len(mesh.faces) == 0:
        raise AssemblyMeshError(f"the mesh ({where}) has no faces", source=source, field=f)
    if spec.watertight and not mesh.is_watertight:
        raise AssemblyMeshError(
            f"the mesh ({where}) is not watertight; the part needs a closed surface "
            "(fix the mesh, or set watertight: false if it is only for display)",
            source=source,
            field=f"{f}.mesh" if spec.mesh is not None else f,
        )
    return mesh, where


def _build(spec: AssemblySpec, source: str, base_dir: Path) -> Assembly:
    if not spec.parts:
        raise ConfigError("an assembly needs at least one part", source=source, field="parts")
    names: set[str] = set()
    for i, p in enumerate(spec.parts):
        if p.name in names:
            raise ConfigError(
                f"duplicate part name {p.name!r}", source=source, field=f"parts[{i}].name"
            )
        names.add(p.name)
        _positive(p.mass, field=f"parts[{i}].mass", unit="kg", source=source)
    if spec.target not in names:
        raise ConfigError(
            f"unknown part {spec.target!r}; parts: {sorted(names)}", source=source, field="target"
        )
    mates = []
    mate_names: set[str] = set()
    for i, m in enumerate(spec.mates):
        if m.name in mate_names:
            raise ConfigError(
                f"duplicate mate name {m.name!r}", source=source, field=f"mates[{i}].name"
            )
        mate_names.add(m.name)
        mates.append(_mate(m, i, names, source))
    poses = {p.name: _pose(p, i, source) for i, p in enumerate(spec.parts)}
    parts: dict[str, Part] = {}
    for i, p in enumerate(spec.parts):
        T_this_world = transform_inverse(poses[p.name])
        ctx = GeneratorContext(
            part=p.name,
            hooks=tuple(m for m in mates if m.hook_part == p.name),
            catches=tuple(
                (m, T_this_world @ poses[m.hook_part]) for m in mates if m.catch_part == p.name
            ),
        )
        mesh, where = _part_mesh(p, i, source, base_dir, ctx)
        parts[p.name] = Part(
            name=p.name, mesh=mesh, mass=float(p.mass), T_world_part=poses[p.name], source=where
        )
    return Assembly(
        name=spec.name, parts=parts, mates=tuple(mates), target=spec.target, source=source
    )
