"""Flat faces in a cluster of body cubes, and the boxes that pairs of opposite faces make.

A panel antenna or a radio unit is a box; its front and back (and its sides)
are flat faces.  In a cluster that holds several items on one mount (panels
side by side, a radio unit behind or below a panel, their pipes, brackets
and T-bar) the faces tell them apart where the cloud's density cannot: two
faces are opposite faces of one box when they are parallel, 3-45 cm apart
and cover the same rectangle (a panel's back and the radio unit's front
behind it are parallel too, but not of one size).

1. :func:`face_patches`: cubes whose neighbourhood is flat are joined with
   their neighbours of the same plane (normals within :data:`MAX_ANGLE_DEG`,
   each on the other's plane): a *patch*; each patch gets its plane and its
   rectangle (robust extents along its in-plane axes);
2. :func:`paired_boxes`: pairs of opposite patches, each pair a box;
   :func:`partial_boxes`: a long face in no pair whose opposite face is seen
   in fragments only (in a noisy cloud a panel's back blurs with the pipe
   and brackets behind it and breaks up) makes the box of its rectangle and
   the nearest plane of those fragments;
3. :func:`face_boxes`: every box that accounts for enough of the cluster's
   points, the best supported first; a box whose points an accepted box
   already holds is a duplicate (a panel's sides make the same box as its
   front and back).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .shapes import Box
from .voxels import neighbourhood_shape

MAX_ANGLE_DEG = 20.0
MIN_PLANARITY = 0.35
#: a patch of fewer cubes is no face
MIN_PATCH_CUBES = 15
#: a plane along a direction needs a tenth of the direction's strongest plane's weight at its offset, or this
#: many typical cubes' weight when that is less (a radio unit's faces behind two panels)
PEAK_MIN_CUBES = 15
#: opposite faces of a box: this far apart (m) ...
MIN_GAP_M, MAX_GAP_M = 0.03, 0.45
#: ... parallel within this, and covering each other by this share along both in-plane axes
PARALLEL_COS = 0.94
MIN_COVER = 0.6


@dataclass
class Patch:
    cubes: np.ndarray  # indices into the cluster's cubes
    centre: np.ndarray
    normal: np.ndarray
    axes: np.ndarray  # (2, 3) in-plane: longer extent first
    lo: np.ndarray  # (2,) in-plane extents about the centre
    hi: np.ndarray
    weight: float
    corner_share: float = 0.0  # share of its cubes in the corners of its rectangle (a disc: none)

    @property
    def size(self) -> np.ndarray:
        return self.hi - self.lo


def face_patches(c: np.ndarray, w: np.ndarray, cube: float, noise: float = 0.015) -> list[Patch]:
    """The flat faces of cubes ``c`` (centroids, weights ``w``, side ``cube``): see the module doc.

    The cubes whose neighbourhood is flat are grouped by direction (the dominant normal, then the next
    among the rest, up to three); along each direction their offsets give planes (peaks of the offsets'
    histogram, smoothed by the noise); the cubes of one plane that touch are one face."""
    from scipy.spatial import cKDTree

    from ..components import component_labels

    if len(c) < MIN_PATCH_CUBES:
        return []
    vals, vecs, nb = neighbourhood_shape(c, w, 2.4 * cube)
    n = vecs[:, 2]
    planar = (vals[:, 1] - vals[:, 2]) / np.maximum(vals[:, 0], 1e-12)
    free = (planar >= MIN_PLANARITY) & (nb >= 5)
    total = float((w * free).sum())
    cos = np.cos(np.radians(MAX_ANGLE_DEG))
    tol = max(2.5 * noise, 0.02)
    out = []
    for _ in range(3):
        idx = np.flatnonzero(free)
        if len(idx) < MIN_PATCH_CUBES or (w[idx] * planar[idx]).sum() < 0.05 * total:
            break
        pw = w[idx] * planar[idx]
        T = (pw[:, None, None] * n[idx, :, None] * n[idx, None, :]).sum(axis=0)
        d0 = np.linalg.eigh(T)[1][:, -1]
        along = idx[np.abs(n[idx] @ d0) >= cos]
        free[along] = False
        if len(along) < MIN_PATCH_CUBES:
            continue
        nn = n[along] * np.sign(n[along] @ d0)[:, None]
        dirn = nn.sum(axis=0)
        dirn /= np.linalg.norm(dirn)
        off = c[along] @ dirn
        lo = off.min()
        bins = np.floor((off - lo) / LAYER_BIN_M).astype(np.int64)
        h = np.bincount(bins, weights=w[along]).astype(np.float64)
        sig = max(noise, LAYER_BIN_M) / LAYER_BIN_M
        k = np.arange(-int(3 * sig) - 1, int(3 * sig) + 2)
        hs = np.convolve(h, np.exp(-0.5 * (k / sig) ** 2), mode="same")
        floor = min(0.1 * hs.max(), PEAK_MIN_CUBES * float(np.median(w[along])))
        peaks = [j for j in range(len(hs)) if hs[j] >= floor
                 and hs[j] >= hs[max(j - 1, 0)] and hs[j] > hs[min(j + 1, len(hs) - 1)] - 1e-12
                 and hs[j] >= hs[max(j - int(2 * sig) - 1, 0):j + int(2 * sig) + 2].max()]
        if not peaks:
            continue
        pos = lo + (np.array(peaks) + 0.5) * LAYER_BIN_M
        near = np.argmin(np.abs(off[:, None] - pos[None, :]), axis=1)
        on = np.abs(off - pos[near]) <= tol
        for j in range(len(pos)):
            ids = along[on & (near == j)]
            if len(ids) < MIN_PATCH_CUBES:
                continue
            pairs = cKDTree(c[ids]).query_pairs(1.8 * cube, output_type="ndarray")
            lab = component_labels(len(ids), pairs)
            for q in np.flatnonzero(np.bincount(lab) >= MIN_PATCH_CUBES):
                out.append(_patch(c, w, ids[lab == q], dirn, cube))
    return out


def _patch(c: np.ndarray, w: np.ndarray, ids: np.ndarray, normal: np.ndarray, cube: float = 0.03) -> Patch:
    p, ww = c[ids], w[ids]
    m = (ww[:, None] * p).sum(axis=0) / ww.sum()
    q = p - m
    q_in = q - np.outer(q @ normal, normal)
    cov = (ww[:, None, None] * q_in[:, :, None] * q_in[:, None, :]).sum(axis=0) / ww.sum()
    evec = np.linalg.eigh(cov)[1]
    a0 = evec[:, 2] - (evec[:, 2] @ normal) * normal
    a0 /= np.linalg.norm(a0)
    axes = np.stack([a0, np.cross(normal, a0)])
    proj = q @ axes.T
    lo, hi = np.percentile(proj, 2, axis=0), np.percentile(proj, 98, axis=0)
    u = (proj - 0.5 * (lo + hi)) / np.maximum(0.5 * (hi - lo), 1e-9)
    corner = float(np.mean((np.abs(u[:, 0]) > 0.75) & (np.abs(u[:, 1]) > 0.75)))
    return Patch(ids, m, normal, axes, lo, hi, float(ww.sum()), corner)


def _layers(c: np.ndarray, w: np.ndarray, n: np.ndarray, ids: np.ndarray, depth: int = 0) -> list[np.ndarray]:
    """``ids`` split into parallel layers where their offsets along their mean normal are bimodal: the
    front and the back of a thin box that the growing joined (each step within the tolerance, the sum not)."""
    if len(ids) < 2 * MIN_PATCH_CUBES or depth >= 3:
        return [ids]
    nn = n[ids] * np.sign(n[ids] @ n[ids[0]])[:, None]
    m = nn.sum(axis=0)
    m /= np.linalg.norm(m)
    d = c[ids] @ m
    lo = d.min()
    b = np.floor((d - lo) / LAYER_BIN_M).astype(np.int64)
    h = np.bincount(b, weights=w[ids]).astype(np.float64)
    if len(h) < 4:
        return [ids]
    hs = np.convolve(h, np.ones(3) / 3, mode="same")
    best = None
    for j in range(1, len(hs) - 1):
        left, right = hs[:j].max(), hs[j + 1:].max()
        jl, jr = int(np.argmax(hs[:j])), j + 1 + int(np.argmax(hs[j + 1:]))
        if (jr - jl) * LAYER_BIN_M < MIN_GAP_M:
            continue
        r = hs[j] / max(min(left, right), 1e-12)
        if best is None or r < best[0]:
            best = (r, j)
    if best is None or best[0] > 0.5:
        return [ids]
    cut = lo + (best[1] + 0.5) * LAYER_BIN_M
    front = d >= cut
    return _layers(c, w, n, ids[~front], depth + 1) + _layers(c, w, n, ids[front], depth + 1)


#: bins of the offsets along a patch's normal when looking for layers (m)
LAYER_BIN_M = 0.01


def _cover(a: Patch, b: Patch) -> tuple[float, float]:
    """(smallest share of either's extent covered by the other's, smallest size ratio) along a's in-plane axes."""
    q = (b.centre - a.centre) @ a.axes.T
    # b's rectangle in a's axes: its corners projected
    corners = []
    for s in (b.lo[0], b.hi[0]):
        for t in (b.lo[1], b.hi[1]):
            corners.append(q + (s * b.axes[0] + t * b.axes[1]) @ a.axes.T)
    corners = np.array(corners)
    blo, bhi = corners.min(axis=0), corners.max(axis=0)
    inter = np.maximum(0.0, np.minimum(a.hi, bhi) - np.maximum(a.lo, blo))
    sa, sb = np.maximum(a.hi - a.lo, 1e-9), np.maximum(bhi - blo, 1e-9)
    cover = float(np.min(inter / np.maximum(sa, sb)))
    ratio = float(np.min(np.minimum(sa, sb) / np.maximum(sa, sb)))
    return cover, ratio


def paired_boxes(patches: list[Patch]) -> list[Box]:
    """A box for every pair of opposite patches (see the module doc)."""
    return [b for _, _, b in _pairs(patches)]


def _pairs(patches: list[Patch]):
    """(index of a, index of b, their box) for every pair of opposite patches."""
    boxes = []
    for i, a in enumerate(patches):
        for j in range(i + 1, len(patches)):
            b = patches[j]
            if abs(a.normal @ b.normal) < PARALLEL_COS:
                continue
            gap = float((b.centre - a.centre) @ a.normal)
            if not (MIN_GAP_M <= abs(gap) <= MAX_GAP_M):
                continue
            cover, ratio = _cover(a, b)
            if cover < MIN_COVER or ratio < MIN_COVER:
                continue
            if _round(a) and _round(b):  # a dish's cover and the back of its bowl: not a box
                continue
            n = a.normal if gap > 0 else -a.normal
            bq = (b.centre - a.centre) @ a.axes.T
            lo = np.minimum(a.lo, bq + _extent(b, a)[0])
            hi = np.maximum(a.hi, bq + _extent(b, a)[1])
            mid_plane = a.centre + n * (abs(gap) / 2) + (0.5 * (lo + hi)) @ a.axes
            half_in = 0.5 * (hi - lo)
            u = a.axes[0] if half_in[0] >= half_in[1] else a.axes[1]
            v = np.cross(n, u)
            half = np.array([max(half_in), min(half_in), abs(gap) / 2])
            boxes.append((i, j, Box(mid_plane, np.stack([u, v, n]), half)))
    return boxes


#: a face whose opposite face is seen in fragments only makes a box (:func:`partial_boxes`) when it is at least this
#: long (a panel's front): a short one -- a radio unit's, a bracket's plate, a platform's part -- needs its opposite
#: face seen whole
PARTIAL_MIN_LENGTH_M = 0.8


def partial_boxes(patches: list[Patch], cube: float, paired: set | None = None, noise: float = 0.015) -> list[Box]:
    """Boxes of a long face (:data:`PARTIAL_MIN_LENGTH_M`) in no pair whose opposite face is seen in fragments only
    (a panel's back blurred with its pipe and brackets, in a noisy cloud): the face's rectangle, the depth to the
    nearest plane of the parallel fragments behind it -- smaller faces :data:`MIN_GAP_M` to :data:`MAX_GAP_M` away,
    their centres within its rectangle (the side with more of their weight)."""
    tol = max(2.5 * noise, 0.02)
    out = []
    for i, a in enumerate(patches):
        if (paired and i in paired) or a.size.max() < PARTIAL_MIN_LENGTH_M:
            continue
        behind = []
        for b in patches:
            if b is a or b.weight >= a.weight or abs(a.normal @ b.normal) < PARALLEL_COS:
                continue
            gap = float((b.centre - a.centre) @ a.normal)
            if not (MIN_GAP_M <= abs(gap) <= MAX_GAP_M):
                continue
            lo, hi = _extent(b, a)
            mid = (b.centre - a.centre) @ a.axes.T + 0.5 * (lo + hi)
            if np.all((mid >= a.lo) & (mid <= a.hi)):
                behind.append((gap, b.weight))
        if not behind:
            continue
        g = np.array(behind)
        side = 1.0 if g[g[:, 0] > 0, 1].sum() >= g[g[:, 0] < 0, 1].sum() else -1.0
        g = g[g[:, 0] * side > 0]
        g[:, 0] = np.abs(g[:, 0])
        near = g[g[:, 0] <= g[:, 0].min() + tol]
        gap = float(np.average(near[:, 0], weights=near[:, 1]))
        n = side * a.normal
        half_in = 0.5 * (a.hi - a.lo) + cube  # the cubes' centroids lie up to a cube inside the face's edges
        u = a.axes[0] if half_in[0] >= half_in[1] else a.axes[1]
        out.append(Box(a.centre + n * (gap / 2) + (0.5 * (a.lo + a.hi)) @ a.axes, np.stack([u, np.cross(n, u), n]),
                       np.array([max(half_in), min(half_in), gap / 2])))
    return out


def _round(p: Patch, c: np.ndarray | None = None) -> bool:
    """A face about as wide as long whose rectangle's corners hold none of its area (a disc)."""
    s = p.size
    if s.min() < 0.2 or s.min() / max(s.max(), 1e-9) < 0.8:
        return False
    return bool(p.corner_share <= 0.03)


def _extent(b: Patch, a: Patch) -> tuple[np.ndarray, np.ndarray]:
    """b's rectangle about b's centre, in a's in-plane axes."""
    corners = []
    for s in (b.lo[0], b.hi[0]):
        for t in (b.lo[1], b.hi[1]):
            corners.append((s * b.axes[0] + t * b.axes[1]) @ a.axes.T)
    corners = np.array(corners)
    return corners.min(axis=0), corners.max(axis=0)


def inside(pts: np.ndarray, box: Box, margin: float) -> np.ndarray:
    q = np.abs((pts - box.centre) @ box.axes.T)
    return np.all(q <= box.half + margin, axis=1)


def face_boxes(c: np.ndarray, w: np.ndarray, cube: float, margin: float = 0.03, max_shared: float = 0.3,
               noise: float = 0.015) -> list[tuple[Box, np.ndarray]]:
    """(box, the cubes it holds) for the boxes of opposite faces in cubes ``c``, duplicates left out."""
    patches = face_patches(c, w, cube, noise)
    pairs = _pairs(patches)
    boxes = [b for _, _, b in pairs]
    boxes += partial_boxes(patches, cube, {k for i, j, _ in pairs for k in (i, j)}, noise)
    scored = []
    for b in boxes:
        m = inside(c, b, margin)
        scored.append((float(w[m].sum()), b, m))
    scored.sort(key=lambda t: -t[0])
    taken = np.zeros(len(c), dtype=bool)
    out = []
    for s, b, m in scored:
        if s <= 0:
            continue
        shared = float(w[m & taken].sum()) / s
        if shared > max_shared:
            continue
        own = m & ~taken
        taken |= m
        out.append((b, np.flatnonzero(own)))
    return out
