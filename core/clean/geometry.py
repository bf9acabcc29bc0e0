"""Geometry used by the cleaning: Douglas-Peucker, robust grouped line fits and their
moments, (weighted) least-squares intersection of 3-D lines, pairs of segments that come close."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ..spatial import cKDTree

from .budget import check_pairs_fit


def unit(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def douglas_peucker(path: np.ndarray, tolerance: float) -> list[int]:
    """Indices of the vertices kept by Douglas-Peucker (first and last always)."""
    n = len(path)
    if n <= 2:
        return list(range(n))
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        a, b = path[i], path[j]
        seg = b - a
        L = np.linalg.norm(seg)
        rel = path[i + 1:j] - a
        if L > 0:
            u = seg / L
            along = rel @ u
            d = np.sqrt(np.maximum((rel * rel).sum(axis=1) - along * along, 0.0))
        else:
            d = np.sqrt((rel * rel).sum(axis=1))
        k = int(np.argmax(d))
        if d[k] > tolerance:
            m = i + 1 + k
            keep[m] = True
            stack.append((i, m))
            stack.append((m, j))
    return list(np.flatnonzero(keep))


def turn_angle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """Angle (degrees) by which the polyline a->b->c turns at b."""
    u, v = unit(b - a), unit(c - b)
    return float(np.degrees(np.arccos(np.clip(np.dot(u, v), -1.0, 1.0))))


@dataclass
class Cells:
    """Fitting points gathered into small cubes: each cell's point count, centroid and the
    covariance of its points about that centroid (``cov``: xx, yy, zz, xy, xz, yz).  A sum over
    cells of ``count x (centroid moments + cov)`` is exactly the sum over their points, so a line
    fitted on cells is the least-squares line of all the points of those cells."""

    xyz: np.ndarray  # (K, 3) centroids
    count: np.ndarray  # (K,) float64 points per cell
    cov: np.ndarray  # (K, 6) float64

    def __len__(self):
        return len(self.count)


def cell_moments(xyz: np.ndarray, size: float) -> Cells:
    """The points of ``xyz`` gathered into cubes of side ``size`` (see :class:`Cells`); cells in
    the order of their grid keys, sums added in point order (the same cells for the same points)."""
    from ..voxels import voxelize

    xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    if len(xyz) == 0:
        return Cells(np.zeros((0, 3)), np.zeros(0), np.zeros((0, 6)))
    g = voxelize(xyz, size, memory_limit=1 << 62)  # no thinning box is made of this grid
    lab, k = g.point_voxel, g.n_active
    cnt = g.counts.astype(np.float64)
    mean = np.empty((k, 3))
    # column by column, each column contiguous (bincount copies a strided column of weights first):
    # the same differences, products and sums in the same order as on the (N, 3) rows
    c = [None, None, None]

    def centre(a):
        col = xyz[:, a].copy()  # a contiguous copy of its own (changed in place below)
        mean[:, a] = np.bincount(lab, weights=col, minlength=k) / cnt
        col -= mean[lab, a]
        c[a] = col

    cov = np.empty((k, 6))

    def moment(col):
        a, b = _PAIRS[col]
        cov[:, col] = np.bincount(lab, weights=c[a] * c[b], minlength=k) / cnt

    # each column's sums are one bincount whichever thread runs it: the same cells, sums and moments
    from ..voxels import second_core_free

    split = len(xyz) >= THREADED_MOMENTS_MIN_POINTS and second_core_free()
    _columns(centre, range(3), split)
    _columns(moment, range(6), split)
    return Cells(mean, cnt, cov)


#: from this many points on, :func:`cell_moments` takes its columns' sums in two threads (bincount releases
#: the GIL) when a second core is free (:func:`towerskel.core.voxels.second_core_free`)
THREADED_MOMENTS_MIN_POINTS = 200_000


def _columns(fn, columns, split: bool) -> None:
    """``fn(c)`` for every column ``c``: in order on this thread, or the odd ones in a second thread."""
    columns = list(columns)
    if not split or len(columns) < 2:
        for col in columns:
            fn(col)
        return
    from ..voxels import in_threads

    in_threads(lambda part: [fn(col) for col in part], [(columns[0::2],), (columns[1::2],)])


#: the (a, b) index pairs of a packed symmetric 3 x 3 matrix
_PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def _quad(cov6: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``d^T C d`` row by row for packed covariances ``cov6`` (K, 6) and directions ``d`` (K, 3)."""
    dd = np.empty((len(d), 6))
    np.multiply(d, d, out=dd[:, :3])
    np.multiply(d[:, [0, 0, 1]], d[:, [1, 2, 2]], out=dd[:, 3:])
    dd[:, 3:] *= 2.0
    return np.einsum("ij,ij->i", cov6, dd)


def group_cov(xyz, labels, w, n, inner=None):
    """Per group of ``labels`` (``n`` groups), weighted by ``w``: (weight sums (n,), means (n, 3), covariances
    (n, 3, 3), each point less its group's mean); ``inner``: packed covariances within each point (cells)."""
    cnt = np.bincount(labels, weights=w, minlength=n)
    safe = np.where(cnt > 0, cnt, 1.0)
    mean = np.stack([np.bincount(labels, weights=w * xyz[:, k], minlength=n) for k in range(3)], axis=1) / safe[:, None]
    c = xyz - mean[labels]
    cov = np.empty((n, 3, 3))
    for col, (a, b) in enumerate(_PAIRS):
        wp = w * c[:, a] * c[:, b] if inner is None else w * (c[:, a] * c[:, b] + inner[:, col])
        s = np.bincount(labels, weights=wp, minlength=n) / safe
        cov[:, a, b] = cov[:, b, a] = s
    return cnt, mean, cov, c


def fit_lines_grouped(xyz: np.ndarray, labels: np.ndarray, n: int, iterations: int = 3,
                      trim_factor: float = 2.0, floor: float = 0.0, weights: np.ndarray | None = None,
                      return_weights: bool = False, cells: Cells | None = None):
    """Robust total-least-squares line per group.

    Returns ``(centre (n,3), direction (n,3), inliers (n,), spread (n,))``:
    the centroid and principal direction of each group's inlier points, the
    number of inliers and their mean distance to the line.  Each iteration
    drops points farther than ``trim_factor`` x the group's mean inlier distance
    (never closer than ``floor``), which discards blobs at joints and points
    of crossing members.  Groups without points get NaN.

    ``cells``: ``xyz`` are the centroids of these :class:`Cells` (one row each, in the same order):
    each counts as its points (``count`` of them, spread by ``cov``), and a cell's distance to the
    line is the root mean square of its points' distances; ``weights`` then are 0/1 inlier flags of
    the cells, and the inliers are counted in points.
    """
    w = np.ones(len(xyz)) if weights is None else np.asarray(weights, dtype=np.float64).copy()
    mult = None if cells is None else cells.count
    inner = None if cells is None else cells.cov
    centre = np.full((n, 3), np.nan)
    direction = np.full((n, 3), np.nan)
    spread = np.full(n, np.nan)
    cnt = np.zeros(n)
    for it in range(iterations + 1):
        ww = w if mult is None else w * mult
        cnt, mean, cov, c = group_cov(xyz, labels, ww, n, inner)
        vals, vecs = np.linalg.eigh(cov)
        d = vecs[:, :, 2]
        centre, direction = mean, d
        dl = d[labels]
        along = (c * dl).sum(axis=1)
        r2 = (c * c).sum(axis=1) - along * along
        if inner is not None:  # the mean square distance of the cell's points: centroid + spread about it
            r2 = r2 + inner[:, 0] + inner[:, 1] + inner[:, 2] - _quad(inner, dl)
        resid = np.sqrt(np.maximum(r2, 0.0))
        # robust scale: mean distance of the current inliers (a median per group costs a sort)
        wsum = np.bincount(labels, weights=ww, minlength=n)
        med = np.bincount(labels, weights=ww * resid, minlength=n) / np.maximum(wsum, 1e-12)
        med[wsum <= 0] = np.nan
        spread = med
        if it == iterations:
            break
        lim = np.maximum(trim_factor * np.nan_to_num(med, nan=np.inf), floor)
        w_new = (resid <= lim[labels]).astype(np.float64)
        # never empty a group completely
        keep_cnt = np.bincount(labels, weights=w_new if mult is None else w_new * mult, minlength=n)
        w_new[keep_cnt[labels] < 3] = w[keep_cnt[labels] < 3]
        w = w_new
    empty = cnt <= 0
    centre[empty] = np.nan
    direction[empty] = np.nan
    if return_weights:
        return centre, unit(direction), cnt, spread, w
    return centre, unit(direction), cnt, spread


def line_moments(xyz: np.ndarray, labels: np.ndarray, n: int, centre: np.ndarray, direction: np.ndarray,
                 weights: np.ndarray | None = None, cells: Cells | None = None):
    """Second moments of each group's points about its line ``centre + t direction``.

    Returns ``(along (n,), across (n,))``: the weighted mean of ``t**2`` (the
    spread of the points along the line about ``centre``) and the weighted
    mean squared distance to the line.  Groups without weight get NaN.
    ``cells``: as for :func:`fit_lines_grouped` (exact: each cell's points' own moments).
    """
    w = np.ones(len(xyz)) if weights is None else np.asarray(weights, dtype=np.float64)
    c = xyz - centre[labels]
    dl = direction[labels]
    t = (c * dl).sum(axis=1)
    t2 = t * t
    d2 = np.maximum((c * c).sum(axis=1) - t2, 0.0)
    if cells is not None:
        w = w * cells.count
        q = _quad(cells.cov, dl)
        t2 = t2 + q
        d2 = d2 + np.maximum(cells.cov[:, 0] + cells.cov[:, 1] + cells.cov[:, 2] - q, 0.0)
    cnt = np.bincount(labels, weights=w, minlength=n)
    safe = np.where(cnt > 0, cnt, np.nan)
    along = np.bincount(labels, weights=w * t2, minlength=n) / safe
    return along, np.bincount(labels, weights=w * d2, minlength=n) / safe


def intersect_lines(points: np.ndarray, dirs: np.ndarray, prior: np.ndarray | None = None,
                    weight: float = 1e-3, line_weights: np.ndarray | None = None) -> np.ndarray:
    """Least-squares closest point to several 3-D lines.

    Minimises the sum of squared distances to the lines ``p_i + t d_i``
    (each multiplied by ``line_weights[i]``, scaled to a mean of 1; all 1
    when None) plus ``weight x |x - prior|^2`` per line (a small pull towards
    ``prior`` that keeps nearly parallel lines well conditioned).
    """
    d = unit(np.asarray(dirs, dtype=np.float64).reshape(-1, 3))
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    proj = np.eye(3)[None] - d[:, :, None] * d[:, None, :]
    if line_weights is not None:
        lw = np.asarray(line_weights, dtype=np.float64).reshape(-1)
        proj = proj * (lw / lw.mean())[:, None, None]
    A = proj.sum(axis=0)
    b = np.einsum("kij,kj->i", proj, p)
    if prior is None:
        prior = p.mean(axis=0)
    lam = weight * len(p)
    A = A + lam * np.eye(3)
    b = b + lam * np.asarray(prior, dtype=np.float64)
    return np.linalg.solve(A, b)


def point_line_distance(x: np.ndarray, p: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Distance of point(s) x to the line p + t d (d unit)."""
    r = np.asarray(x, dtype=np.float64) - p
    # row by row ``r @ d`` (a stack of dot products): the same digits for one point or many
    along = r @ d if r.ndim == 1 else np.matmul(r[..., None, :], np.asarray(d)[..., :, None])[..., 0, 0]
    return np.sqrt(np.maximum((r * r).sum(axis=-1) - along * along, 0.0))


#: at most this many sample points along the segments of one proximity search: beyond it the
#: spacing grows (the search stays exact, it only returns more pairs to test)
MAX_SEGMENT_SAMPLES = 4_000_000
#: the sample pairs of a proximity search are estimated on about this many of its samples
ESTIMATE_SAMPLES = 20_000
#: metres added to a proximity search radius: covers the rounding of the sample positions and of
#: the callers' own distance formulas (1e-13 m at kilometre coordinates)
PROXIMITY_SLACK_M = 1e-6


def _segment_samples(a: np.ndarray, b: np.ndarray, spacing: float):
    """Points along every segment a[i]-b[i], its ends included, at most ``spacing`` apart:
    (points (S, 3), segment of each point (S,)).  Segments with a non-finite end get none."""
    L = np.sqrt(((b - a) ** 2).sum(axis=1))
    ok = np.isfinite(L) & np.all(np.isfinite(a), axis=1)
    n = np.zeros(len(a), dtype=np.int64)
    n[ok] = np.ceil(L[ok] / spacing).astype(np.int64) + 1  # n - 1 intervals of at most ``spacing``
    own = np.repeat(np.arange(len(a)), n)
    k = np.arange(len(own)) - np.repeat(np.cumsum(n) - n, n)
    t = (k / np.maximum(n - 1, 1)[own])[:, None]
    return a[own] + t * (b[own] - a[own]), own


def close_segment_pairs(a0: np.ndarray, a1: np.ndarray, radius: float,
                        b0: np.ndarray | None = None, b1: np.ndarray | None = None, what: str = "segments"):
    """Pairs of segments that may come within ``radius`` of each other, found with a KD-tree.

    With one set (``a0[i]``-``a1[i]``) returns (i, j) arrays with i < j; with
    two sets, every (i, j) of a segment of ``a`` and one of ``b``.  Pairs are
    unique and sorted by i, then j (the order of ``np.triu_indices``).

    Exact, never approximate: every pair whose segments come within ``radius``
    is returned (some a little farther may be too; the caller applies its own
    criterion to the pairs).  Proof: each segment is sampled with its two ends
    and points at most ``s`` apart along it, so every point of the segment is
    within ``s / 2`` of a sample.  When x on segment i and y on segment j are
    within ``radius``, the samples p next to x and q next to y satisfy
    ``|p - q| <= |p - x| + |x - y| + |y - q| <= s/2 + radius + s/2``, so the
    tree query at ``radius + s`` (plus :data:`PROXIMITY_SLACK_M` for rounding)
    finds (p, q) and hence (i, j).  The spacing is ``s = radius`` (each
    sample then meets only about four of its own segment's), raised so that
    about :data:`MAX_SEGMENT_SAMPLES` samples at most are made (never fewer
    than two per segment).  Memory and time are O(samples log samples + pairs
    found), never the square of the number of segments.

    The number of sample pairs is estimated first (on every k-th sample) and a
    search that would not fit in memory is refused (:func:`.budget.check_pairs_fit`,
    ``what`` names the segments in the message).
    """
    two = b0 is not None
    a0, a1 = np.asarray(a0, dtype=np.float64).reshape(-1, 3), np.asarray(a1, dtype=np.float64).reshape(-1, 3)
    if two:
        b0, b1 = np.asarray(b0, dtype=np.float64).reshape(-1, 3), np.asarray(b1, dtype=np.float64).reshape(-1, 3)
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int64))
    if len(a0) == 0 or (two and len(b0) == 0) or (not two and len(a0) < 2):
        return empty
    lengths = np.concatenate([np.sqrt(((q - p) ** 2).sum(axis=1)) for p, q in [(a0, a1)] + ([(b0, b1)] if two else [])])
    total, n_seg = float(lengths[np.isfinite(lengths)].sum()), len(lengths)
    s = max(float(radius), total / max(MAX_SEGMENT_SAMPLES - 2 * n_seg, 1), PROXIMITY_SLACK_M)
    r = float(radius) + s + PROXIMITY_SLACK_M
    pa, oa = _segment_samples(a0, a1, s)
    if len(pa) == 0:
        return empty
    tree = cKDTree(pa)
    sub = cKDTree(pa[:: max(1, len(pa) // ESTIMATE_SAMPLES)])
    if two:
        pb, ob = _segment_samples(b0, b1, s)
        if len(pb) == 0:
            return empty
        other = cKDTree(pb)
        check_pairs_fit(other.count_neighbors(sub, r) * len(pa) / sub.n, len(a0) + len(b0), what)
        hit = tree.sparse_distance_matrix(other, r, output_type="ndarray")
        i, j = oa[hit["i"]], ob[hit["j"]]
        n_b = len(b0)
    else:
        check_pairs_fit(max(tree.count_neighbors(sub, r) * len(pa) / sub.n - len(pa), 0) / 2, len(a0), what)
        hit = tree.query_pairs(r, output_type="ndarray")
        i, j = oa[hit[:, 0]], oa[hit[:, 1]]
        i, j = np.minimum(i, j), np.maximum(i, j)
        keep = i != j
        i, j = i[keep], j[keep]
        n_b = len(a0)
    key = np.unique(i.astype(np.int64) * n_b + j)
    return key // n_b, key % n_b
