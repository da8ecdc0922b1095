"""Solid geometry of a cantilever snap-fit, built from its mate so mesh and mechanics agree.

On the hook part: a tongue (the beam, L long plus the lip, h thick, b wide) freed from the
surrounding plate by a U-shaped slot, with a lip on its -d face whose return face is inclined
at alpha' and whose lead-in face is inclined at alpha. On the catch part: a window through the
wall whose front edge is the catch. Coordinates along the beam: a = distance from the root
along -s; c = height above the tongue's -d face, toward -d. The lip's return face meets the
catch part's surface (at c = gap) at a = L, so L is the lever arm of the catch's reaction.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh
from numpy.typing import NDArray

from unsnap.assembly.model import SnapFitMate

F64 = NDArray[np.float64]

SLOT_WIDTH = 0.0015
"""Width of the U-shaped slot that frees the tongue from its plate [m]."""
LIP_LAND = 0.001
"""Length of the lip's flat crest between the return and lead-in faces [m]."""
WINDOW_CLEARANCE = 0.0003
"""Play between the lip and the catch window in the assembled state [m]."""
WINDOW_SIDE_PLAY = 0.002
"""Play the catch window leaves the lip along s x d, each way [m] (also the side stop of
the snap-fit force law)."""
_OVERLAP = 0.0002  # solids overlap this much so the boolean union is one piece


def _frame(mate: SnapFitMate) -> tuple[F64, F64, F64, F64]:
    T = mate.T_part_root
    return T[:3, 3], T[:3, 0], T[:3, 1], T[:3, 2]


def _box(
    mate: SnapFitMate, a: tuple[float, float], c: tuple[float, float], w: tuple[float, float]
) -> trimesh.Trimesh:
    """An axis-aligned box in (a, c, w) beam coordinates, in the hook part's frame.

    c here is measured from the beam's mid-plane toward -d (the lip side)."""
    r, s, d, wax = _frame(mate)
    corners = [r - ai * s - ci * d + wi * wax for ai in a for ci in c for wi in w]
    return trimesh.convex.convex_hull(np.array(corners))


def lip_profile(mate: SnapFitMate, gap: float) -> list[tuple[float, float]]:
    """(a, c) corners of the lip's cross-section [m], c from the tongue's -d face.

    Return face from (L - gap cot alpha', 0) to the crest at height gap + y; flat land;
    lead-in face down at alpha back to c = 0."""
    L, y = mate.length, mate.undercut
    top = gap + y
    a0 = L - gap / math.tan(mate.return_angle)
    a1 = L + y / math.tan(mate.return_angle)
    a2 = a1 + LIP_LAND
    a3 = a2 + top / math.tan(mate.entry_angle)
    return [(a0, 0.0), (a1, top), (a2, top), (a3, 0.0)]


def tongue_length(mate: SnapFitMate, gap: float) -> float:
    """Length of the tongue from the root to its free end [m]."""
    return lip_profile(mate, gap)[-1][0] + 0.0005


def hook_solids(
    mate: SnapFitMate, gap: float
) -> tuple[trimesh.Trimesh, trimesh.Trimesh, trimesh.Trimesh]:
    """(slot cutter, tongue, lip) in the hook part's frame.

    Cut the cutter from the plate, then add the tongue and the lip."""
    h, b = mate.thickness, mate.width
    Lt = tongue_length(mate, gap)
    cutter = _box(
        mate,
        (0.0, Lt + SLOT_WIDTH),
        (-h / 2 - 0.002, h / 2 + 0.002),
        (-b / 2 - SLOT_WIDTH, b / 2 + SLOT_WIDTH),
    )
    tongue = _box(mate, (-_OVERLAP, Lt), (-h / 2, h / 2), (-b / 2, b / 2))
    r, s, d, wax = _frame(mate)
    pts = []
    for a, c in lip_profile(mate, gap):
        for wi in (-b / 2, b / 2):
            cc = h / 2 + (c if c > 0 else -_OVERLAP)
            pts.append(r - a * s - cc * d + wi * wax)
    lip = trimesh.convex.convex_hull(np.array(pts))
    return cutter, tongue, lip


def catch_window(
    mate: SnapFitMate, gap: float, depth: float = 0.02, side_clearance: float = WINDOW_SIDE_PLAY
) -> trimesh.Trimesh:
    """The window to cut through the catch part's wall, in the *hook part's* frame.

    Its front edge (toward +s) sits WINDOW_CLEARANCE ahead of the return face's contact
    line, so the lip rests against it; it runs past the lip's end, is wider than the lip by
    `side_clearance` on each side (so the lip can also move along s x d) and reaches
    `depth` [m] beyond the tongue toward -d, through any wall thinner than that."""
    h, b = mate.thickness, mate.width
    prof = lip_profile(mate, gap)
    a_front = mate.length - WINDOW_CLEARANCE
    a_back = prof[-1][0] + 0.002
    c0 = h / 2 + 0.5 * gap
    c1 = h / 2 + gap + depth
    return _box(
        mate, (a_front, a_back), (c0, c1), (-b / 2 - side_clearance, b / 2 + side_clearance)
    )


def engagement_box(mate: SnapFitMate, margin: float = 0.005) -> tuple[F64, F64]:
    """(T_part_box (4, 4), extents (3,)) of the region where hook and catch touch by design,
    in the hook part's frame: tongue, slot, lip and the catch's window, plus `margin` [m].

    Collision checks along a disassembly path leave this region out: contacts there are the
    snap-fit itself, not an obstruction."""
    Lt = tongue_length(mate, 0.003) + SLOT_WIDTH + 0.002
    h = mate.thickness
    a_lo, a_hi = 0.0, Lt
    c_lo, c_hi = -h / 2, h / 2 + mate.undercut + 0.004
    r, s, d, _ = _frame(mate)
    T = np.array(mate.T_part_root, dtype=float).copy()
    T[:3, 3] = r - 0.5 * (a_lo + a_hi) * s - 0.5 * (c_lo + c_hi) * d
    ext = np.array(
        [
            a_hi - a_lo + 2 * margin,
            c_hi - c_lo + 2 * margin,
            mate.width + 2 * SLOT_WIDTH + 0.004 + 2 * margin,
        ]
    )
    return T, ext
