"""Stage 3 of the method: thin the kept voxels to a one-voxel-wide skeleton.

The kept voxels are written into a boolean volume cropped to their bounding
box plus a one-voxel empty border (the rest of the grid is empty and would
only cost time: the thinning sweeps the whole box on every pass), thinned
with scikit-image's compiled Lee thinning (Lee, Kashyap & Chu 1994, the 3-D
medial axis thinning; exactly what ``skeletonize(method="lee")`` runs after
padding, loaded without importing ``skimage.morphology``) and read back as
sparse grid indices.  The two thinnings (the second in reversed scan order,
see below) run at the same time on two cores, each in its own dense box
(scikit-image's kernel releases the GIL); on one core, or for a box too big
to have twice, one dense box serves both in turn: it holds the kept voxels,
is thinned in place, emptied at the skeleton voxels and refilled in reversed
order for the second thinning.  The boxes are freed before the repair.  The repair works on sorted
voxel lists with whole-array numpy operations (its cost grows with the
voxels, not the box, and with no Python loop per piece, link or voxel);
scipy is imported only for the rare cases noted in its functions.

Before the box is allocated :func:`towerskel.core.budget.check_skeletonize`
refuses a box or voxel count whose memory or work is beyond the limits.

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

import os
import time
from dataclasses import dataclass, field

import numpy as np

from .budget import check_skeletonize
from .voxels import FilteredVoxels

_SMALL_PIECE = 8  # voxels; a deleted piece this small is restored as a single voxel

#: Voxels per batch of deleted pieces whose axis paths one Dijkstra call finds (memory of a
#: call: pieces x voxels of the batch x 12 bytes).
_PATH_BATCH = 2048


@dataclass
class Skeleton:
    """Skeleton voxels as grid indices (sorted by linear index)."""

    ijk: np.ndarray  # (S, 3) int64 grid indices
    box_lo: np.ndarray  # (3,) int64 grid index of the cropped box's first voxel
    box_shape: tuple[int, int, int]  # shape of the thinned volume
    restored_pieces: int = 0  # pieces the thinning deleted and that were put back
    grafted_branches: int = 0  # free-ending branches taken from the reversed-order thinning
    seconds: dict = field(default_factory=dict)  # "thin" (both thinnings) and "repair"

    @property
    def n_voxels(self) -> int:
        return len(self.ijk)


class _Box:
    """The voxels of a volume as sorted keys.

    Voxels are given in box coordinates (those of the volume); a voxel's
    *key* is its flat index in the volume bordered by one empty voxel, so keys
    ascend in the voxels' lexicographic order, a neighbour's key is the
    voxel's plus a fixed step and no step of one voxel wraps around.  The
    thinning kernel works on that bordered volume, so its flat indices are
    these keys.
    """

    def __init__(self, shape, keys: np.ndarray | None = None):
        self.shape = np.array(shape, dtype=np.int64)
        self.padded_shape = tuple(int(v) + 2 for v in shape)
        ps = self.padded_shape
        self.mul = np.array([ps[1] * ps[2], ps[2], 1], dtype=np.int64)
        self.keys = np.zeros(0, dtype=np.int64) if keys is None else keys  # the volume's voxels, ascending

    @classmethod
    def of(cls, volume: np.ndarray) -> "_Box":
        box = cls(volume.shape)
        box.keys = box.key(np.argwhere(volume))
        return box

    def key(self, ijk: np.ndarray) -> np.ndarray:
        """Keys of voxels within one voxel of the box."""
        return (ijk + 1) @ self.mul

    def coords(self, keys: np.ndarray) -> np.ndarray:
        return np.stack(np.unravel_index(keys, self.padded_shape), axis=1).astype(np.int64) - 1

    def contains(self, ijk: np.ndarray) -> np.ndarray:
        """Whether each voxel (any shape ``(..., 3)``) belongs to the volume; outside the box: no."""
        inside = ((ijk >= 0) & (ijk < self.shape)).all(axis=-1)
        return inside & (_lookup(self.keys, np.where(inside, self.key(ijk), -1)) >= 0)


def _cube(reach: int) -> np.ndarray:
    """All offsets with every coordinate in -reach..reach, in lexicographic order."""
    r = np.arange(-reach, reach + 1)
    return np.stack(np.meshgrid(r, r, r, indexing="ij"), axis=-1).reshape(-1, 3)


_NEAR1 = _cube(1)  # the voxel itself and its 26 neighbours
_RING2 = _cube(2)[np.abs(_cube(2)).max(axis=1) == 2]  # the 98 voxels at Chebyshev distance 2


def _lookup(keys: np.ndarray, want: np.ndarray) -> np.ndarray:
    """Position of every ``want`` among the ascending ``keys``, -1 where it is absent."""
    if len(keys) == 0:
        return np.full(np.shape(want), -1, dtype=np.int64)
    pos = np.minimum(np.searchsorted(keys, want), len(keys) - 1)
    return np.where(keys[pos] == want, pos, -1)


def _firsts(order: np.ndarray, group: np.ndarray) -> np.ndarray:
    """The first entry of ``order`` in every group (``group[order]`` non-decreasing)."""
    g = group[order]
    return order[np.r_[True, g[1:] != g[:-1]]] if len(order) else order


def _depth_squared(box: _Box, coords: np.ndarray) -> np.ndarray:
    """Squared distance from every voxel ``coords`` of the volume to the nearest voxel outside it.

    Beyond the box counts as outside.  This is the square of
    ``scipy.ndimage.distance_transform_edt`` on any piece's bounding box
    padded by one empty voxel: the nearest voxel outside a piece is never a
    voxel of another piece (the voxel one step from it towards the piece
    would be nearer and, touching the other piece, in neither), and no voxel
    beyond the box is nearer than the box's empty border.  Found by looking up
    shells of offsets of growing length, for all voxels at once.
    """
    d2 = np.zeros(len(coords), dtype=np.int64)
    todo = np.arange(len(coords))
    done, reach = 0, 2
    while len(todo):
        offs = _cube(reach)
        n2 = (offs ** 2).sum(axis=1)
        for s in np.unique(n2[(n2 > done) & (n2 <= reach * reach)]):
            hit = ~box.contains(coords[todo][:, None, :] + offs[n2 == s][None, :, :]).all(axis=1)
            d2[todo[hit]] = s
            todo = todo[~hit]
            if len(todo) == 0:
                break
        done, reach = reach * reach, 2 * reach
    return d2


def _shortest_paths(coords: np.ndarray, start: np.ndarray, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """The voxels of the shortest 26-connected path from ``src`` to ``dst`` in every piece.

    ``coords`` holds the pieces one after the other (``start``: their
    offsets), each piece's voxels in lexicographic order; ``src``/``dst``
    index ``coords``, one of each per piece.  An edge weighs the distance
    between the voxel centres.  scipy's Dijkstra runs on batches of pieces
    with one source per piece: each run only reaches its own piece, whose
    rows of the batch's sparse graph hold the same neighbours in the same
    order as the graph of that piece alone (the numbering is monotone within a
    piece), so every path, ties included, is the one a run on the piece alone
    returns.
    """
    from scipy import sparse

    from . import csgraph  # scipy's Dijkstra without the package's __init__ (scipy.linalg)
    from .graph import _neighbour_pairs

    order = np.lexsort((coords[:, 2], coords[:, 1], coords[:, 0]))
    u, v = _neighbour_pairs(coords[order])  # never joins two pieces: they do not touch
    u, v = order[u], order[v]  # the pieces' numbering, still u < v within a piece
    w = np.sqrt(((coords[u] - coords[v]) ** 2).sum(axis=1).astype(np.float64))
    n_pieces = len(start) - 1
    piece_of_edge = np.searchsorted(start, u, side="right") - 1
    by_piece = np.argsort(piece_of_edge, kind="stable")
    edge_ptr = np.searchsorted(piece_of_edge[by_piece], np.arange(n_pieces + 1))
    out = []
    k = 0
    while k < n_pieces:  # batches of about _PATH_BATCH voxels (a bigger piece on its own)
        stop = min(n_pieces, max(k + 1, int(np.searchsorted(start, start[k] + _PATH_BATCH, side="right")) - 1))
        lo, n = start[k], start[stop] - start[k]
        e = by_piece[edge_ptr[k]:edge_ptr[stop]]
        g = sparse.coo_matrix((w[e], (u[e] - lo, v[e] - lo)), shape=(n, n)).tocsr()
        a, b = src[k:stop] - lo, dst[k:stop] - lo
        _, pred = csgraph.dijkstra(g, directed=False, indices=a, return_predecessors=True)
        cur = b.copy()
        got = [b]
        going = np.flatnonzero(cur != a)
        while len(going):  # walk every path back from dst, one step per round
            nxt = pred[going, cur[going]]
            going = going[nxt >= 0]
            cur[going] = nxt[nxt >= 0]
            got.append(cur[going])
            going = going[cur[going] != a[going]]
        out.append(np.concatenate(got) + lo)
        k = stop
    return coords[np.concatenate(out)] if out else coords[:0]


def _piece_axes(box: _Box, coords: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Voxels standing for deleted pieces: a compact piece's most central voxel, an elongated
    piece's shortest 26-connected path along its long axis.

    ``coords`` holds the pieces (each more than ``_SMALL_PIECE`` voxels) one
    after the other, ``start`` their offsets, each piece's voxels in
    lexicographic order.  A voxel's depth is its distance to the piece's
    boundary, the long axis the principal direction of the voxel centres.
    The SVD and the projections run on stacks of the pieces of one size
    (numpy makes the same LAPACK and BLAS call per piece as for a piece
    alone, so the numbers are those of a piece-by-piece computation).
    """
    k = len(start) - 1
    n = np.diff(start)
    piece = np.repeat(np.arange(k), n)
    p = coords.astype(np.float64)
    sums = np.stack([np.bincount(piece, weights=p[:, c], minlength=k) for c in range(3)], axis=1)
    q = p - (sums / n[:, None])[piece]  # exact sums of whole numbers: numpy's mean
    depth = np.sqrt(_depth_squared(box, coords).astype(np.float64))
    direction = np.empty((k, 3))
    t = np.empty(len(p))
    for size in np.unique(n):
        ks = np.flatnonzero(n == size)
        rows = (start[ks][:, None] + np.arange(size)).reshape(-1)
        stack = q[rows].reshape(len(ks), size, 3)
        d = np.ascontiguousarray(np.linalg.svd(stack, full_matrices=False)[2][:, 0, :])
        direction[ks] = d
        t[rows] = np.matmul(stack, d[:, :, None]).reshape(-1)
    off_axis = ((q - t[:, None] * direction[piece]) ** 2).sum(axis=1)
    first = start[:-1]
    t_min, t_max = np.minimum.reduceat(t, first), np.maximum.reduceat(t, first)
    compact = t_max - t_min <= 2.0 * np.maximum.reduceat(depth, first) + 1.0  # thins to a point

    def central(sel):
        """Per piece with voxels in ``sel``: the deepest, then nearest the axis, then first."""
        idx = np.flatnonzero(sel)
        return _firsts(idx[np.lexsort((off_axis[idx], -depth[idx], piece[idx]))], piece)

    out = [coords[central(compact[piece])]]
    long = ~compact[piece]
    if long.any():
        a = central(long & (t <= (t_min + 1.0)[piece]))
        b = central(long & (t >= (t_max - 1.0)[piece]))
        keep = np.flatnonzero(long)  # the elongated pieces' voxels, renumbered
        new = np.full(len(coords), -1, dtype=np.int64)
        new[keep] = np.arange(len(keep))
        sub_start = np.zeros(int((~compact).sum()) + 1, dtype=np.int64)
        np.cumsum(n[~compact], out=sub_start[1:])
        out.append(_shortest_paths(coords[keep], sub_start, new[a], new[b]))
    return np.concatenate(out)


def _piece_labels(volume, coords: np.ndarray) -> np.ndarray:
    """26-connected piece (0..n-1, in order of first voxel) of every voxel ``coords`` (sorted) of
    ``volume`` (a :class:`_Box`, or a 3-D bool array).

    Computed on runs: the voxels one after the other along the last axis
    form a run and are connected.  Two runs in neighbouring rows touch when
    their extents, widened by one voxel, overlap; the runs a run touches in
    each of the four rows after it (half of the eight neighbouring rows) are
    a range of the sorted runs found by two binary searches.  Then
    :func:`~towerskel.core.graph.connected_labels` on the runs.
    """
    from .graph import connected_labels

    box = volume if isinstance(volume, _Box) else _Box(np.shape(volume))
    keys = box.key(coords)  # ascending
    n = len(keys)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    brk = np.flatnonzero(np.diff(keys) != 1) + 1  # the border keeps runs within their rows
    first, last = keys[np.r_[0, brk]], keys[np.r_[brk - 1, n - 1]]
    n_runs = len(first)
    us, vs = [], []
    for a, b in ((0, 1), (1, -1), (1, 0), (1, 1)):
        step = a * box.mul[0] + b * box.mul[1]
        lo = np.searchsorted(last, first + step - 1)  # the first run ending at or after the reach
        hi = np.searchsorted(first, last + step + 1, side="right")  # past the last starting before its end
        cnt = np.maximum(hi - lo, 0)
        us.append(np.repeat(np.arange(n_runs), cnt))
        vs.append(np.repeat(lo - (np.cumsum(cnt) - cnt), cnt) + np.arange(int(cnt.sum())))
    labels = connected_labels(n_runs, np.concatenate(us), np.concatenate(vs))
    return np.repeat(labels, np.diff(np.r_[0, brk, n]))


def _keys_of_flat(shape, flat: np.ndarray) -> np.ndarray:
    """Keys of the voxels given as flat indices of a volume of ``shape``."""
    box = _Box(shape)
    return box.key(np.stack(np.unravel_index(flat, shape), axis=1).astype(np.int64))


def _restore_keys(box: _Box, skel: np.ndarray) -> tuple[np.ndarray, int]:
    """Keys of the voxels that give every piece of ``box`` without a skeleton voxel one back, and
    the number of such pieces.  ``skel``: ascending keys of the skeleton's voxels."""
    kept = box.keys
    if len(kept) == 0:
        return kept[:0], 0
    coords = box.coords(kept)
    lv = _piece_labels(box, coords) + 1  # the piece (1..n) of every voxel, 26-connected
    n = int(lv.max())
    has = np.zeros(n + 1, dtype=bool)
    has[lv[np.searchsorted(kept, skel)]] = True
    has[0] = True
    missing = np.flatnonzero(~has)
    if len(missing) == 0:
        return kept[:0], 0
    size = np.bincount(lv, minlength=n + 1)
    lost = np.zeros(n + 1, dtype=np.int8)
    lost[missing] = 1
    lost[missing[size[missing] > _SMALL_PIECE]] = 2
    where = lost[lv]
    out = []
    # a tiny piece thins to one voxel (which the graph ignores anyway): keep its first voxel
    small = np.flatnonzero(where == 1)
    if len(small):
        _, first = np.unique(lv[small], return_index=True)
        out.append(kept[small[first]])
    big = np.flatnonzero(where == 2)
    if len(big):
        order = big[np.argsort(lv[big], kind="stable")]  # piece by piece, each in grid order
        start = np.r_[0, np.flatnonzero(np.diff(lv[order])) + 1, len(order)]
        out.append(box.key(_piece_axes(box, coords[order], start)))
    return np.concatenate(out), len(missing)


def restore_deleted_pieces(volume: np.ndarray, skeleton: np.ndarray, flat: np.ndarray | None = None) -> int:
    """Put back a skeleton for every 26-connected piece of ``volume`` that has none.

    ``skeleton`` (C-contiguous bool, same shape) is changed in place; returns
    the number of pieces restored.  ``flat`` may give the volume's voxels as
    ascending flat indices (saves a pass over the volume).
    """
    if not skeleton.flags.c_contiguous or skeleton.shape != volume.shape:
        raise ValueError("skeleton must be a C-contiguous array of the volume's shape")
    box = _Box.of(volume) if flat is None else _Box(volume.shape, _keys_of_flat(volume.shape, flat))
    added, n = _restore_keys(box, box.key(np.argwhere(skeleton)))
    skeleton[tuple(box.coords(added).T)] = True
    return n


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


def _leaving_voxel(sg, keys: np.ndarray, steps: np.ndarray, node: np.ndarray, touch: np.ndarray) -> np.ndarray:
    """For every pair, the first voxel of junction ``node`` (lowest index: the order of its voxel
    list) within Chebyshev distance 1 of voxel ``touch``; -1 when there is none."""
    n = len(sg.ijk)
    best = np.full(len(node), n, dtype=np.int64)
    for s in steps:
        j = _lookup(keys, keys[touch] + s)
        ok = j >= 0
        ok[ok] = sg.node_of_voxel[j[ok]] == node[ok]
        np.minimum(best, np.where(ok, j, n), out=best)
    return np.where(best < n, best, -1)


def _end_link_runs(sg, box: _Box):
    """The voxel sequence of every link of ``sg`` with an end node: the voxel it leaves its first
    node from, its chain, the voxel it reaches its second node at (an end node's voxel, the first
    junction voxel touching the chain).

    Returns ``(seq, ptr, a_end, b_end)``: the sequences one after the other
    (CSR offsets ``ptr``) and whether each link's first / second node is an
    end node.  A node with a link that is a cluster of end voxels is a
    single voxel (two touching end voxels touch nothing else).
    """
    is_end = sg.node_end_cluster
    sel = np.flatnonzero(is_end[sg.links[:, 0]] | is_end[sg.links[:, 1]])
    a, b = sg.links[sel, 0], sg.links[sel, 1]
    c0 = sg.link_ptr[sel]
    cnt = sg.link_ptr[sel + 1] - c0
    va, vb = sg.node_vox[sg.node_ptr[a]], sg.node_vox[sg.node_ptr[b]]
    lv = sg.link_vox
    if len(lv):
        has = cnt > 0
        touch_a = np.where(has, lv[np.minimum(c0, len(lv) - 1)], vb)
        touch_b = np.where(has, lv[np.clip(c0 + cnt - 1, 0, len(lv) - 1)], va)
    else:
        touch_a, touch_b = vb, va
    keys = box.key(sg.ijk)  # ascending: ijk is sorted
    steps = _NEAR1 @ box.mul
    a_end, b_end = is_end[a], is_end[b]
    first, last = va.copy(), vb.copy()
    if (~a_end).any():
        first[~a_end] = _leaving_voxel(sg, keys, steps, a[~a_end], touch_a[~a_end])
    if (~b_end).any():
        last[~b_end] = _leaving_voxel(sg, keys, steps, b[~b_end], touch_b[~b_end])
    na, nb = (first >= 0).astype(np.int64), (last >= 0).astype(np.int64)
    ptr = np.zeros(len(sel) + 1, dtype=np.int64)
    np.cumsum(na + cnt + nb, out=ptr[1:])
    seq = np.empty(int(ptr[-1]), dtype=np.int64)
    s0 = ptr[:-1]
    seq[s0[na > 0]] = first[na > 0]
    within = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    seq[np.repeat(s0 + na, cnt) + within] = lv[np.repeat(c0, cnt) + within]
    seq[(s0 + na + cnt)[nb > 0]] = last[nb > 0]
    return seq, ptr, a_end, b_end


def _bridge_keys(box: _Box, p1: np.ndarray, tips: np.ndarray, nearest: np.ndarray, ties: np.ndarray,
                 in_base) -> np.ndarray:
    """Keys of the voxels halfway between every graft's first voxel ``tips`` (two voxels from the
    base skeleton ``p1``) and its nearest base voxel, where they belong to the volume.

    ``nearest`` gives that voxel's index where it is the only one two away
    (``ties`` False).  Where several are, the one cKDTree returns decides
    (the rule this repair was written with); scipy is only asked when the
    candidates lead to different outcomes (a voxel added or not, which
    one), which skips most of them.  ``in_base(keys)`` tells which voxels
    the skeleton holds already (the grafts' runs included).
    """
    mid = np.rint((tips[~ties] + p1[nearest[~ties]]) / 2.0).astype(np.int64)
    out = [box.key(mid[box.contains(mid)])]
    tips = tips[ties]
    if len(tips):
        cand = _lookup(box.key(p1), box.key(tips)[:, None] + (_RING2 @ box.mul)[None, :])  # (T, 98)
        found = cand >= 0
        mids = np.rint((tips[:, None, :] + p1[np.maximum(cand, 0)]) / 2.0).astype(np.int64)
        mk = box.key(mids)
        grows = found & box.contains(mids)
        grows[grows] = ~in_base(mk[grows]) & ~np.isin(mk[grows], out[0])
        outcome = np.where(grows, mk, -1)  # the voxel each candidate adds, -1: none
        agree = (np.where(found, outcome, np.iinfo(np.int64).max).min(axis=1)
                 == np.where(found, outcome, -2).max(axis=1))
        pick = np.argmax(found, axis=1)  # where the candidates agree, any of them will do
        rows = np.arange(len(tips))
        out.append(mk[rows, pick][agree & grows[rows, pick]])
        if not agree.all():
            from .spatial import cKDTree

            nb = cKDTree(p1).query(tips[~agree], p=np.inf, distance_upper_bound=2.5)[1]
            mid = np.rint((tips[~agree] + p1[nb]) / 2.0).astype(np.int64)
            out.append(box.key(mid[box.contains(mid)]))
    return np.concatenate(out)


def _graft_keys(box: _Box, base: np.ndarray, other: np.ndarray, min_extra: int = 2) -> tuple[np.ndarray, int]:
    """Keys of the voxels :func:`graft_free_branches` adds, and the number of branches grafted.

    ``base`` / ``other``: ascending keys of the two skeletons' voxels.  All
    links at once: grafts only add voxels, and which voxels one adds does not
    depend on the others (distances are to ``base`` as given; a bridge
    voxel some earlier graft added already changes nothing).
    """
    from .graph import skeleton_graph

    if len(base) == 0 or len(other) == 0:
        return base[:0], 0
    p1 = box.coords(base)
    sg = skeleton_graph(box.coords(other), presorted=True)
    if sg.n_links == 0:
        return base[:0], 0
    dist, nearest, ties = _chebyshev_near(p1, sg.ijk)
    seq, ptr, a_end, b_end = _end_link_runs(sg, box)
    near = np.flatnonzero(dist[seq] <= 2)
    if len(near) == 0:
        return base[:0], 0  # nowhere near the base skeleton: whole pieces, restored separately
    link = np.searchsorted(ptr, near, side="right") - 1
    new = np.r_[True, link[1:] != link[:-1]]
    links = link[new]
    first = near[new]  # the first and last voxel of each sequence near the base skeleton
    last = near[np.r_[new[1:], True]]
    start, stop = ptr[links], ptr[links + 1]
    at_b = b_end[links] & (stop - 1 - last >= min_extra)  # tip at the sequence's end: run last..end
    at_a = a_end[links] & (first - start >= min_extra)  # tip at its start: run start..first
    edge = np.zeros(len(seq) + 1, dtype=np.int64)
    np.add.at(edge, np.r_[last[at_b], start[at_a]], 1)
    np.add.at(edge, np.r_[stop[at_b], first[at_a] + 1], -1)
    runs = np.unique(box.key(sg.ijk[seq[np.cumsum(edge[:-1]) > 0]]))
    tips = seq[np.r_[last[at_b], first[at_a]]]
    tips = tips[dist[tips] == 2]  # one empty voxel between the graft and the base: bridge it

    def in_base(keys):
        return (_lookup(base, keys) >= 0) | (_lookup(runs, keys) >= 0)

    bridges = _bridge_keys(box, p1, sg.ijk[tips], nearest[tips], ties[tips], in_base)
    return np.concatenate([runs, bridges]), int(at_b.sum() + at_a.sum())


def graft_free_branches(volume: np.ndarray, base: np.ndarray, other: np.ndarray, min_extra: int = 2) -> int:
    """Graft onto ``base`` (in place) the free-ending branches of ``other`` that ``base`` lacks.

    Both are skeletons of ``volume``.  For every link of ``other`` that ends
    in an end node, the run of voxels from that tip back to the last voxel
    within Chebyshev distance 2 of ``base`` is added when it is longer than
    ``min_extra`` voxels, plus the voxel bridging a one-voxel gap.  Returns
    the number of branches grafted.
    """
    box = _Box.of(volume)
    added, n = _graft_keys(box, box.key(np.argwhere(base)), box.key(np.argwhere(other)), min_extra)
    base[tuple(box.coords(added).T)] = True
    return n


def _repair_keys(box: _Box, base: np.ndarray, other: np.ndarray) -> tuple[np.ndarray, int, int]:
    """Both repairs on ascending keys: the repaired skeleton's keys, pieces restored, branches grafted."""
    restored_keys, restored = _restore_keys(box, base)
    base = np.union1d(base, restored_keys)
    grafted_keys, grafted = _graft_keys(box, base, other)
    return np.union1d(base, grafted_keys), restored, grafted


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


def _thin_in_place(padded: np.ndarray) -> np.ndarray:
    """Lee-thin ``padded`` (C-contiguous bool, empty outer layer) so that it holds the result."""
    out = _thin_padded(padded)
    if not np.shares_memory(out, padded):
        padded[...] = out
    return padded


def _lee(volume: np.ndarray) -> np.ndarray:
    """``skimage.morphology.skeletonize(volume, method="lee")`` for a 3-D bool volume."""
    padded = np.pad(np.asarray(volume, dtype=bool), 1)
    return np.ascontiguousarray(_thin_padded(padded)[1:-1, 1:-1, 1:-1])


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
    box = _Box.of(volume) if flat is None else _Box(volume.shape, _keys_of_flat(volume.shape, flat))
    other = box.key(np.argwhere(_lee(volume[::-1, ::-1, ::-1])[::-1, ::-1, ::-1]))
    keys, restored, grafted = _repair_keys(box, box.key(np.argwhere(out)), other)
    out[tuple(box.coords(keys).T)] = True
    return (out, (restored, grafted)) if return_restored else out


#: Largest thinning box (voxels, border included) thinned in two boxes at once, one per thread;
#: a bigger box is thinned twice in one box (the second box would double the stage's memory).
PARALLEL_MAX_BOX_VOXELS = 256_000_000


def _thin_keys(dense: np.ndarray, keys: np.ndarray, sparse: bool) -> np.ndarray:
    """Lee-thin the bordered box ``dense`` holding the voxels ``keys`` (ascending) in place; the
    skeleton's keys, ascending.  ``sparse``: over the voxels only (:mod:`.lee_sparse`, numba), else
    scikit-image's dense kernel -- the same result."""
    if sparse:
        from .lee_sparse import thin_keys

        return thin_keys(dense, keys)
    return np.flatnonzero(_thin_in_place(dense))


def _thin_both(shape, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both Lee thinnings of the bordered box ``shape`` holding the voxels ``keys`` (ascending flat
    indices): the skeleton's keys in scan order and in reversed scan order (every axis flipped),
    both ascending.

    scikit-image's kernel releases the GIL, so with two cores and a box of at
    most :data:`PARALLEL_MAX_BOX_VOXELS` whose second copy fits the memory
    limit, the two thinnings run at the same time, each in its own box (each
    thinning is the same computation on the same input as before: the results
    are those of the sequential route).  Otherwise one box serves both in turn:
    thinned in place, read back, emptied at the skeleton voxels and refilled
    reversed.  A box of at least :data:`.lee_sparse.MIN_BOX_VOXELS` is thinned over its voxels only
    when numba is installed (:mod:`.lee_sparse`: scikit-image's result, without its sweeps of the
    whole box).
    """
    from . import lee_sparse
    from .budget import SKELETONIZE_BYTES_PER_KEPT_VOXEL
    from .voxels import memory_limit_bytes

    size = int(np.prod(shape))
    sparse = lee_sparse.wanted(size)
    from .cpus import usable_cpus

    cpus = usable_cpus()  # the cores, or this run's share of them in a fleet (towerskel.core.cpus)
    parallel = (cpus > 1 and size <= PARALLEL_MAX_BOX_VOXELS
                and 2 * size + SKELETONIZE_BYTES_PER_KEPT_VOXEL * len(keys) <= memory_limit_bytes())
    if parallel:
        from concurrent.futures import ThreadPoolExecutor

        def thin_reversed():
            dense = np.zeros(shape, dtype=bool)
            rkeys = (size - 1 - keys)[::-1]  # the box with every axis reversed, ascending
            dense.reshape(-1)[rkeys] = True
            return _thin_keys(dense, rkeys, sparse)

        _lee_kernel()  # loaded once, before the threads
        with ThreadPoolExecutor(max_workers=1) as pool:
            rev = pool.submit(thin_reversed)
            dense = np.zeros(shape, dtype=bool)
            dense.reshape(-1)[keys] = True
            base = _thin_keys(dense, keys, sparse)
            del dense
            other = rev.result()
    else:
        dense = np.zeros(shape, dtype=bool)
        flat = dense.reshape(-1)  # a view
        flat[keys] = True
        base = _thin_keys(dense, keys, sparse)
        flat[base] = False
        rev = (size - 1 - keys)[::-1]  # the box with every axis reversed, ascending
        flat[rev] = True
        other = _thin_keys(dense, rev, sparse)
        del dense, flat, rev
    return base, (size - 1 - other)[::-1]


def skeletonize_voxels(filtered: FilteredVoxels) -> Skeleton:
    """Thin the kept voxels of ``filtered`` (cropped to their bounding box).

    The same as :func:`thin_volume` on the cropped volume, with one dense
    bool box per thinning (:func:`_thin_both`: the two thinnings at once on two
    cores, or one box for both in turn), freed before the repair, which works
    on keys only.
    :func:`~towerskel.core.budget.check_skeletonize` refuses a box or a voxel
    count beyond the limits before the box is allocated.
    """
    if filtered.n_kept == 0:
        return Skeleton(np.zeros((0, 3), dtype=np.int64), np.zeros(3, dtype=np.int64), (0, 0, 0))
    ijk = filtered.ijk()
    lo = ijk.min(axis=0)
    hi = ijk.max(axis=0)
    shape = tuple(int(v) for v in (hi - lo + 1))
    check_skeletonize(shape, filtered.n_kept, filtered.grid.resolution, filtered.threshold)
    box = _Box(shape)
    box.keys = box.key(ijk - lo)  # ascending: the kept voxels are in grid order
    del ijk
    t0 = time.perf_counter()
    base, other = _thin_both(box.padded_shape, box.keys)
    t1 = time.perf_counter()
    # the repair works in box coordinates (its rounding is not shift-invariant)
    keys, restored, grafted = _repair_keys(box, base, other)
    sub = box.coords(keys) + lo
    seconds = {"thin": t1 - t0, "repair": time.perf_counter() - t1}
    return Skeleton(sub, lo.astype(np.int64), shape, restored, grafted, seconds)
