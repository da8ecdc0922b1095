"""The assembly model: rigid parts, poses and snap-fit mates; YAML loading and validation;
the built-in condenser unit."""

from unsnap.assembly.builtin import builtin_path, export_assembly, load_builtin
from unsnap.assembly.loader import AssemblyMeshError, load_assembly, parse_assembly
from unsnap.assembly.materials import MATERIALS, Material, material_by_name
from unsnap.assembly.model import Assembly, LateralMode, Part, RootCompliance, SnapFitMate

__all__ = [
    "MATERIALS",
    "Assembly",
    "AssemblyMeshError",
    "LateralMode",
    "Material",
    "Part",
    "RootCompliance",
    "SnapFitMate",
    "builtin_path",
    "export_assembly",
    "load_assembly",
    "load_builtin",
    "material_by_name",
    "parse_assembly",
]
