"""Boxes, dishes and cylinders fitted to the points of one item.

A cluster's **frame** is its principal axes (length, width, depth), the depth
axis turned onto the dominant normal of its flat faces when they have one
(the front and back of a panel, the face of a dish).  Its **box** is the
robust extent along the frame's axes; its **fill** is the share of the box's
surface (cells of :data:`CELL_M` on its six faces) that its cubes cover, a
solid body's surface is covered, a merger of two (or a junction of rods)
leaves much of it empty.

The measurements (:func:`measure_box`, :func:`measure_dish`,
:func:`measure_cylinder`) use the faces themselves: the mean position of the
points on opposite faces (their normals along the axis) gives the size and
the centre without the bias of noise, which widens a percentile extent by
about two standard deviations; the front face's plane gives the boresight.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: cells of the box's surface in the fill (m)
CELL_M = 0.04
#: the slab on each side of a box face whose cubes cover it (m)
FACE_SLAB_M = 0.05
#: neighbourhood of a point's normal (m)
NORMAL_RADIUS_M = 0.06


@dataclass
class Box:
    centre: np.ndarray  # (3,)
    axes: np.ndarray  # (3, 3) rows: length, width, depth
    half: np.ndarray  # (3,) half extents along the axes

    @property
    def size(self) -> np.ndarray:
        return 2 * self.half


def weighted_quantile(v: np.ndarray, w: np.ndarray, q) -> np.ndarray:
    o = np.argsort(v)
    cw = np.cumsum(w[o])
    cw /= cw[-1]
    return np.interp(q, cw, v[o])


def normals(pts: np.ndarray, radius: float = NORMAL_RADIUS_M):
    """(unit normal (n, 3), planarity (n,)) of each point's neighbourhood (planarity (l2 - l3) / l1)."""
    from .voxels import neighbourhood_shape

    vals, vecs, _ = neighbourhood_shape(pts, np.ones(len(pts)), radius)
    plan = (vals[:, 1] - vals[:, 2]) / np.maximum(vals[:, 0], 1e-12)
    return vecs[:, 2], plan


def frame(c: np.ndarray, w: np.ndarray, nrm: np.ndarray | None = None, planarity: np.ndarray | None = None):
    """(centroid, axes rows length/width/depth) of weighted points ``c``; with normals, the depth axis is the
    dominant face normal when that lies near the points' thinnest direction."""
    m = (w[:, None] * c).sum(axis=0) / w.sum()
    d = c - m
    cov = (w[:, None, None] * d[:, :, None] * d[:, None, :]).sum(axis=0) / w.sum()
    vals, vecs = np.linalg.eigh(cov)
    axes = vecs[:, ::-1].T.copy()
    if nrm is not None and len(nrm) >= 10:
        pw = w * (planarity if planarity is not None else 1.0)
        T = (pw[:, None, None] * nrm[:, :, None] * nrm[:, None, :]).sum(axis=0)
        tv, te = np.linalg.eigh(T)
        n1 = te[:, -1]
        if abs(n1 @ axes[2]) > 0.8 and tv[-1] > 0.4 * tv.sum():
            n1 = n1 if n1 @ axes[2] > 0 else -n1
            a0 = axes[0] - (axes[0] @ n1) * n1
            a0 /= np.linalg.norm(a0)
            axes = np.stack([a0, np.cross(n1, a0), n1])
    if np.linalg.det(axes) < 0:
        axes[1] = -axes[1]
    return m, axes


def fit_box(c: np.ndarray, w: np.ndarray, axes: np.ndarray, q: float = 0.01) -> Box:
    """The box of points ``c`` (weights ``w``) along ``axes``: the ``q`` to ``1 - q`` weighted extent."""
    m = (w[:, None] * c).sum(axis=0) / w.sum()
    p = (c - m) @ axes.T
    lo = np.array([weighted_quantile(p[:, k], w, q) for k in range(3)])
    hi = np.array([weighted_quantile(p[:, k], w, 1 - q) for k in range(3)])
    return Box(m + (0.5 * (lo + hi)) @ axes, axes, np.maximum(0.5 * (hi - lo), 0.5 * CELL_M))


def box_fill(c: np.ndarray, w: np.ndarray, box: Box, min_weight: float, cell: float = CELL_M) -> float:
    """The share of ``box``'s surface (cells of :data:`cell`) within :data:`max(FACE_SLAB_M, cell)` of which cubes
    ``c`` of weight ``>= min_weight`` (summed per cell) lie; faces weighted by their area."""
    p = (c - box.centre) @ box.axes.T
    h = box.half
    inside = np.all(np.abs(p) <= h + max(FACE_SLAB_M, cell), axis=1)
    p, w = p[inside], w[inside]
    covered = total = 0.0
    for k in range(3):
        i, j = (k + 1) % 3, (k + 2) % 3
        ni, nj = max(int(np.ceil(2 * h[i] / cell)), 1), max(int(np.ceil(2 * h[j] / cell)), 1)
        for s in (-1.0, 1.0):
            on = np.abs(p[:, k] - s * h[k]) <= max(FACE_SLAB_M, cell)
            ci = np.clip(((p[on, i] + h[i]) / cell).astype(np.int64), 0, ni - 1)
            cj = np.clip(((p[on, j] + h[j]) / cell).astype(np.int64), 0, nj - 1)
            cell_w = np.bincount(ci * nj + cj, weights=w[on], minlength=ni * nj)
            covered += float((cell_w >= min_weight).sum())
            total += ni * nj
    return covered / max(total, 1.0)


def two_faces(v: np.ndarray, noise: float, min_points: int = 12):
    """(low, high) mean positions of the two faces in projections ``v`` of face points (two clusters,
    each trimmed to ``max(3 noise, 2 cm)`` of its median); None for a face with too few points."""
    if len(v) < min_points:
        return None, None
    a, b = np.percentile(v, 5), np.percentile(v, 95)
    if b - a < 1e-6:
        return float(a), None
    for _ in range(12):
        lab = np.abs(v - a) > np.abs(v - b)
        if lab.all() or not lab.any():
            break
        a2, b2 = v[~lab].mean(), v[lab].mean()
        if abs(a2 - a) < 1e-5 and abs(b2 - b) < 1e-5:
            break
        a, b = a2, b2
    out = []
    tol = max(3.0 * noise, 0.02)
    for sel in (~lab, lab):
        x = v[sel]
        if len(x) < min_points:
            out.append(None)
            continue
        med = np.median(x)
        x = x[np.abs(x - med) <= tol]
        out.append(float(x.mean()) if len(x) >= min_points // 2 else None)
    return out[0], out[1]


def robust_box(p: np.ndarray, slack: float = 0.02) -> tuple[Box, np.ndarray]:
    """(box, the points it keeps) of ``p`` with its axes refitted on the points inside the section's robust
    outline (10th-90th percentile across the long axis, plus ``slack``): a mount arm or a pipe stub leaving
    the item does not turn or widen it.  Extents 0.5th-99.5th percentile along the long axis, 2nd-98th across."""
    keep = np.ones(len(p), dtype=bool)
    c, axes = frame(p, np.ones(len(p)))
    for _ in range(2):
        q = (p - c) @ axes.T
        lo, hi = np.percentile(q[keep, 1:], 10, axis=0), np.percentile(q[keep, 1:], 90, axis=0)
        mid, half = 0.5 * (lo + hi), 0.625 * (hi - lo) + slack  # 10-90 % of an even spread is 80 % of it
        k2 = np.all(np.abs(q[:, 1:] - mid) <= half, axis=1)
        if k2.sum() < 30:
            break
        keep = k2
        c, axes = frame(p[keep], np.ones(int(keep.sum())))
    q = (p[keep] - c) @ axes.T
    lo = np.r_[np.percentile(q[:, 0], 0.5), np.percentile(q[:, 1:], 2, axis=0)]
    hi = np.r_[np.percentile(q[:, 0], 99.5), np.percentile(q[:, 1:], 98, axis=0)]
    return Box(c + (0.5 * (lo + hi)) @ axes, axes, np.maximum(0.5 * (hi - lo), 0.01)), keep


#: the turns about a box's depth axis :func:`squared_to_outline` tries (deg, either way)
OUTLINE_TURN_DEG = 45.0
OUTLINE_STEP_DEG = 1.0


def squared_to_outline(p: np.ndarray, box: Box) -> Box | None:
    """``box`` turned about its depth axis (its boresight) onto the outline of points ``p`` seen along it: the turn
    (within :data:`OUTLINE_TURN_DEG`) whose 2nd-98th percentile rectangle is the smallest -- a rectangle's own
    edges give the smallest.  A first box set by the principal axes of a face about as long as wide (a radio unit
    with its bracket and pipe) can lie 20-50 degrees off its edges.  None when no turn of over two steps shrinks
    the rectangle by a tenth; the turned box's half sizes are those of that rectangle (depth kept)."""
    if len(p) < 30:
        return None
    n = box.axes[2]
    q = p - box.centre
    x0, y0 = q @ box.axes[0], q @ box.axes[1]
    ang = np.radians(np.arange(-OUTLINE_TURN_DEG, OUTLINE_TURN_DEG + 1e-9, OUTLINE_STEP_DEG))
    ca, sa = np.cos(ang), np.sin(ang)
    x = np.outer(x0, ca) + np.outer(y0, sa)  # (points, turns)
    y = -np.outer(x0, sa) + np.outer(y0, ca)
    px, py = np.percentile(x, [2, 98], axis=0), np.percentile(y, [2, 98], axis=0)
    ex, ey = px[1] - px[0], py[1] - py[0]
    area = ex * ey
    k = int(np.argmin(area))
    k0 = int(np.argmin(np.abs(ang)))
    if abs(np.degrees(ang[k])) <= 2 * OUTLINE_STEP_DEG or area[k] > 0.9 * area[k0]:
        return None
    u = ca[k] * box.axes[0] + sa[k] * box.axes[1]
    v = np.cross(n, u)
    mid = 0.5 * (px[0, k] + px[1, k]) * u + 0.5 * (py[0, k] + py[1, k]) * v
    half = np.array([ex[k] / 0.96 / 2, ey[k] / 0.96 / 2, box.half[2]])
    axes = np.stack([u, v, n])
    o = np.argsort(-half[:2])
    if o[0] == 1:  # the longer side first, the frame kept right-handed
        axes = np.stack([v, -u, n])
        half = half[[1, 0, 2]]
    return Box(box.centre + mid, axes, half)
