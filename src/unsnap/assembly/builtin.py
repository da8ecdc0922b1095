"""The built-in condenser unit: where its file is, loading it, and exporting it with meshes."""

from __future__ import annotations

import functools
from importlib import resources
from pathlib import Path

import yaml

from unsnap.assembly.loader import load_assembly
from unsnap.assembly.model import Assembly

BUILTIN_NAME = "condenser_unit"


def builtin_path() -> Path:
    """Path of the shipped `condenser_unit.yaml`."""
    return Path(str(resources.files("unsnap.assembly") / "data" / f"{BUILTIN_NAME}.yaml"))


@functools.lru_cache(maxsize=1)
def load_builtin() -> Assembly:
    """The built-in condenser unit (meshes generated on first use, then cached; treat the
    returned object and its meshes as read-only)."""
    return load_assembly(builtin_path())


def load_assembly_or_builtin(path: str | Path | None) -> Assembly:
    """The assembly file at `path`, or the built-in condenser unit for None (what every
    command's `--assembly` option means)."""
    return load_builtin() if path is None else load_assembly(path)


def export_assembly(assembly: Assembly, folder: str | Path, *, mesh_format: str = "stl") -> Path:
    """Write `assembly` as a YAML file that references mesh files (one per part, in
    `folder`), for tools that want files: returns the YAML's path.

    Mates and poses are copied from the source file when there is one."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    if assembly.source is None:
        raise ValueError("export_assembly needs an assembly loaded from a file")
    doc = yaml.safe_load(Path(assembly.source).read_text())
    for spec in doc["parts"]:
        part = assembly.part(spec["name"])
        fname = f"{part.name}.{mesh_format}"
        part.mesh.export(out / fname)
        for key in ("generator", "primitive"):
            spec.pop(key, None)
        spec["mesh"] = fname
    path = out / f"{assembly.name}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path
