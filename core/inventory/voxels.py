"""Points in cubes, and the shape of each cube's neighbourhood.

:func:`voxelize` gathers points in cubes (centroid and count per cube);
:func:`neighbourhood_shape` gives, per cube, the principal spreads of the
cubes within a radius (count-weighted: the local covariance of the points)
and their directions, and :func:`occupancy` the share of a flat disc of a
radius that occupied cubes fill (a surface fills it; a rod, a junction of
rods or a blob does not).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Voxels:
    size: float
    ijk: np.ndarray  # (n, 3) int64 cube indices
    centre: np.ndarray  # (n, 3) centroid of each cube's points
    count: np.ndarray  # (n,) points per cube
    of_point: np.ndarray  # (N,) cube of each point

    def __len__(self) -> int:
        return len(self.count)


def voxelize(pts: np.ndarray, size: float, weights: np.ndarray | None = None) -> Voxels:
    """The cubes of side ``size`` that hold points of ``pts`` (n, 3)."""
    pts = np.asarray(pts, dtype=np.float64).reshape(-1, 3)
    if not len(pts):
        return Voxels(size, np.zeros((0, 3), np.int64), np.zeros((0, 3)), np.zeros(0), np.zeros(0, np.int64))
    ijk = np.floor(pts / size).astype(np.int64)
    lo = ijk.min(axis=0)
    rel = ijk - lo
    dims = rel.max(axis=0) + 1
    key = (rel[:, 0] * dims[1] + rel[:, 1]) * dims[2] + rel[:, 2]
    uk, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    w = np.ones(len(pts)) if weights is None else np.asarray(weights, dtype=np.float64)
    wc = np.bincount(inv, weights=w, minlength=len(uk))
    cen = np.stack([np.bincount(inv, weights=w * pts[:, k], minlength=len(uk)) for k in range(3)], axis=1)
    cen /= np.maximum(wc, 1e-12)[:, None]
    kz = uk % dims[2]
    ky = (uk // dims[2]) % dims[1]
    kx = uk // (dims[1] * dims[2])
    return Voxels(size, np.stack([kx, ky, kz], axis=1) + lo, cen, wc, inv)


def _pairs(centre: np.ndarray, radius: float):
    from scipy.spatial import cKDTree

    n = len(centre)
    pairs = cKDTree(centre).query_pairs(radius, output_type="ndarray")
    i = np.concatenate([pairs[:, 0], pairs[:, 1], np.arange(n)])
    j = np.concatenate([pairs[:, 1], pairs[:, 0], np.arange(n)])
    return i, j


def neighbourhood_shape(centre: np.ndarray, count: np.ndarray, radius: float):
    """(eigenvalues (n, 3) descending, eigenvectors (n, 3, 3) as rows, neighbour cubes (n,)) of the
    count-weighted covariance of the cubes within ``radius`` of each cube."""
    n = len(centre)
    if n == 0:
        return np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros(0, np.int64)
    i, j = _pairs(centre, radius)
    w = count[j].astype(np.float64)
    W = np.bincount(i, weights=w, minlength=n)
    # column by column (each gathered once, contiguous): the same products and sums in the same order
    cj = [np.ascontiguousarray(centre[:, k])[j] for k in range(3)]
    mean = np.stack([np.bincount(i, weights=w * cj[k], minlength=n) for k in range(3)], axis=1) / W[:, None]
    c = [cj[k] - mean[:, k][i] for k in range(3)]
    cov = np.empty((n, 3, 3))
    for a in range(3):
        wa = w * c[a]
        for b in range(a, 3):
            cov[:, a, b] = cov[:, b, a] = np.bincount(i, weights=wa * c[b], minlength=n) / W
    vals, vecs = np.linalg.eigh(cov)
    return np.maximum(vals[:, ::-1], 0.0), np.transpose(vecs[:, :, ::-1], (0, 2, 1)), np.bincount(i, minlength=n)


def occupancy(centre: np.ndarray, size: float, radius: float, min_count: np.ndarray | None = None) -> np.ndarray:
    """Per cube: occupied cubes within ``radius`` over the cubes a flat disc of that radius would hold."""
    n = len(centre)
    if n == 0:
        return np.zeros(0)
    i, _ = _pairs(centre, radius)
    full = np.pi * radius * radius / (size * size)
    return np.bincount(i, minlength=n) / full


def rod_like(vals: np.ndarray, max_spread: float = 0.10) -> np.ndarray:
    """Neighbourhoods that are one thin rod: long (l1 >= 3 l2), round across (l2 <= 3 l3), thin (sqrt l2 small)."""
    l1, l2, l3 = vals[:, 0], vals[:, 1], vals[:, 2]
    return (l1 >= 3.0 * l2) & (l2 <= 3.0 * np.maximum(l3, 1e-12)) & (np.sqrt(l2) <= max_spread)


def components_26(ijk: np.ndarray, link: float = 1.75) -> np.ndarray:
    """Labels of the cubes joined through touching neighbours (faces, edges, corners)."""
    from scipy.spatial import cKDTree

    from ..components import component_labels

    if not len(ijk):
        return np.zeros(0, np.int64)
    pairs = cKDTree(ijk.astype(np.float64)).query_pairs(link, output_type="ndarray")
    return component_labels(len(ijk), pairs)


class Grid:
    """Sums of points (count, coordinates, products) in cubes of a coarse grid, and stencil sums over
    neighbouring cubes: the local shape of a cloud at the cost of one lookup per neighbour cube."""

    def __init__(self, pts: np.ndarray, size: float, weights: np.ndarray | None = None):
        self.size = float(size)
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 3)
        ijk = np.floor(pts / size).astype(np.int64)
        self.lo = ijk.min(axis=0) - 3 if len(pts) else np.zeros(3, np.int64)
        self.dims = (ijk.max(axis=0) - self.lo + 4) if len(pts) else np.ones(3, np.int64)
        key = self._key(ijk)
        self.keys, inv = np.unique(key, return_inverse=True)
        inv = inv.ravel()
        self.of_point = inv
        n = len(self.keys)
        w = np.ones(len(pts)) if weights is None else np.asarray(weights, dtype=np.float64)
        self.ijk = self._ijk(self.keys)
        ref = (self.ijk + 0.5) * self.size  # sums about each cube's centre: no loss of precision
        rel = pts - ref[inv]
        self.n = np.bincount(inv, weights=w, minlength=n)
        self.s = np.stack([np.bincount(inv, weights=w * rel[:, k], minlength=n) for k in range(3)], axis=1)
        self.q = np.empty((n, 3, 3))
        for a in range(3):
            for b in range(a, 3):
                self.q[:, a, b] = self.q[:, b, a] = np.bincount(inv, weights=w * rel[:, a] * rel[:, b], minlength=n)
        self.ref = ref

    def _key(self, ijk):
        r = ijk - self.lo
        return (r[:, 0] * self.dims[1] + r[:, 1]) * self.dims[2] + r[:, 2]

    def _ijk(self, key):
        kz = key % self.dims[2]
        ky = (key // self.dims[2]) % self.dims[1]
        kx = key // (self.dims[1] * self.dims[2])
        return np.stack([kx, ky, kz], axis=1) + self.lo

    def lookup(self, ijk: np.ndarray) -> np.ndarray:
        """Index of the cube at each ``ijk`` (-1: empty or outside the grid)."""
        r = ijk - self.lo  # column by column (numpy's reductions over an (n, 3) array's rows are slow)
        r0, r1, r2 = r[:, 0], r[:, 1], r[:, 2]
        d0, d1, d2 = (int(d) for d in self.dims)
        inside = (r0 >= 0) & (r0 < d0) & (r1 >= 0) & (r1 < d1) & (r2 >= 0) & (r2 < d2)
        key = (r0 * d1 + r1) * d2 + r2
        key[~inside] = 0  # the key of the grid's first cube (an outside cube is -1 whatever it finds)
        at = np.searchsorted(self.keys, key)
        at = np.minimum(at, len(self.keys) - 1)
        ok = inside & (self.keys[at] == key) if len(self.keys) else np.zeros(len(ijk), bool)
        return np.where(ok, at, -1)

    def stencil_shape(self, reach: int):
        """Per cube: (eigenvalues desc (n,3), eigenvectors rows (n,3,3), weight (n,), centroid (n,3)) of the
        points in the cubes within ``reach`` cubes along each axis (a (2 reach + 1)^3 block)."""
        n = len(self.keys)
        N = np.zeros(n)
        S = np.zeros((n, 3))
        Q = np.zeros((n, 3, 3))
        r = np.arange(-reach, reach + 1)
        for dx in r:
            for dy in r:
                for dz in r:
                    j = self.lookup(self.ijk + [dx, dy, dz])
                    ok = np.flatnonzero(j >= 0)
                    jj = j[ok]
                    shift = (self.ref[jj] - self.ref[ok])  # neighbour's sums moved to this cube's centre
                    nj, sj = self.n[jj], self.s[jj]
                    N[ok] += nj
                    S[ok] += sj + nj[:, None] * shift
                    Q[ok] += self.q[jj] + sj[:, :, None] * shift[:, None, :] + shift[:, :, None] * sj[:, None, :] \
                        + nj[:, None, None] * shift[:, :, None] * shift[:, None, :]
        mean = S / np.maximum(N, 1e-12)[:, None]
        cov = Q / np.maximum(N, 1e-12)[:, None, None] - mean[:, :, None] * mean[:, None, :]
        vals, vecs = np.linalg.eigh(cov)
        return (np.maximum(vals[:, ::-1], 0.0), np.transpose(vecs[:, :, ::-1], (0, 2, 1)), N,
                mean + self.ref)

    def stencil_sum(self, values: np.ndarray, reach: int) -> np.ndarray:
        """Per cube: the sum of ``values`` (per cube) over the block within ``reach`` cubes."""
        out = np.zeros(len(self.keys))
        r = np.arange(-reach, reach + 1)
        for dx in r:
            for dy in r:
                for dz in r:
                    j = self.lookup(self.ijk + [dx, dy, dz])
                    ok = j >= 0
                    out[ok] += values[j[ok]]
        return out
