"""Property tests of the assembly loader: any file bytes and any broken assembly document
(a field replaced by any value, dropped, or an unknown one added) give an `Assembly` or a
`ConfigError` naming the file, never another exception."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from hypothesis import given
from hypothesis import strategies as st

from tests.assembly.factories import one_mate_doc
from tests.fuzz import PROPERTY_SETTINGS, broken
from unsnap.assembly import Assembly, load_assembly, parse_assembly
from unsnap.errors import ConfigError

SOURCE = "fuzz.yaml"


def _check(result: Assembly) -> None:
    assert result.target in result.parts
    for part in result.parts.values():
        assert np.isfinite(part.T_world_part).all() and len(part.mesh.faces) > 0


@PROPERTY_SETTINGS
@given(data=st.binary(max_size=400))
def test_any_bytes_give_an_assembly_or_a_config_error(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("asm") / "cover.yaml"
    path.write_bytes(data)
    try:
        _check(load_assembly(path))
    except ConfigError as e:
        assert str(path) in str(e), e


def test_an_assembly_file_that_is_not_utf8_names_the_file(tmp_path):
    path = tmp_path / "cover.yaml"
    path.write_bytes(b"name: \xff\n")
    try:
        load_assembly(path)
    except ConfigError as e:
        assert str(path) in str(e) and "UTF-8" in str(e), e
    else:
        raise AssertionError("a file that is not UTF-8 was read")


@PROPERTY_SETTINGS
@given(doc=broken(one_mate_doc()))
def test_a_broken_document_gives_an_assembly_or_a_config_error(doc):
    try:
        _check(parse_assembly(doc, source=SOURCE))
    except ConfigError as e:
        assert str(e).startswith(f"{SOURCE}: "), e


@PROPERTY_SETTINGS
@given(doc=broken(one_mate_doc()))
def test_a_broken_document_through_a_yaml_file_gives_an_assembly_or_a_config_error(
    tmp_path_factory, doc
):
    path: Path = tmp_path_factory.mktemp("asm") / "cover.yaml"
    path.write_text(yaml.safe_dump(doc, allow_unicode=True), encoding="utf-8")
    try:
        _check(load_assembly(path))
    except ConfigError as e:
        assert str(path) in str(e), e


@PROPERTY_SETTINGS
@given(
    data=st.one_of(
        st.binary(max_size=300),
        st.sampled_from(
            [
                b"solid x\nendsolid x\n",
                b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",  # one open triangle
                b"v 0 0 0\nv nan 0 0\nv 0 1e400 0\nf 1 2 3\n",
                b"ply\nformat ascii 1.0\nelement vertex 1\nend_header\n",
            ]
        ),
    ),
    suffix=st.sampled_from([".stl", ".obj", ".ply", ".off", ".glb", ".txt"]),
    watertight=st.booleans(),
)
def test_any_mesh_file_gives_an_assembly_or_a_mesh_error_naming_it(
    tmp_path_factory, data, suffix, watertight
):
    folder = tmp_path_factory.mktemp("asm")
    (folder / f"plate{suffix}").write_bytes(data)
    doc = one_mate_doc()
    plate = doc["parts"][1]
    del plate["primitive"]
    plate["mesh"] = f"plate{suffix}"
    plate["watertight"] = watertight
    try:
        _check(parse_assembly(doc, source=SOURCE, base_dir=folder))
    except ConfigError as e:
        assert str(e).startswith(f"{SOURCE}: parts[1]"), e
        assert f"plate{suffix}" in str(e) or "mesh" in str(e), e
