"""Meshes made in code, by name, so an assembly file can ship without mesh files.

A generator is a function (params, context) -> trimesh.Trimesh in the part's own frame. The
context hands it the mates that put a hook on this part and those whose catch is on it, so
hooks, windows and slots are cut where the mates say they are.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import trimesh
from numpy.typing import NDArray

from unsnap.assembly.model import SnapFitMate

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class GeneratorContext:
    """What a generator may know about the assembly.

    hooks: mates whose hook is on this part (frames in this part's frame).
    catches: (mate, T_this_hookpart) for mates whose catch is on this part; the transform
        maps the hook part's frame to this part's frame at the assembled pose.
    """

    part: str
    hooks: tuple[SnapFitMate, ...] = ()
    catches: tuple[tuple[SnapFitMate, F64], ...] = field(default_factory=tuple)


Generator = Callable[[Mapping[str, Any], GeneratorContext], trimesh.Trimesh]

_REGISTRY: dict[str, Generator] = {}


def register(name: str) -> Callable[[Generator], Generator]:
    """Decorator: make a generator available to assembly files as `generator: {name: ...}`."""

    def deco(fn: Generator) -> Generator:
        _REGISTRY[name] = fn
        return fn

    return deco


@functools.cache
def _register_builtins() -> None:
    """Register the built-in geometry's generators (the condenser unit, small products),
    once. Those modules list theirs in `GENERATORS` and import nothing from this one at run
    time, so the registry and its generators form no import circle."""
    from unsnap.assembly import condenser, products

    for module in (condenser, products):
        _REGISTRY.update(module.GENERATORS)


def get_generator(name: str) -> Generator:
    """The generator registered under `name`; KeyError names the known ones."""
    _register_builtins()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(
            f"unknown generator {name!r}; known generators: {', '.join(sorted(_REGISTRY))}"
        ) from None


def known_generators() -> list[str]:
    _register_builtins()
    return sorted(_REGISTRY)
