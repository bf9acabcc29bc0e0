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
    lab = component_labels(n, neighbour_pairs(ijk) if pairs is None else pairs)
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
    parts = voxel_parts(grid.ijk(keep), grid.counts[keep], grid.resolution, pairs=grid.pairs_within(keep))
    small = (parts.extent < min_extent) | (parts.points < min_points)
    drop = small[parts.labels] if parts.n_parts else np.zeros(0, dtype=bool)
    out = FilteredVoxels(grid=grid, threshold=filtered.threshold, keep=keep[~drop])
    return out, PartRemoval(min_extent=float(min_extent), min_points=int(min_points), parts_before=parts.n_parts,
                            parts_removed=int(small.sum()), voxels_removed=int(drop.sum()),
                            points_removed=int(grid.counts[keep[drop]].sum()))
