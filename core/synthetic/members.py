"""Cross-sections of the members: where a point on a member's outer surface lies.

Each member of a truth lattice is a straight bar of an angle, box or tube
section (widths, depths and profiles from the per-member meta that
:func:`.tower.build_tower` writes, or class defaults for a truth read from a
file).  :func:`member_geometry` gives every member's axis and section frame;
:func:`profile_uv` maps perimeter positions to section coordinates.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..lattice import Lattice
from .tower import STRUCTURAL_CLASSES

#: Fallback member sizes when a truth lattice carries no per-member meta (e.g. read from a file).
DEFAULT_WIDTH = {"leg": 0.10, "diagonal": 0.06, "horizontal": 0.07, "plan": 0.05, "other": 0.06, "": 0.06}

#: Profile codes: 0 angle, 1 box, 2 round.
PROFILE_CODE = {"angle": 0, "box": 1, "round": 2}


class MemberGeometry(NamedTuple):
    """Per-member arrays (one row per truth edge)."""

    a: np.ndarray  # (k, 3) start
    d: np.ndarray  # (k, 3) end - start
    length: np.ndarray  # (k,)
    width: np.ndarray  # (k,) outer width of the section
    depth: np.ndarray  # (k,) outer depth (boxes)
    prof: np.ndarray  # (k,) profile code
    u: np.ndarray  # (k, 3) unit, across the member
    v: np.ndarray  # (k, 3) unit, axis x u


def member_geometry(truth: Lattice) -> MemberGeometry:
    """Per-edge start, direction, length, width, depth, profile code and (u, v) frame."""
    k = truth.n_edges
    a = truth.nodes[truth.edges[:, 0]]
    b = truth.nodes[truth.edges[:, 1]]
    off = (truth.meta or {}).get("member_end_offset")
    if off is not None and len(off) == k:  # axes standing off the line between their joints (see .crossings)
        off = np.asarray(off, dtype=np.float64).reshape(k, 2, 3)
        if off.any():
            a, b = a + off[:, 0], b + off[:, 1]
    d = b - a
    length = np.sqrt((d * d).sum(axis=1))
    axis = d / np.maximum(length, 1e-12)[:, None]
    meta = truth.meta or {}
    cls = list(truth.edge_class)
    if len(meta.get("member_width", ())) == k:
        width = np.asarray(meta["member_width"], dtype=np.float64)
        depth = np.asarray(meta.get("member_depth", width), dtype=np.float64)
        prof = np.array([PROFILE_CODE.get(p, 1) for p in meta.get("member_profile", ["box"] * k)])
        hint = np.asarray(meta.get("member_uhint", np.zeros((k, 3))), dtype=np.float64).reshape(k, 3)
    else:
        width = np.array([DEFAULT_WIDTH.get(c, 0.06) for c in cls])
        depth = width.copy()
        prof = np.array([0 if c in STRUCTURAL_CLASSES else 2 for c in cls])
        hint = np.zeros((k, 3))
    # u: the hint made perpendicular to the axis, else a horizontal (or x) reference
    ref = np.where((np.abs(axis[:, 2]) < 0.9)[:, None], np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
    ref = np.where((np.abs(hint).sum(axis=1) > 0)[:, None], hint, ref)
    u = ref - (ref * axis).sum(axis=1)[:, None] * axis
    u /= np.maximum(np.linalg.norm(u, axis=1), 1e-12)[:, None]
    v = np.cross(axis, u)
    return MemberGeometry(a, d, length, width, depth, prof, u, v)


def profile_uv(s: np.ndarray, code: int, w: np.ndarray, dd: np.ndarray):
    """Section coordinates (pu, pv) of perimeter positions ``s`` in [0, 1) on one profile type.

    0 angle: an equal-leg L whose flanges' centroid sits on the member axis
    (heel at (-w/4, -w/4), flanges 0.1 w thick, outer and inner faces);
    1 box: a w x d rectangle centred on the axis; 2 round: a tube of diameter w.
    """
    if code == 0:
        q = np.minimum((s * 4).astype(np.int8), 3)
        r = s * 4 - q
        heel = -0.25 * w
        inner = heel + 0.1 * w
        along = heel + r * w
        pu = np.choose(q, [along, heel, np.maximum(along, inner), inner])
        pv = np.choose(q, [heel, along, inner, np.maximum(along, inner)])
        return pu, pv
    if code == 1:
        p = s * (2 * (w + dd))
        c1, c2, c3 = w, w + dd, 2 * w + dd
        conds = [p < c1, p < c2, p < c3]
        pu = np.select(conds, [-w / 2 + p, w / 2, w / 2 - (p - c2)], -w / 2)
        pv = np.select(conds, [-dd / 2, -dd / 2 + (p - c1), dd / 2], dd / 2 - (p - c3))
        return pu, pv
    ang = 2 * math.pi * s
    return 0.5 * w * np.cos(ang), 0.5 * w * np.sin(ang)


def perimeter(code, w, dd):
    """Outer perimeter of each member's section (the sampled surface per metre of length)."""
    return np.where(code == 0, 4 * w, np.where(code == 1, 2 * (w + dd), math.pi * w))
