"""The materials table and material validation."""

from __future__ import annotations

import pytest

from unsnap.assembly import MATERIALS, Material, material_by_name
from unsnap.errors import ConfigError


def test_table_has_the_five_materials_with_plausible_values() -> None:
    assert set(MATERIALS) == {"PP", "ABS", "PC/ABS", "POM", "spring steel"}
    for m in MATERIALS.values():
        assert 0.5e9 < m.youngs_modulus < 3e11
        assert 0.001 < m.permissible_strain < 0.1
        assert 0.0 < m.friction < 1.0
    # the material's own damping: PP (glass transition near 0 C) is the lossiest, the
    # glassy ABS blends and steel far less
    loss = {k: m.loss_factor for k, m in MATERIALS.items()}
    assert loss["spring steel"] < 0.01 < loss["ABS"] <= loss["POM"] < loss["PP"] < 0.2
    # the plastics are far more compliant and far more stretchable than spring steel
    steel = MATERIALS["spring steel"]
    assert all(
        m.youngs_modulus < steel.youngs_modulus / 50
        for k, m in MATERIALS.items()
        if k != "spring steel"
    )
    assert all(
        m.permissible_strain > steel.permissible_strain
        for k, m in MATERIALS.items()
        if k != "spring steel"
    )


def test_lookup_is_case_insensitive_and_unknown_names_list_the_known() -> None:
    assert material_by_name("pp") is MATERIALS["PP"]
    assert material_by_name(" Spring Steel ") is MATERIALS["spring steel"]
    with pytest.raises(
        ConfigError, match="known materials: PP, ABS, PC/ABS, POM, spring steel"
    ) as info:
        material_by_name("nylon", source="a.yaml", field="mates[0].material")
    assert str(info.value).startswith("a.yaml: mates[0].material: ")


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"youngs_modulus": 0.0}, "material.E"),
        ({"permissible_strain": 1.2}, "material.permissible_strain"),
        ({"friction": -0.1}, "material.friction"),
        ({"loss_factor": 1.0}, "material.loss_factor"),
        ({"loss_factor": float("nan")}, "material.loss_factor"),
    ],
)
def test_material_checks_its_values(kw: dict[str, float], field: str) -> None:
    base: dict[str, float] = {"youngs_modulus": 1e9, "permissible_strain": 0.05, "friction": 0.3}
    base.update(kw)
    with pytest.raises(ConfigError) as info:
        Material("x", **base)
    assert info.value.field == field
