"""Generated curved test parts for grasp planning and its benchmarks: an ellipsoid, a torus
and smooth random blobs, closed meshes of a few thousand faces sized to the Hand-E's 50 mm
stroke. Lengths [m]; built by code, nothing is downloaded."""

from __future__ import annotations

import numpy as np
import trimesh


def ellipsoid(
    extents: tuple[float, float, float] = (0.040, 0.032, 0.026), *, subdivisions: int = 4
) -> trimesh.Trimesh:
    """An ellipsoid of full `extents` [m], an icosphere stretched (5120 faces at 4)."""
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    m.apply_scale(0.5 * np.asarray(extents, float))
    return m


def torus(major: float = 0.013, minor: float = 0.007, *, sections: int = 64) -> trimesh.Trimesh:
    """A ring about z: tube centre-line radius `major`, tube radius `minor` [m]."""
    return trimesh.creation.torus(
        major, minor, major_sections=sections, minor_sections=sections // 2
    )


def blob(
    seed: int = 0,
    *,
    size: float = 0.040,
    lobes: int = 6,
    bumpiness: float = 0.12,
    noise: float = 1e-4,
    subdivisions: int = 4,
) -> trimesh.Trimesh:
    """A smooth random star-shaped body (an icosphere whose radius varies with a few random
    low-order lobes, plus scan-like vertex noise of `noise` [m]), scaled so that its
    largest extent is `size` [m]. Non-convex where two lobes meet."""
    rng = np.random.default_rng(seed)
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    v = np.asarray(m.vertices, float)
    r = np.ones(len(v))
    for _ in range(lobes):
        k = rng.normal(size=3)
        k /= np.linalg.norm(k)
        order = int(rng.integers(1, 4))
        r += (
            bumpiness
            * rng.normal()
            * np.cos(order * np.arccos(np.clip(v @ k, -1.0, 1.0)) + 6.0 * rng.random())
        )
    v = v * r[:, None]
    v *= size / float(np.ptp(v, axis=0).max())
    v += rng.normal(scale=noise, size=v.shape)
    return trimesh.Trimesh(v, m.faces, process=True)


def curved_shapes() -> dict[str, trimesh.Trimesh]:
    """The benchmark's and tests' set of curved parts by name."""
    return {
        "ellipsoid 40x32x26": ellipsoid(),
        "torus 40x14": torus(),
        "blob 0": blob(0),
        "blob 1": blob(1),
        "blob 2": blob(2),
    }
