"""Stage 4 of the method: skeleton voxels -> graph of nodes and links.

The semantics are those of Kollmannsberger's Skel2Graph3D (the tool the
method used), reimplemented with whole-array operations:

* Voxels are 26-connected.  A skeleton voxel with one neighbour is an *end*
  voxel, with more than two a *junction* voxel, with exactly two a *link*
  voxel; a voxel without neighbours is ignored.
* Every 26-connected cluster of junction voxels is one node, and so is
  every cluster of end voxels (two touching end voxels form an isolated
  two-voxel piece: one node without links).  Junction nodes are numbered
  first, then end nodes, each in the order of their first voxel.
* The link voxels form 26-connected chains.  A chain is a path whose two
  ends each touch exactly one node voxel; it becomes one link between those
  nodes, kept with its voxels in order.  Links whose two ends touch the same
  node (self-loops) are dropped; parallel links are kept.  A closed ring of
  link voxels touches no node and is ignored (Skel2Graph3D never reaches it);
  the count is reported.
* Minimum branch length ``THR`` (voxels): a link with an end node at either
  side is kept only when its length, counted as the reference does (its
  chain voxels plus the two node voxels it touches), exceeds ``THR``.  Links
  between junction nodes are always kept.  With ``THR = 0`` an end voxel that
  touches a junction voxel directly (no chain between them) is a link too;
  with ``THR > 0`` such a stub is never kept.  Pruning happens once; nodes
  are neither removed nor merged afterwards, so the end node of a pruned
  branch stays as a node without links (as in the reference), and a
  junction left with two links keeps both.
* After linking, a node with exactly one link counts as an end node (the
  reference's final ``ep`` flag).

Neighbours are found by binary search among the sorted voxel keys (13
half-neighbourhood offsets, no dense volume), clusters and chains as
connected components by label hooking and pointer jumping, and the order of
the voxels along every chain by list ranking (pointer jumping along the
chain from its first voxel) -- all numpy, no per-voxel Python loop and no
scipy import.  Before building, :func:`towerskel.core.budget.check_graph`
refuses a skeleton whose graph would not fit in memory.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .budget import check_graph
from .lattice import NODE_END, NODE_JUNCTION, Lattice
from .voxel_parts import forward_hits

KIND_ISOLATED, KIND_END, KIND_LINK, KIND_JUNCTION = 0, 1, 2, 3


@dataclass
class SkeletonGraph:
    """Topology of a voxel skeleton, in voxel indices (no geometry)."""

    ijk: np.ndarray  # (S, 3) int64 skeleton voxels, sorted lexicographically
    kind: np.ndarray  # (S,) int8 KIND_* per voxel
    node_of_voxel: np.ndarray  # (S,) int64 node id of node voxels, -1 elsewhere
    node_ptr: np.ndarray  # (M+1,) CSR offsets into node_vox
    node_vox: np.ndarray  # voxel indices of each node's voxels
    node_end_cluster: np.ndarray  # (M,) bool: the node is a cluster of end voxels
    links: np.ndarray  # (L, 2) int64 node ids (n1 <= n2)
    link_ptr: np.ndarray  # (L+1,) CSR offsets into link_vox
    link_vox: np.ndarray  # chain voxel indices, each link ordered from n1 to n2
    min_branch_length: int = 0
    info: dict = field(default_factory=dict)  # counts of ignored / dropped things

    @property
    def n_nodes(self) -> int:
        return len(self.node_ptr) - 1

    @property
    def n_links(self) -> int:
        return len(self.links)

    def link_voxel_counts(self) -> np.ndarray:
        """Chain voxels per link (0 for a direct end-to-junction stub)."""
        return np.diff(self.link_ptr)

    def reference_lengths(self) -> np.ndarray:
        """Link lengths as Skel2Graph3D counts them: chain + 2 node voxels (1 for a direct stub)."""
        c = self.link_voxel_counts()
        return np.where(c > 0, c + 2, 1)

    def node_degree(self) -> np.ndarray:
        return np.bincount(self.links.ravel(), minlength=self.n_nodes)

    def node_is_end(self) -> np.ndarray:
        """The reference's final end-point flag: end cluster, or exactly one link."""
        return self.node_end_cluster | (self.node_degree() == 1)

    def node_voxel_mean(self) -> np.ndarray:
        """(M, 3) mean voxel index of each node (Skel2Graph3D's comx/comy/comz, 0-based)."""
        nid = np.repeat(np.arange(self.n_nodes), np.diff(self.node_ptr))
        cnt = np.diff(self.node_ptr).astype(np.float64)
        out = np.empty((self.n_nodes, 3))
        for c in range(3):
            out[:, c] = np.bincount(nid, weights=self.ijk[self.node_vox, c], minlength=self.n_nodes) / cnt
        return out

    def link_voxels(self, k: int) -> np.ndarray:
        return self.link_vox[self.link_ptr[k]:self.link_ptr[k + 1]]


def _empty_graph(ijk: np.ndarray, thr: int, info: dict) -> SkeletonGraph:
    n = len(ijk)
    z = np.zeros(0, dtype=np.int64)
    return SkeletonGraph(ijk=ijk, kind=np.zeros(n, np.int8), node_of_voxel=np.full(n, -1, np.int64),
                         node_ptr=np.zeros(1, np.int64), node_vox=z, node_end_cluster=np.zeros(0, bool),
                         links=np.zeros((0, 2), np.int64), link_ptr=np.zeros(1, np.int64), link_vox=z,
                         min_branch_length=thr, info=info)


def _neighbour_pairs(ijk: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All 26-adjacent pairs (u < v in lexicographic order) of the sorted voxel list."""
    lo = ijk.min(axis=0) - 1
    span = ijk.max(axis=0) - lo + 2  # one free layer on each side: no wrap-around
    s1, s2 = span[1] * span[2], span[2]
    rel = ijk - lo
    key = rel[:, 0] * s1 + rel[:, 1] * s2 + rel[:, 2]  # ascending because ijk is sorted
    return forward_hits(key, int(s1), int(s2))


def connected_labels(n: int, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Component labels 0..C-1 of the graph on ``n`` vertices with edges ``(u, v)``.

    Components are numbered in the order of their lowest vertex (as
    ``scipy.sparse.csgraph.connected_components`` numbers them).  Roots are
    hooked onto the smallest neighbouring root, then every label jumps to
    its root; a few rounds suffice even for long chains.
    """
    lab = np.arange(n, dtype=np.int64)
    u = np.asarray(u, dtype=np.int64)
    v = np.asarray(v, dtype=np.int64)
    while len(u):
        lu, lv = lab[u], lab[v]
        differ = lu != lv
        if not differ.any():
            break
        u, v, lu, lv = u[differ], v[differ], lu[differ], lv[differ]  # equal labels stay equal
        np.minimum.at(lab, np.maximum(lu, lv), np.minimum(lu, lv))  # every label is a root here
        while True:
            nxt = lab[lab]
            if np.array_equal(nxt, lab):
                break
            lab = nxt
    root = lab == np.arange(n)
    rank = np.cumsum(root) - 1
    return rank[lab]


_components = connected_labels


def _chain_order(n: int, u: np.ndarray, v: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position of every voxel along its chain, counted from the chain's ``start`` voxel.

    ``(u, v)`` are the edges among the chains' voxels (each chain a simple
    path, ``start`` one of its two end voxels).  Returns ``(voxels, position)``
    for every voxel of these chains.  List ranking by pointer jumping on the
    directed edges: the edge ``p -> x`` is followed by ``x -> y`` with ``y`` the
    other neighbour of ``x``.
    """
    e = len(u)
    src = np.concatenate([u, v]).astype(np.int64)
    dst = np.concatenate([v, u]).astype(np.int64)
    # the (at most two) directed edges leaving each voxel
    order = np.argsort(src, kind="stable")
    cnt = np.bincount(src, minlength=n)
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(cnt, out=ptr[1:])
    if cnt.max(initial=0) > 2:
        raise AssertionError("a chain voxel with more than two chain neighbours")
    out1 = np.full(n, -1, dtype=np.int64)
    out2 = np.full(n, -1, dtype=np.int64)
    has = cnt > 0
    out1[has] = order[ptr[:-1][has]]
    two = cnt == 2
    out2[two] = order[ptr[:-1][two] + 1]
    # predecessor of p -> x: the edge w -> p with w != x (none when p is an end of its chain)
    d = np.arange(2 * e)
    p = src
    first_in = out1[p]  # an edge leaving p; its reverse enters p
    rev = np.where(first_in >= e, first_in - e, first_in + e)  # reverse of out1[p]: dst -> p
    alt = out2[p]
    rev2 = np.where(alt >= e, alt - e, alt + e)
    pred = np.where(dst[first_in] != dst, rev, np.where(alt >= 0, rev2, -1))
    pred[(alt < 0) & (dst[first_in] == dst)] = -1
    # pointer jumping: distance to the head of each edge's list, and the head
    dist = (pred >= 0).astype(np.int64)
    head = np.where(pred >= 0, pred, d)
    jump = pred.copy()
    while True:
        ok = jump >= 0
        if not ok.any():
            break
        j = jump[ok]
        dist[ok] += dist[j]
        head[ok] = head[j]
        jump[ok] = jump[j]
    is_start = np.zeros(n, dtype=bool)
    is_start[start] = True
    forward = is_start[src[head]]  # lists that begin at a chain's start voxel
    vox = np.concatenate([np.asarray(start, dtype=np.int64), dst[forward]])
    pos = np.concatenate([np.zeros(len(start), dtype=np.int64), dist[forward] + 1])
    return vox, pos


def _csr(groups: np.ndarray, values: np.ndarray, n_groups: int) -> tuple[np.ndarray, np.ndarray]:
    """Group ``values`` by ``groups`` (stable): CSR pointer and values."""
    order = np.argsort(groups, kind="stable")
    ptr = np.zeros(n_groups + 1, dtype=np.int64)
    np.cumsum(np.bincount(groups, minlength=n_groups), out=ptr[1:])
    return ptr, values[order]


def sort_voxels(ijk) -> np.ndarray:
    """Unique voxel indices sorted lexicographically (int64, (S, 3))."""
    ijk = np.asarray(ijk, dtype=np.int64).reshape(-1, 3)
    if len(ijk) == 0:
        return ijk
    lo = ijk.min(axis=0)
    span = ijk.max(axis=0) - lo + 1
    key = ((ijk[:, 0] - lo[0]) * span[1] + (ijk[:, 1] - lo[1])) * span[2] + (ijk[:, 2] - lo[2])
    key, first = np.unique(key, return_index=True)
    return ijk[first]


def skeleton_graph(skeleton, min_branch_length: int = 0, *, presorted: bool = False) -> SkeletonGraph:
    """Build the Skel2Graph3D graph of a skeleton.

    ``skeleton`` is a 3-D boolean volume or an (S, 3) array of voxel indices
    (set ``presorted`` when they are already unique and lexicographically
    sorted, as :func:`towerskel.core.skeleton.skeletonize_voxels` returns them).
    ``min_branch_length`` is the reference's ``THR`` in voxels.
    :func:`~towerskel.core.budget.check_graph` refuses a skeleton whose graph
    would not fit in memory before anything is built.
    """
    thr = int(min_branch_length)
    if thr < 0:
        raise ValueError("min_branch_length must be >= 0")
    arr = np.asarray(skeleton)
    if arr.dtype == bool:
        if arr.ndim != 3:
            raise ValueError("a skeleton volume must be 3-D")
        ijk = np.argwhere(arr).astype(np.int64)  # C order: already sorted
    elif arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError("skeleton must be a 3-D bool volume or an (S, 3) array of voxel indices")
    elif presorted:
        ijk = arr.astype(np.int64, copy=False).reshape(-1, 3)
    else:
        ijk = sort_voxels(arr)
    n = len(ijk)
    check_graph(n)
    info = {"skeleton_voxels": n, "isolated_voxels": 0, "ignored_loops": 0, "self_loops": 0,
            "pruned_branches": 0, "direct_stubs": 0}
    if n == 0:
        return _empty_graph(ijk, thr, info)

    u, v = _neighbour_pairs(ijk)
    deg = np.bincount(u, minlength=n) + np.bincount(v, minlength=n)
    kind = np.full(n, KIND_LINK, dtype=np.int8)
    kind[deg == 0] = KIND_ISOLATED
    kind[deg == 1] = KIND_END
    kind[deg > 2] = KIND_JUNCTION
    info["isolated_voxels"] = int((deg == 0).sum())
    ku, kv = kind[u], kind[v]

    # clusters of junction voxels, clusters of end voxels and chains of link voxels at once
    same = ku == kv
    comp = _components(n, u[same], v[same])
    n_comp = int(comp.max()) + 1
    first = np.full(n_comp, n, dtype=np.int64)
    np.minimum.at(first, comp, np.arange(n))
    comp_kind = kind[first]

    # nodes: junction clusters first, then end clusters, each by first voxel
    junc = np.flatnonzero(comp_kind == KIND_JUNCTION)
    ends = np.flatnonzero(comp_kind == KIND_END)
    junc = junc[np.argsort(first[junc])]
    ends = ends[np.argsort(first[ends])]
    node_comps = np.concatenate([junc, ends])
    n_nodes = len(node_comps)
    comp_node = np.full(n_comp, -1, dtype=np.int64)
    comp_node[node_comps] = np.arange(n_nodes)
    node_of_voxel = comp_node[comp]
    is_node_vox = node_of_voxel >= 0
    node_ptr, node_vox = _csr(node_of_voxel[is_node_vox], np.flatnonzero(is_node_vox), n_nodes)
    node_end_cluster = np.zeros(n_nodes, dtype=bool)
    node_end_cluster[len(junc):] = True

    # chains: components of link voxels; their contacts with node voxels
    lu = (ku == KIND_LINK) & (kv >= KIND_END) & (kv != KIND_LINK)
    lv = (kv == KIND_LINK) & (ku >= KIND_END) & (ku != KIND_LINK)
    c_link = np.concatenate([u[lu], v[lv]])  # the link voxel of each contact
    c_node = node_of_voxel[np.concatenate([v[lu], u[lv]])]  # the node it touches
    link_comps = np.flatnonzero(comp_kind == KIND_LINK)
    chain_of = comp[c_link]
    n_contacts = np.bincount(chain_of, minlength=n_comp)
    info["ignored_loops"] = int((n_contacts[link_comps] == 0).sum())
    if np.any(n_contacts[link_comps] > 2) or np.any(n_contacts[link_comps] == 1):
        raise AssertionError("a chain of link voxels with other than 0 or 2 node contacts")
    order = np.lexsort((c_link, chain_of))
    pa, pb = order[0::2], order[1::2]
    chain = chain_of[pa]
    na, nb = c_node[pa], c_node[pb]
    start = np.where(na <= nb, c_link[pa], c_link[pb])
    n1, n2 = np.minimum(na, nb), np.maximum(na, nb)
    comp_size = np.bincount(comp, minlength=n_comp)
    chain_len = comp_size[chain]
    self_loop = n1 == n2
    end_branch = node_end_cluster[n1] | node_end_cluster[n2]
    keep = ~self_loop & (~end_branch | (chain_len + 2 > thr))
    info["self_loops"] = int(self_loop.sum())
    info["pruned_branches"] = int((~self_loop & ~keep).sum())
    chain, start, n1, n2 = chain[keep], start[keep], n1[keep], n2[keep]

    # order the voxels of every kept chain from its start voxel
    kept_chain = np.zeros(n_comp, dtype=bool)
    kept_chain[chain] = True
    in_kept = kept_chain[comp] & (kind == KIND_LINK)
    ll = in_kept[u] & in_kept[v]
    vox, pos = _chain_order(n, u[ll], v[ll], start)
    rank = np.full(n_comp, -1, dtype=np.int64)
    rank[chain] = np.arange(len(chain))
    link_vox = vox[np.lexsort((pos, rank[comp[vox]]))]
    lens = comp_size[chain]

    # direct end voxel - junction voxel stubs (only when THR == 0, as in the reference)
    stub = ((ku == KIND_END) & (kv == KIND_JUNCTION)) | ((kv == KIND_END) & (ku == KIND_JUNCTION))
    info["direct_stubs"] = int(stub.sum())
    if thr == 0 and stub.any():
        sa, sb = node_of_voxel[u[stub]], node_of_voxel[v[stub]]
        s1, s2 = np.minimum(sa, sb), np.maximum(sa, sb)
    else:
        s1 = s2 = np.zeros(0, dtype=np.int64)
        info["pruned_branches"] += info["direct_stubs"]

    all1 = np.concatenate([n1, s1])
    all2 = np.concatenate([n2, s2])
    all_len = np.concatenate([lens, np.zeros(len(s1), np.int64)])
    link_first = np.concatenate([link_vox[np.cumsum(lens) - lens] if len(lens) else np.zeros(0, np.int64),
                                 np.full(len(s1), -1, np.int64)])
    ordr = np.lexsort((link_first, all2, all1))
    seg_start = np.concatenate([np.cumsum(lens) - lens, np.zeros(len(s1), np.int64)])
    links = np.stack([all1[ordr], all2[ordr]], axis=1).astype(np.int64)
    new_len = all_len[ordr]
    link_ptr = np.zeros(len(links) + 1, dtype=np.int64)
    np.cumsum(new_len, out=link_ptr[1:])
    # gather the chains in the new link order
    starts = seg_start[ordr]
    idx = np.repeat(starts - link_ptr[:-1], new_len) + np.arange(link_ptr[-1])
    link_vox = link_vox[idx] if len(idx) else np.zeros(0, np.int64)

    return SkeletonGraph(ijk=ijk, kind=kind, node_of_voxel=node_of_voxel, node_ptr=node_ptr, node_vox=node_vox,
                         node_end_cluster=node_end_cluster, links=links, link_ptr=link_ptr,
                         link_vox=link_vox.astype(np.int64), min_branch_length=thr, info=info)


def graph_to_lattice(sg: SkeletonGraph, voxel_sums: np.ndarray, voxel_weights: np.ndarray,
                     offset=None, meta: dict | None = None) -> Lattice:
    """Place the graph: every node at the weighted mean of its voxels, paths through chain voxels.

    ``voxel_sums[s]`` is the sum of the positions of the points in skeleton
    voxel ``s`` and ``voxel_weights[s]`` their number (pass voxel centres and
    ones for a point-less placement).  Paths run from node ``n1`` through the
    chain voxels' means to node ``n2``.
    """
    voxel_sums = np.asarray(voxel_sums, dtype=np.float64).reshape(-1, 3)
    w = np.asarray(voxel_weights, dtype=np.float64).reshape(-1)
    m = sg.n_nodes
    nid = np.repeat(np.arange(m), np.diff(sg.node_ptr))
    node_w = np.bincount(nid, weights=w[sg.node_vox], minlength=m)
    nodes = np.empty((m, 3))
    for c in range(3):
        nodes[:, c] = np.bincount(nid, weights=voxel_sums[sg.node_vox, c], minlength=m)
    if m:
        nodes /= np.maximum(node_w, 1e-300)[:, None]
    counts = sg.link_voxel_counts()
    k = sg.n_links
    rows = counts + 2
    ptr = np.zeros(k + 1, dtype=np.int64)
    np.cumsum(rows, out=ptr[1:])
    path = np.empty((int(ptr[-1]), 3))
    if k:
        path[ptr[:-1]] = nodes[sg.links[:, 0]]
        path[ptr[1:] - 1] = nodes[sg.links[:, 1]]
        inner = np.repeat(ptr[:-1] + 1 - sg.link_ptr[:-1], counts) + np.arange(len(sg.link_vox))
        path[inner] = voxel_sums[sg.link_vox] / w[sg.link_vox, None]
    paths = np.split(path, ptr[1:-1]) if k else []
    kind = np.where(sg.node_is_end(), NODE_END, NODE_JUNCTION).astype(np.int8)
    meta = dict(meta or {})
    meta.update({f"graph_{key}": val for key, val in sg.info.items()})
    meta["graph_orphan_nodes"] = int((sg.node_degree() == 0).sum())
    return Lattice(nodes=nodes, edges=sg.links, offset=np.zeros(3) if offset is None else offset,
                   node_points=np.rint(node_w).astype(np.int64), node_kind=kind, edge_paths=paths,
                   edge_voxels=counts.astype(np.int64), meta=meta)


def voxel_lattice(sg: SkeletonGraph, origin=(0.0, 0.0, 0.0), resolution: float = 1.0) -> Lattice:
    """Place a graph at voxel centres (no cloud points): handy for bare skeletons."""
    centres = np.asarray(origin, dtype=np.float64) + (sg.ijk + 0.5) * float(resolution)
    return graph_to_lattice(sg, centres, np.ones(len(sg.ijk)))
