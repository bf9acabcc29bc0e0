"""Stage 3 of the method: thin the kept voxels to a one-voxel-wide skeleton.

The kept voxels are written into a boolean volume cropped to their bounding
box (the rest of the grid is empty and would only cost time), thinned with
scikit-image's ``skeletonize`` (Lee, Kashyap & Chu 1994, the 3-D medial
axis thinning; scikit-image pads the volume by one voxel itself) and read
back as sparse grid indices.

scikit-image's 3-D thinning (ported from ImageJ's Skeletonize3D) can delete
a whole connected piece whose cross-section is an even number of voxels
(a 2×2 or 4×4 bar vanishes; scikit-image issue #3757, still open in 0.26).
Thinning never legitimately removes a piece entirely, so every piece of the
volume left without a skeleton voxel gets one back: a compact piece its
most central voxel, an elongated piece the shortest 26-connected path
through its voxels between its two geodesically farthest voxels (what the
thinning gives for a bar).  The number of pieces restored is reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scipy import ndimage
from scipy import sparse
from scipy.sparse import csgraph

from .voxels import FilteredVoxels

_STRUCT26 = np.ones((3, 3, 3), dtype=bool)
_SMALL_PIECE = 8  # voxels; a deleted piece this small is restored as a single voxel


@dataclass
class Skeleton:
    """Skeleton voxels as grid indices (sorted by linear index)."""

    ijk: np.ndarray  # (S, 3) int64 grid indices
    box_lo: np.ndarray  # (3,) int64 grid index of the cropped box's first voxel
    box_shape: tuple[int, int, int]  # shape of the thinned volume
    restored_pieces: int = 0  # pieces the thinning deleted and that were put back

    @property
    def n_voxels(self) -> int:
        return len(self.ijk)


def _piece_axis(coords: np.ndarray) -> np.ndarray:
    """Voxels standing for a deleted piece: its central voxel, or a path along its long axis."""
    from .graph import _neighbour_pairs, sort_voxels

    coords = sort_voxels(coords)
    n = len(coords)
    p = coords.astype(np.float64)
    mean = p.mean(axis=0)
    off_axis = ((p - mean) ** 2).sum(axis=1)
    if n <= _SMALL_PIECE:
        return coords[[int(np.argmin(off_axis))]]
    # depth of every voxel (distance to the piece's boundary) and the principal direction
    lo = coords.min(axis=0) - 1
    box = np.zeros(tuple(coords.max(axis=0) - lo + 2), dtype=bool)
    rel = coords - lo
    box[tuple(rel.T)] = True
    depth = ndimage.distance_transform_edt(box)[tuple(rel.T)]
    direction = np.linalg.svd(p - mean, full_matrices=False)[2][0]
    t = (p - mean) @ direction
    off_axis = (((p - mean) - t[:, None] * direction) ** 2).sum(axis=1)
    if t.max() - t.min() <= 2.0 * depth.max() + 1.0:  # compact: thins to a point
        return coords[[int(np.lexsort((off_axis, -depth))[0])]]

    def central(sel):
        idx = np.flatnonzero(sel)
        return int(idx[np.lexsort((off_axis[idx], -depth[idx]))[0]])

    a = central(t <= t.min() + 1.0)
    b = central(t >= t.max() - 1.0)
    u, v = _neighbour_pairs(coords)
    w = np.sqrt(((coords[u] - coords[v]) ** 2).sum(axis=1).astype(np.float64))
    g = sparse.coo_matrix((w, (u, v)), shape=(n, n)).tocsr()
    _, pred = csgraph.dijkstra(g, directed=False, indices=a, return_predecessors=True)
    path = [b]
    while path[-1] != a and pred[path[-1]] >= 0:
        path.append(int(pred[path[-1]]))
    return coords[np.array(path[::-1])]


def restore_deleted_pieces(volume: np.ndarray, skeleton: np.ndarray) -> int:
    """Put back a skeleton for every 26-connected piece of ``volume`` that has none.

    ``skeleton`` (C-contiguous bool, same shape) is changed in place; returns
    the number of pieces restored.
    """
    if not skeleton.flags.c_contiguous or skeleton.shape != volume.shape:
        raise ValueError("skeleton must be a C-contiguous array of the volume's shape")
    lab, n = ndimage.label(volume, structure=_STRUCT26)
    if n == 0:
        return 0
    has = np.zeros(n + 1, dtype=bool)
    has[lab[skeleton]] = True
    has[0] = True
    missing = np.flatnonzero(~has)
    if len(missing) == 0:
        return 0
    size = np.bincount(lab.ravel(), minlength=n + 1)
    small = missing[size[missing] <= _SMALL_PIECE]
    if len(small):
        # a tiny piece thins to one voxel (which the graph ignores anyway): keep its first voxel
        is_small = np.zeros(n + 1, dtype=bool)
        is_small[small] = True
        flat = np.flatnonzero(is_small[lab.ravel()])
        _, first = np.unique(lab.ravel()[flat], return_index=True)
        skeleton.reshape(-1)[flat[first]] = True  # skeleton is C-contiguous: a view
    large = missing[size[missing] > _SMALL_PIECE]
    if len(large):
        boxes = ndimage.find_objects(lab)
        for c in large:
            sl = boxes[c - 1]
            sub = np.argwhere(lab[sl] == c) + np.array([s.start for s in sl])
            axis = _piece_axis(sub)
            skeleton[tuple(axis.T)] = True
    return len(missing)


def thin_volume(volume: np.ndarray, return_restored: bool = False):
    """Lee 1994 3-D thinning of a boolean volume (scikit-image), deleted pieces restored."""
    from skimage.morphology import skeletonize

    volume = np.asarray(volume, dtype=bool)
    if volume.ndim != 3:
        raise ValueError("thin_volume needs a 3-D volume")
    if not volume.any():
        out = np.zeros_like(volume)
        return (out, 0) if return_restored else out
    out = np.ascontiguousarray(skeletonize(volume, method="lee"), dtype=bool)
    restored = restore_deleted_pieces(volume, out)
    return (out, restored) if return_restored else out


def skeletonize_voxels(filtered: FilteredVoxels) -> Skeleton:
    """Thin the kept voxels of ``filtered`` (cropped to their bounding box)."""
    if filtered.n_kept == 0:
        return Skeleton(np.zeros((0, 3), dtype=np.int64), np.zeros(3, dtype=np.int64), (0, 0, 0))
    ijk = filtered.ijk()
    lo = ijk.min(axis=0)
    hi = ijk.max(axis=0)
    shape = tuple(int(v) for v in (hi - lo + 1))
    vol = np.zeros(shape, dtype=bool)
    rel = ijk - lo
    vol[rel[:, 0], rel[:, 1], rel[:, 2]] = True
    del rel, ijk
    sk, restored = thin_volume(vol, return_restored=True)
    del vol
    flat = np.flatnonzero(sk)  # C order == grid linear order inside the box
    sub = np.stack(np.unravel_index(flat, shape), axis=1).astype(np.int64) + lo
    return Skeleton(sub, lo.astype(np.int64), shape, restored)
