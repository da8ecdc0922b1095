"""Rotations as a trainer wants them: the continuous 6D representation (Zhou et al. 2019) and
batched slerp, on top of `scipy.spatial.transform.Rotation`.

6D here is the first two COLUMNS of R, `[R[:, 0], R[:, 1]]` (the paper's convention; the
images of the frame's x and y axes). pytorch3d's `matrix_to_rotation_6d`, which robomimic's
runtime conversion uses, takes the first two ROWS instead: transpose R to go between them.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def rot6d_from_matrix(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 6): the first two columns of each R, column 0 first."""
    R = np.asarray(R, dtype=np.float64)
    # A rotation's entries are within [-1, 1]; a product of rotations can round to 1 + 1e-15,
    # which a loader that checks the range (robomimic's get_dataset_info.py) refuses.
    return np.clip(np.concatenate([R[..., :, 0], R[..., :, 1]], axis=-1), -1.0, 1.0)


def matrix_from_rot6d(d6: np.ndarray) -> np.ndarray:
    """(..., 6) -> (..., 3, 3) rotation matrices by Gram-Schmidt (the inverse of
    `rot6d_from_matrix` on rotations; any 6D with non-parallel halves gives a rotation)."""
    d6 = np.asarray(d6, dtype=np.float64)
    a1, a2 = d6[..., :3], d6[..., 3:]
    b1 = a1 / np.linalg.norm(a1, axis=-1, keepdims=True)
    b2 = a2 - np.sum(b1 * a2, axis=-1, keepdims=True) * b1
    b2 = b2 / np.linalg.norm(b2, axis=-1, keepdims=True)
    b3 = np.cross(b1, b2)
    return np.stack([b1, b2, b3], axis=-1)


def slerp_matrices(Ra: np.ndarray, Rb: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotations a fraction `s` (n,) of the way from each `Ra` to `Rb` along the
    shortest arc."""
    if len(s) == 0:
        return np.zeros((0, 3, 3))
    ra = Rotation.from_matrix(Ra)
    rel = ra.inv() * Rotation.from_matrix(Rb)
    return (ra * Rotation.from_rotvec(rel.as_rotvec() * np.asarray(s)[:, None])).as_matrix()


def slerp_quats(qa: np.ndarray, qb: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(n, 4) unit quaternions w, x, y, z a fraction `s` (n,) of the way from `qa` to `qb`."""
    if len(s) == 0:
        return np.zeros((0, 4))
    Ra = Rotation.from_quat(qa, scalar_first=True).as_matrix()
    Rb = Rotation.from_quat(qb, scalar_first=True).as_matrix()
    return Rotation.from_matrix(slerp_matrices(Ra, Rb, s)).as_quat(scalar_first=True)
