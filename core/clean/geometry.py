"""Geometry used by the cleaning: Douglas-Peucker, robust grouped line fits,
least-squares intersection of 3-D lines."""

from __future__ import annotations

import numpy as np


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


def _group_cov(xyz, labels, w, n):
    cnt = np.bincount(labels, weights=w, minlength=n)
    safe = np.where(cnt > 0, cnt, 1.0)
    mean = np.stack([np.bincount(labels, weights=w * xyz[:, k], minlength=n) for k in range(3)], axis=1) / safe[:, None]
    c = xyz - mean[labels]
    cov = np.empty((n, 3, 3))
    for a in range(3):
        for b in range(a, 3):
            s = np.bincount(labels, weights=w * c[:, a] * c[:, b], minlength=n) / safe
            cov[:, a, b] = cov[:, b, a] = s
    return cnt, mean, cov, c


def fit_lines_grouped(xyz: np.ndarray, labels: np.ndarray, n: int, iterations: int = 3,
                      trim_factor: float = 2.0, floor: float = 0.0, weights: np.ndarray | None = None,
                      return_weights: bool = False):
    """Robust total-least-squares line per group.

    Returns ``(centre (n,3), direction (n,3), inliers (n,), spread (n,))``:
    the centroid and principal direction of each group's inlier points, the
    number of inliers and their mean distance to the line.  Each iteration
    drops points farther than ``trim_factor`` x the group's mean inlier distance
    (never closer than ``floor``), which discards blobs at joints and points
    of crossing members.  Groups without points get NaN.
    """
    w = np.ones(len(xyz)) if weights is None else np.asarray(weights, dtype=np.float64).copy()
    centre = np.full((n, 3), np.nan)
    direction = np.full((n, 3), np.nan)
    spread = np.full(n, np.nan)
    cnt = np.zeros(n)
    for it in range(iterations + 1):
        cnt, mean, cov, c = _group_cov(xyz, labels, w, n)
        vals, vecs = np.linalg.eigh(cov)
        d = vecs[:, :, 2]
        centre, direction = mean, d
        along = (c * d[labels]).sum(axis=1)
        resid = np.sqrt(np.maximum((c * c).sum(axis=1) - along * along, 0.0))
        # robust scale: mean distance of the current inliers (a median per group costs a sort)
        med = np.bincount(labels, weights=w * resid, minlength=n) / np.maximum(np.bincount(labels, weights=w, minlength=n), 1e-12)
        med[np.bincount(labels, weights=w, minlength=n) <= 0] = np.nan
        spread = med
        if it == iterations:
            break
        lim = np.maximum(trim_factor * np.nan_to_num(med, nan=np.inf), floor)
        w_new = (resid <= lim[labels]).astype(np.float64)
        # never empty a group completely
        keep_cnt = np.bincount(labels, weights=w_new, minlength=n)
        w_new[keep_cnt[labels] < 3] = w[keep_cnt[labels] < 3]
        w = w_new
    empty = cnt <= 0
    centre[empty] = np.nan
    direction[empty] = np.nan
    if return_weights:
        return centre, unit(direction), cnt, spread, w
    return centre, unit(direction), cnt, spread


def intersect_lines(points: np.ndarray, dirs: np.ndarray, prior: np.ndarray | None = None,
                    weight: float = 1e-3) -> np.ndarray:
    """Least-squares closest point to several 3-D lines.

    Minimises the sum of squared distances to the lines ``p_i + t d_i`` plus
    ``weight x |x - prior|^2`` (a small pull towards ``prior`` that keeps
    nearly parallel lines well conditioned).
    """
    d = unit(np.asarray(dirs, dtype=np.float64).reshape(-1, 3))
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    proj = np.eye(3)[None] - d[:, :, None] * d[:, None, :]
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
    along = r @ d if r.ndim == 1 else (r * d).sum(axis=-1)
    return np.sqrt(np.maximum((r * r).sum(axis=-1) - along * along, 0.0))
