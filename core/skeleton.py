"""Stage 3 of the method: thin the kept voxels to a one-voxel-wide skeleton.

The kept voxels are written into a boolean volume cropped to their bounding
box plus a one-voxel empty border (the rest of the grid is empty and would
only cost time: the thinning sweeps the whole box on every pass), thinned
with scikit-image's compiled Lee thinning (Lee, Kashyap & Chu 1994, the 3-D
medial axis thinning; exactly what ``skeletonize(method="lee")`` runs after
padding, loaded without importing ``skimage.morphology``) and read back as
sparse grid indices.  The repair below uses numpy only (scipy is imported
just for the rare cases noted in its functions).

scikit-image's 3-D thinning (ported from ImageJ's Skeletonize3D) can delete
a whole connected piece whose cross-section is an even number of voxels
(a 2×2 or 4×4 bar vanishes; scikit-image issue #3757, still open in 0.26).
The same flaw eats free-ending branches: while re-checking its candidates
in scan order it removes voxels that have just become end points, so an
even-thick arm whose free end comes first in the scan (low indices) is
eaten back to the junction (the two low arms of a 2×2 plus vanish).  Two
repairs, both reported:

* every piece of the volume left without a skeleton voxel gets one back (a
  compact piece its most central voxel, an elongated piece the shortest
  26-connected path along its long axis, which is what the thinning gives
  for a bar);
* the volume is thinned a second time in reversed scan order (all axes
  flipped), which eats the *other* free ends, and every free-ending branch
  of that second skeleton that reaches more than one voxel beyond the first
  skeleton is grafted onto it (the run from the branch tip back to where it
  comes within two voxels of the first skeleton, joined to it through the
  voxel between them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .voxels import FilteredVoxels

_SMALL_PIECE = 8  # voxels; a deleted piece this small is restored as a single voxel


@dataclass
class Skeleton:
    """Skeleton voxels as grid indices (sorted by linear index)."""

    ijk: np.ndarray  # (S, 3) int64 grid indices
    box_lo: np.ndarray  # (3,) int64 grid index of the cropped box's first voxel
    box_shape: tuple[int, int, int]  # shape of the thinned volume
    restored_pieces: int = 0  # pieces the thinning deleted and that were put back
    grafted_branches: int = 0  # free-ending branches taken from the reversed-order thinning

    @property
    def n_voxels(self) -> int:
        return len(self.ijk)


def _piece_axis(coords: np.ndarray) -> np.ndarray:
    """Voxels standing for a deleted piece: its central voxel, or a path along its long axis."""
    from scipy import ndimage, sparse
    from scipy.sparse import csgraph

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


def _piece_labels(volume: np.ndarray, coords: np.ndarray) -> np.ndarray:
    """26-connected piece (0..n-1, in order of first voxel) of every voxel ``coords`` (sorted) of
    ``volume``: neighbour pairs looked up in the dense volume (padded by one voxel), then
    :func:`~towerskel.core.graph.connected_labels`."""
    from .graph import _HALF_OFFSETS, connected_labels

    padded = np.pad(volume, 1)
    ps = padded.shape
    s1, s2 = ps[1] * ps[2], ps[2]
    pflat = (coords[:, 0] + 1) * s1 + (coords[:, 1] + 1) * s2 + (coords[:, 2] + 1)  # ascending
    dense = padded.reshape(-1)
    us, vs = [], []
    for a, b, c in _HALF_OFFSETS:
        nb = pflat + (a * s1 + b * s2 + c)
        hit = np.flatnonzero(dense[nb])
        us.append(hit)
        vs.append(nb[hit])
    del padded, dense
    index = np.empty(len(pflat) and int(pflat[-1]) + 1, dtype=np.int32 if len(pflat) < 2**31 else np.int64)
    index[pflat] = np.arange(len(pflat), dtype=index.dtype)  # only read at the voxels
    u = np.concatenate(us)
    v = index[np.concatenate(vs)]  # the neighbour's number among the voxels
    return connected_labels(len(coords), u, v)


def restore_deleted_pieces(volume: np.ndarray, skeleton: np.ndarray, flat: np.ndarray | None = None) -> int:
    """Put back a skeleton for every 26-connected piece of ``volume`` that has none.

    ``skeleton`` (C-contiguous bool, same shape) is changed in place; returns
    the number of pieces restored.  ``flat`` may give the volume's voxels as
    ascending flat indices (saves a pass over the volume).
    """
    if not skeleton.flags.c_contiguous or skeleton.shape != volume.shape:
        raise ValueError("skeleton must be a C-contiguous array of the volume's shape")
    if flat is None:
        flat = np.flatnonzero(volume)
    if len(flat) == 0:
        return 0
    coords = np.stack(np.unravel_index(flat, volume.shape), axis=1).astype(np.int64)  # sorted: flat ascends
    lv = _piece_labels(volume, coords) + 1  # the piece (1..n) of every voxel, 26-connected
    n = int(lv.max())
    sk = skeleton.reshape(-1)  # a view: skeleton is C-contiguous
    has = np.zeros(n + 1, dtype=bool)
    has[lv[sk[flat]]] = True
    has[0] = True
    missing = np.flatnonzero(~has)
    if len(missing) == 0:
        return 0
    size = np.bincount(lv, minlength=n + 1)
    lost = np.zeros(n + 1, dtype=np.int8)
    lost[missing] = 1
    lost[missing[size[missing] > _SMALL_PIECE]] = 2
    where = lost[lv]
    # a tiny piece thins to one voxel (which the graph ignores anyway): keep its first voxel
    small = np.flatnonzero(where == 1)
    if len(small):
        _, first = np.unique(lv[small], return_index=True)
        sk[flat[small[first]]] = True
    big = np.flatnonzero(where == 2)
    if len(big):
        order = big[np.argsort(lv[big], kind="stable")]
        cut = np.flatnonzero(np.diff(lv[order])) + 1
        for part in np.split(order, cut):
            skeleton[tuple(_piece_axis(coords[part]).T)] = True
    return len(missing)


def _chebyshev_near(p1: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Chebyshev distance (0, 1, 2 or inf) from each voxel of ``q`` to the voxels ``p1`` (sorted, as
    ``np.argwhere`` gives them) and the index of the nearest, as ``cKDTree.query(p=inf,
    distance_upper_bound=2.5)`` returns them, plus a flag where several voxels of ``p1`` are
    equally near (the index is then the first of them; cKDTree may pick another:
    :func:`_kdtree_nearest`).  Lookups of the 125 offsets among the sorted keys.
    """
    lo = np.minimum(p1.min(axis=0), q.min(axis=0)) - 2
    span = np.maximum(p1.max(axis=0), q.max(axis=0)) - lo + 3
    s1, s2 = span[1] * span[2], span[2]
    key = (p1[:, 0] - lo[0]) * s1 + (p1[:, 1] - lo[1]) * s2 + (p1[:, 2] - lo[2])
    qk = (q[:, 0] - lo[0]) * s1 + (q[:, 1] - lo[1]) * s2 + (q[:, 2] - lo[2])
    m = len(key)
    dist = np.full(len(q), np.inf)
    nearest = np.full(len(q), m, dtype=np.int64)
    ties = np.zeros(len(q), dtype=bool)
    for d in (0, 1, 2):
        r = np.arange(-d, d + 1)
        offs = np.stack(np.meshgrid(r, r, r, indexing="ij"), axis=-1).reshape(-1, 3)
        offs = offs[np.abs(offs).max(axis=1) == d]
        todo = np.flatnonzero(np.isinf(dist))
        if len(todo) == 0:
            break
        found = np.zeros(len(todo), dtype=np.int64)
        first = np.full(len(todo), m, dtype=np.int64)
        for a, b, c in offs:
            want = qk[todo] + (a * s1 + b * s2 + c)
            pos = np.minimum(np.searchsorted(key, want), m - 1)
            hit = key[pos] == want
            found += hit
            first = np.where(hit & (first == m), pos, first)
        got = found > 0
        dist[todo[got]] = d
        nearest[todo[got]] = first[got]
        ties[todo[found > 1]] = True
    return dist, nearest, ties


def _bridge(volume, base, p1, tip, nearest):
    """The voxel halfway between the graft's ``tip`` and its nearest base voxel (two away), when
    it belongs to the volume and is not in ``base`` yet; else None.

    ``nearest`` None: several base voxels are two away.  When they all lead to
    the same outcome that is it; otherwise the one cKDTree returns decides
    (the rule this repair was written with).
    """
    def outcome(b):
        mid = tuple(int(v) for v in np.rint((tip + p1[b]) / 2.0))
        return mid if volume[mid] and not base[mid] else None

    if nearest is not None:
        return outcome(nearest)
    outcomes = {outcome(b) for b in np.flatnonzero(np.abs(p1 - tip).max(axis=1) == 2)}
    if len(outcomes) == 1:
        return outcomes.pop()
    return outcome(_kdtree_nearest(p1, tip))


def _kdtree_nearest(p1: np.ndarray, q: np.ndarray) -> int:
    """cKDTree's nearest voxel of ``p1`` to ``q`` (Chebyshev), where several are equally near."""
    from scipy.spatial import cKDTree

    return int(cKDTree(p1).query(q[None, :], p=np.inf, distance_upper_bound=2.5)[1][0])


def graft_free_branches(volume: np.ndarray, base: np.ndarray, other: np.ndarray, min_extra: int = 2) -> int:
    """Graft onto ``base`` (in place) the free-ending branches of ``other`` that ``base`` lacks.

    Both are skeletons of ``volume``.  For every link of ``other`` that ends
    in an end node, the run of voxels from that tip back to the last voxel
    within Chebyshev distance 2 of ``base`` is added when it is longer than
    ``min_extra`` voxels, plus the voxel bridging a one-voxel gap.  Returns
    the number of branches grafted.
    """
    from .graph import skeleton_graph

    p1 = np.argwhere(base)
    sg = skeleton_graph(other)
    if sg.n_links == 0 or len(p1) == 0:
        return 0
    dist, nearest, ties = _chebyshev_near(p1, sg.ijk)
    is_end = sg.node_end_cluster
    ijk = sg.ijk

    def node_voxels(node, touch):
        vox = sg.node_vox[sg.node_ptr[node]:sg.node_ptr[node + 1]]
        if is_end[node]:
            return vox
        return vox[np.abs(ijk[vox] - ijk[touch]).max(axis=1) <= 1][:1]  # the junction voxel it leaves from

    grafted = 0
    for k in np.flatnonzero(is_end[sg.links[:, 0]] | is_end[sg.links[:, 1]]):
        a, b = sg.links[k]
        chain = sg.link_voxels(k)
        first_b = sg.node_vox[sg.node_ptr[b]]
        first_a = sg.node_vox[sg.node_ptr[a]]
        seq = np.concatenate([node_voxels(a, chain[0] if len(chain) else first_b), chain,
                              node_voxels(b, chain[-1] if len(chain) else first_a)])
        near = np.flatnonzero(dist[seq] <= 2)
        if len(near) == 0:
            continue  # nowhere near the base skeleton: a whole piece, restored separately
        for tip_is_end, run in ((is_end[b], seq[near[-1]:]), (is_end[a], seq[:near[0] + 1][::-1])):
            if not tip_is_end or len(run) - 1 < min_extra:
                continue
            base[tuple(ijk[run].T)] = True
            if dist[run[0]] == 2:  # one empty voxel between the graft and the base: bridge it
                mid = _bridge(volume, base, p1, ijk[run[0]], None if ties[run[0]] else nearest[run[0]])
                if mid is not None:
                    base[mid] = True
            grafted += 1
    return grafted


_KERNEL = None


def _lee_kernel():
    """scikit-image's compiled Lee thinning, ``_compute_thin_image(padded) -> padded``.

    It is loaded from its extension file without running
    ``skimage.morphology``'s ``__init__`` (which imports scipy.ndimage and most
    of scikit-image: about half a second per process); when that fails the
    normal import is used.  The kernel thins a C-contiguous volume with a
    one-voxel empty border in place, exactly what ``skeletonize(method="lee")``
    calls after padding.
    """
    global _KERNEL
    if _KERNEL is None:
        name = "skimage.morphology._skeletonize_lee_cy"
        try:
            import importlib.machinery
            import importlib.util
            import os
            import sys

            mod = sys.modules.get(name)
            if mod is None:
                spec = importlib.util.find_spec("skimage")
                folder = os.path.join(spec.submodule_search_locations[0], "morphology")
                for suffix in importlib.machinery.EXTENSION_SUFFIXES:
                    path = os.path.join(folder, "_skeletonize_lee_cy" + suffix)
                    if os.path.exists(path):
                        break
                else:
                    raise ImportError(name)
                loader = importlib.machinery.ExtensionFileLoader(name, path)
                spec = importlib.util.spec_from_file_location(name, path, loader=loader)
                mod = importlib.util.module_from_spec(spec)
                loader.exec_module(mod)
                sys.modules[name] = mod  # a later ``import skimage.morphology`` reuses it
            _KERNEL = mod._compute_thin_image
        except Exception:  # any layout surprise: the public route
            from skimage.morphology._skeletonize_lee_cy import _compute_thin_image

            _KERNEL = _compute_thin_image
    return _KERNEL


def _thin_padded(padded: np.ndarray) -> np.ndarray:
    """Lee-thin a C-contiguous bool volume whose outer layer is empty (in place; returns it)."""
    out = np.asarray(_lee_kernel()(padded))
    return out if out.dtype == bool else out.astype(bool)


def _lee(volume: np.ndarray) -> np.ndarray:
    """``skimage.morphology.skeletonize(volume, method="lee")`` for a 3-D bool volume."""
    padded = np.pad(np.asarray(volume, dtype=bool), 1)
    return np.ascontiguousarray(_thin_padded(padded)[1:-1, 1:-1, 1:-1])


def _repair(volume: np.ndarray, out: np.ndarray, other: np.ndarray, flat=None) -> tuple[int, int]:
    restored = restore_deleted_pieces(volume, out, flat)
    grafted = graft_free_branches(volume, out, other)
    return restored, grafted


def thin_volume(volume: np.ndarray, return_restored: bool = False, repair: bool = True,
                flat: np.ndarray | None = None):
    """Lee 1994 3-D thinning of a boolean volume (scikit-image), repaired as described above.

    With ``return_restored`` also returns ``(pieces restored, branches grafted)``.
    ``repair=False`` gives scikit-image's result untouched.  ``flat`` may give
    the volume's voxels as ascending flat indices.
    """
    volume = np.asarray(volume, dtype=bool)
    if volume.ndim != 3:
        raise ValueError("thin_volume needs a 3-D volume")
    if not volume.any():
        out = np.zeros_like(volume)
        return (out, (0, 0)) if return_restored else out
    out = _lee(volume)
    if not repair:
        return (out, (0, 0)) if return_restored else out
    other = np.ascontiguousarray(_lee(volume[::-1, ::-1, ::-1])[::-1, ::-1, ::-1])
    counts = _repair(volume, out, other, flat)
    return (out, counts) if return_restored else out


def skeletonize_voxels(filtered: FilteredVoxels) -> Skeleton:
    """Thin the kept voxels of ``filtered`` (cropped to their bounding box).

    The same as :func:`thin_volume` on the cropped volume, but the two padded
    volumes the kernel needs (the box and its reversed copy) are written
    straight from the voxel indices, with no padding or flipping copies.
    """
    if filtered.n_kept == 0:
        return Skeleton(np.zeros((0, 3), dtype=np.int64), np.zeros(3, dtype=np.int64), (0, 0, 0))
    ijk = filtered.ijk()
    lo = ijk.min(axis=0)
    hi = ijk.max(axis=0)
    shape = tuple(int(v) for v in (hi - lo + 1))
    padded_shape = tuple(v + 2 for v in shape)
    rel = ijk - (lo - 1)  # padded coordinates
    del ijk
    vol = np.zeros(padded_shape, dtype=bool)
    vol[rel[:, 0], rel[:, 1], rel[:, 2]] = True
    flat = np.ravel_multi_index(tuple(rel.T), padded_shape)  # ascending: the kept voxels are in grid order
    rev = np.zeros(padded_shape, dtype=bool)  # the box with every axis reversed
    rev.reshape(-1)[vol.size - 1 - flat] = True
    inner = (slice(1, -1),) * 3
    sk = np.ascontiguousarray(_thin_padded(vol.copy())[inner])
    other = np.ascontiguousarray(_thin_padded(rev)[::-1, ::-1, ::-1][inner])
    del rev, flat
    # the repair works in box coordinates (its rounding is not shift-invariant)
    vol = np.ascontiguousarray(vol[inner])
    flat = np.ravel_multi_index(tuple((rel - 1).T), shape)
    del rel
    restored, grafted = _repair(vol, sk, other, flat)
    del vol, other
    flat = np.flatnonzero(sk)  # C order == grid linear order inside the box
    sub = np.stack(np.unravel_index(flat, shape), axis=1).astype(np.int64) + lo
    return Skeleton(sub, lo.astype(np.int64), shape, restored, grafted)
