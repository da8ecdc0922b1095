"""The parts' obstacle meshes, cached per assembly object."""

from __future__ import annotations

import numpy as np

from tests.assembly.factories import one_mate_doc, with_changes
from unsnap.assembly import obstruction, parse_assembly


def test_an_assembly_with_a_dead_ones_id_gets_its_own_meshes() -> None:
    """An id is unique only among live objects: an experiment's worker loads and drops
    assemblies, and a new one often gets a freed one's id (6 of 40 loads of the generated
    files, measured). Simulated here by filing one assembly's meshes under the other's
    id: the other still gets meshes of its own parts."""
    a = parse_assembly(one_mate_doc())
    b = parse_assembly(with_changes(one_mate_doc(), "parts.0.primitive.box", [0.4, 0.2, 0.1]))
    mine = obstruction.body_meshes(a)
    assert obstruction.body_meshes(a) is mine  # cached
    obstruction._BODY_CACHE[id(b)] = obstruction._BODY_CACHE[id(a)]
    theirs = obstruction.body_meshes(b)
    assert theirs is not mine
    np.testing.assert_allclose(mine["block"].extents, [0.3, 0.2, 0.1], atol=1e-9)
    np.testing.assert_allclose(theirs["block"].extents, [0.4, 0.2, 0.1], atol=1e-9)


def test_the_cache_is_bounded() -> None:
    keep = [parse_assembly(one_mate_doc()) for _ in range(obstruction.BODY_CACHE_SIZE + 2)]
    for asm in keep:
        obstruction.body_meshes(asm)
    assert len(obstruction._BODY_CACHE) == obstruction.BODY_CACHE_SIZE
