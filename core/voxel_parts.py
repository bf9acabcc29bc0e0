"""Connected parts of a set of voxels, and the removal of small parts (noise) before thinning.

Two voxels touch when they share a face, an edge or a corner (26-connectivity,
as the thinning and the skeleton graph see them).  Everything here works on
the sparse voxel lists of :class:`~towerskel.core.voxels.VoxelGrid` — sorted
linear indices — with ``searchsorted`` over the 13 forward neighbour offsets,
so the cost is linear in the voxels (times a logarithm), never in the grid's
bounding box.

:func:`remove_small_parts` is the pipeline's noise removal: after the
threshold, parts of the kept voxels whose bounding box is shorter than
``min_extent`` metres (along its diagonal) or that hold fewer than
``min_points`` points are dropped.  Scattered outliers and detached sky blobs
form exactly such parts, while a tower's members form parts metres long.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .components import component_labels

#: the 13 forward offsets (di, dj, dk) of the 26-neighbourhood (each neighbour pair found once)
FORWARD_OFFSETS = np.array([(di, dj, dk) for di in (-1, 0, 1) for dj in (-1, 0, 1) for dk in (-1, 0, 1)
                            if (di, dj, dk) > (0, 0, 0)], dtype=np.int64)


def neighbour_pairs(ijk: np.ndarray, dims=None, presorted: bool = False) -> np.ndarray:
    """(m, 2) indices into ``ijk`` (n, 3 integer voxel indices) of the 26-adjacent pairs, each once
    (int32 below 2**31 voxels).

    ``dims``: the grid's size when every index lies in ``0 .. dims - 1`` (saves a pass over ``ijk``);
    ``presorted``: the rows are already in (i, j, k) order, as :meth:`VoxelGrid.ijk` gives them.
    """
    ijk = np.asarray(ijk, dtype=np.int64).reshape(-1, 3)
    n = len(ijk)
    if n < 2:
        return np.zeros((0, 2), dtype=np.int64)
    if dims is None:
        lo = ijk.min(axis=0)
        p = ijk - lo + 1  # padded: a neighbour index never wraps to another row
        dims = p.max(axis=0) + 2
    else:
        p = ijk + 1
        dims = np.asarray(dims, dtype=np.int64) + 2
    keys = (p[:, 0] * dims[1] + p[:, 1]) * dims[2] + p[:, 2]
    if presorted:
        order, skeys = None, keys
    else:
        order = np.argsort(keys, kind="stable")
        skeys = keys[order]
    rows, cols = forward_hits(skeys, int(dims[1]) * int(dims[2]), int(dims[2]))
    out = np.empty((len(rows), 2), dtype=np.int32 if n < 2**31 else np.int64)  # int32: half the memory
    if order is None:
        out[:, 0], out[:, 1] = rows, cols
    else:
        out[:, 0], out[:, 1] = order[rows], order[cols]
    return out


def forward_hits(keys: np.ndarray, s1: int, s2: int) -> tuple[np.ndarray, np.ndarray]:
    """The 26-adjacent pairs ``(u, v)`` of voxels with ascending, distinct keys ``i * s1 + j * s2 + k``
    (a layout with an empty layer around the voxels: no step of one voxel wraps around).

    The pairs come offset by offset in the order of :data:`FORWARD_OFFSETS`
    (``keys[v] = keys[u] + step``), each offset's pairs by ascending ``u``:
    what one ``searchsorted`` per offset gives.  The three offsets that differ
    only in their last step (``dk`` = -1, 0, 1) need one search between them:
    the keys are distinct and ascending, so the voxel one step further along
    the row is the next key or absent; the first offset, ``(0, 0, 1)``, needs
    none.
    """
    n = len(keys)
    if n < 2:
        z = np.zeros(0, dtype=np.int64)
        return z, z
    ext = np.empty(n + 1, dtype=np.int64)  # a sentinel past the end: every position below is valid
    ext[:n] = keys
    ext[n] = np.iinfo(np.int64).max
    rows = [np.flatnonzero(keys[1:] == keys[:-1] + 1)]
    cols = [rows[0] + 1]
    for di, dj in ((0, 1), (1, -1), (1, 0), (1, 1)):
        want = keys + (di * s1 + dj * s2 - 1)
        pos = np.searchsorted(keys, want)
        for _ in range(3):  # dk = -1, 0, 1
            hit = ext[pos] == want
            u = np.flatnonzero(hit)
            rows.append(u)
            cols.append(pos[u])
            pos += hit
            want += 1
    return np.concatenate(rows), np.concatenate(cols)


@dataclass(frozen=True)
class Runs:
    """Voxels (sorted grid keys ``(i * ny + j) * nz + k``) as runs along ``k`` and the 26-adjacent
    pairs of runs: a run is adjacent to a run of one of the four forward neighbour rows
    (``(i, j+1)``, ``(i+1, j-1)``, ``(i+1, j)``, ``(i+1, j+1)``) when their ``k`` spans come within one
    voxel.  The runs are connected within, so the voxels' 26-connected parts are the runs' parts:
    a few runs per member section instead of 13 neighbour offsets per voxel."""

    of_voxel: np.ndarray  # (n,) run of each voxel
    length: np.ndarray  # (R,) voxels per run
    pairs: np.ndarray  # (m, 2) adjacent runs, each pair once

    @property
    def n_runs(self) -> int:
        return len(self.length)


def voxel_runs(keys: np.ndarray, dims) -> Runs:
    """The runs of the voxels with ascending, distinct grid keys ``keys`` in a grid of ``dims``."""
    keys = np.asarray(keys, dtype=np.int64)
    _, ny, nz = (int(d) for d in dims)
    n = len(keys)
    if n == 0:
        z = np.zeros(0, dtype=np.int64)
        return Runs(z, z, np.zeros((0, 2), dtype=np.int64))
    row, k = np.divmod(keys, nz)
    brk = np.empty(n, dtype=bool)
    brk[0] = True
    np.not_equal(keys[1:], keys[:-1] + 1, out=brk[1:])  # the next key along k (a row change breaks too:
    brk[1:] |= row[1:] != row[:-1]  # k = nz - 1 then 0 of the next row are consecutive keys)
    start = np.flatnonzero(brk)
    end = np.r_[start[1:], n] - 1
    dtype = np.int32 if n < 2**31 else np.int64
    of_voxel = (np.cumsum(brk) - 1).astype(dtype)
    r_row, k0, k1 = row[start], k[start], k[end]
    first, last = keys[start], keys[end]  # both ascending: runs are disjoint and in key order
    j = r_row % ny
    rows_a, rows_b = [], []
    for di, dj in ((0, 1), (1, -1), (1, 0), (1, 1)):
        ok = np.flatnonzero((j + dj >= 0) & (j + dj < ny))  # no step off the row's end into the next row
        base = (r_row[ok] + di * ny + dj) * nz
        lo = np.searchsorted(last, base + np.maximum(k0[ok] - 1, 0), side="left")
        hi = np.searchsorted(first, base + np.minimum(k1[ok] + 1, nz - 1), side="right")
        cnt = np.maximum(hi - lo, 0)
        a = np.repeat(ok, cnt)
        b = np.repeat(lo - np.cumsum(cnt) + cnt, cnt) + np.arange(int(cnt.sum()))
        rows_a.append(a)
        rows_b.append(b)
    pairs = np.empty((sum(len(a) for a in rows_a), 2), dtype=dtype)
    pairs[:, 0] = np.concatenate(rows_a)
    pairs[:, 1] = np.concatenate(rows_b)
    return Runs(of_voxel, (end - start + 1).astype(np.int64), pairs)


def voxel_labels(ijk: np.ndarray, dims=None) -> np.ndarray:
    """The 26-connected part of each voxel of ``ijk`` (n, 3), numbered as :func:`component_labels`
    numbers them for the voxels' neighbour pairs (the part of voxel 0 is 0, new labels in voxel order),
    computed on the voxels' runs (:func:`voxel_runs`)."""
    ijk = np.asarray(ijk, dtype=np.int64).reshape(-1, 3)
    n = len(ijk)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    if dims is None:
        lo = ijk.min(axis=0)
        ijk = ijk - lo
        dims = ijk.max(axis=0) + 1
    _, ny, nz = (int(d) for d in dims)
    keys = (ijk[:, 0] * ny + ijk[:, 1]) * nz + ijk[:, 2]
    order = None
    if n > 1 and not np.all(keys[1:] > keys[:-1]):
        order = np.argsort(keys, kind="stable")
        keys = keys[order]
    runs = voxel_runs(keys, dims)
    lab = component_labels(runs.n_runs, runs.pairs)[runs.of_voxel]
    if order is not None:
        out = np.empty(n, dtype=np.int64)
        out[order] = lab
        lab = out
        # renumber in the voxels' own order (the first voxel of each part, in input order)
        first = np.full(int(lab.max()) + 1, n, dtype=np.int64)
        np.minimum.at(first, lab, np.arange(n))
        rank = np.empty(len(first), dtype=np.int64)
        rank[np.argsort(first, kind="stable")] = np.arange(len(first))
        lab = rank[lab]
    return lab


def isolated_voxels(keys: np.ndarray, dims) -> np.ndarray:
    """Whether each voxel (ascending, distinct grid keys) has no occupied 26-neighbour."""
    runs = voxel_runs(keys, dims)
    touched = np.zeros(runs.n_runs, dtype=bool)
    touched[runs.pairs.ravel()] = True
    return ((runs.length == 1) & ~touched)[runs.of_voxel]


@dataclass(frozen=True)
class Parts:
    """Connected parts of a voxel set: each voxel's label and, per part, its voxels, points and extent."""

    labels: np.ndarray  # (n,) part of each voxel
    voxels: np.ndarray  # (k,) voxels per part
    points: np.ndarray  # (k,) points per part
    extent: np.ndarray  # (k,) bounding-box diagonal per part, metres (voxel centres, plus one voxel side)

    @property
    def n_parts(self) -> int:
        return len(self.voxels)


def voxel_parts(ijk: np.ndarray, counts: np.ndarray, resolution: float, pairs: np.ndarray | None = None) -> Parts:
    """The 26-connected parts of the voxels ``ijk`` holding ``counts`` points each."""
    ijk = np.asarray(ijk, dtype=np.int64).reshape(-1, 3)
    n = len(ijk)
    if n == 0:
        z = np.zeros(0, dtype=np.int64)
        return Parts(z, z, z, np.zeros(0))
    lab = voxel_labels(ijk) if pairs is None else component_labels(n, pairs)
    k = int(lab.max()) + 1
    order = np.argsort(lab, kind="stable")
    starts = np.flatnonzero(np.r_[True, lab[order][1:] != lab[order][:-1]])
    sorted_ijk = ijk[order]
    lo = np.minimum.reduceat(sorted_ijk, starts, axis=0)  # labels are 0..k-1, every one present
    hi = np.maximum.reduceat(sorted_ijk, starts, axis=0)
    extent = np.linalg.norm((hi - lo + 1).astype(np.float64), axis=1) * resolution
    return Parts(labels=lab, voxels=np.bincount(lab, minlength=k),
                 points=np.bincount(lab, weights=np.asarray(counts, dtype=np.float64), minlength=k).astype(np.int64),
                 extent=extent)


@dataclass(frozen=True)
class PartRemoval:
    """What :func:`remove_small_parts` dropped."""

    min_extent: float
    min_points: int
    parts_before: int
    parts_removed: int
    voxels_removed: int
    points_removed: int

    def as_dict(self) -> dict:
        return {"min_part_extent_m": self.min_extent, "min_part_points": self.min_points,
                "parts_before": self.parts_before, "parts_removed": self.parts_removed,
                "voxels_removed": self.voxels_removed, "points_removed": self.points_removed}


def remove_small_parts(filtered, min_extent: float, min_points: int = 0):
    """``filtered`` (a :class:`FilteredVoxels`) without its parts shorter than ``min_extent`` metres
    or holding fewer than ``min_points`` points. Returns (new FilteredVoxels, :class:`PartRemoval`)."""
    from .voxels import FilteredVoxels

    grid = filtered.grid
    keep = filtered.keep
    parts = grid.parts_of(filtered)  # found by the automatic threshold on these voxels (the same function)
    if parts is None:
        parts = voxel_parts(grid.ijk(keep), grid.counts[keep], grid.resolution)
    small = (parts.extent < min_extent) | (parts.points < min_points)
    drop = small[parts.labels] if parts.n_parts else np.zeros(0, dtype=bool)
    out = FilteredVoxels(grid=grid, threshold=filtered.threshold, keep=keep[~drop])
    return out, PartRemoval(min_extent=float(min_extent), min_points=int(min_points), parts_before=parts.n_parts,
                            parts_removed=int(small.sum()), voxels_removed=int(drop.sum()),
                            points_removed=int(grid.counts[keep[drop]].sum()))
