"""Members drawn twice from one joint: the longer cut where the shorter ends.

The traced members, the braces found between joints or traced in the free points and the fitted frame's arms
are made apart, and on a UAV scan two of them may leave one joint along the same steel: a brace traced in the
free points from a joint along a template arm chord from it, a traced diagonal and a longer one found between
joints.  Where a member's far end lies within the trace's tolerance of a longer member's axis, between its ends,
the two parallel within :data:`PARALLEL_DEG` and leaving the same joint, the longer starts where the shorter
ends: the steel is drawn once, and every joint keeps its members (nothing is merged, no joint moves: merging the
ends of two members between the same joints moved joints and cost recall on generated UAV pylons).  Legs are
left whole (a leg's stretch cut off and drawn along the shorter member broke its walk from foot to top: one of
a generated portal pylon's four legs no longer seen).

A member drawn twice between one pair of joints -- the same two joints, or a joint made twice a few centimetres
apart (by the trace and by a brace landed on it), which the cut above leaves -- is one member
(:func:`merge_twins`): only such twin joints merge, within half the trace's tolerance.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..components import find_root
from ..lattice import NODE_END, NODE_JOINT, Lattice

#: two members run along each other when their directions differ by at most this (degrees)
PARALLEL_DEG = 6.0


def cut_overlaps(lat: Lattice, tol: float) -> tuple[Lattice, int]:
    """``lat`` with each member that runs along a shorter one from a shared joint cut to start where the shorter
    ends (module doc), and how many were cut."""
    if lat is None or lat.n_edges < 2 or not tol > 0:
        return lat, 0
    nodes, edges = lat.nodes, lat.edges.copy()
    A, B = nodes[edges[:, 0]], nodes[edges[:, 1]]
    L = np.linalg.norm(B - A, axis=1)
    u = (B - A) / np.maximum(L, 1e-12)[:, None]
    cos_par = np.cos(np.radians(PARALLEL_DEG))
    mid = 0.5 * (A + B)
    tree = cKDTree(mid)
    touched = np.zeros(lat.n_edges, dtype=bool)  # a member changed once is not changed again
    cls = list(lat.edge_class) if lat.edge_class is not None else None
    cut = 0
    for s in np.argsort(L, kind="stable").tolist():
        if touched[s]:
            continue
        p, q = edges[s]
        for m in tree.query_ball_point(mid[s], r=0.5 * L[s] + 0.5 * L.max() + tol):
            if m == s or touched[m] or L[m] <= L[s] or abs(u[s] @ u[m]) < cos_par:
                continue
            if cls is not None and "leg" in (cls[s], cls[m]):
                continue  # a leg stays whole: its walk from foot to top (a stretch cut off breaks it)
            a, b = edges[m]
            shared = {int(p), int(q)} & {int(a), int(b)}
            if len(shared) != 1:
                continue
            n = shared.pop()
            far = int(q) if n == int(p) else int(p)  # the shorter's other end
            other = int(b) if n == int(a) else int(a)  # the longer's other end
            w = nodes[other] - nodes[n]
            t = float((nodes[far] - nodes[n]) @ w) / float(w @ w)
            off = float(np.linalg.norm(nodes[far] - nodes[n] - t * w))
            if off > tol or not (0.0 < t < 1.0) or np.linalg.norm(nodes[far] - nodes[other]) <= tol:
                continue
            edges[m] = (far, other)  # the longer starts where the shorter ends
            touched[m] = touched[s] = True
            cut += 1
            break
    if not cut:
        return lat, 0
    out = Lattice(nodes=nodes, edges=edges, offset=lat.offset, node_points=lat.node_points,
                  node_kind=lat.node_kind, edge_paths=[nodes[e] for e in edges], edge_voxels=lat.edge_voxels,
                  edge_class=lat.edge_class, meta=dict(lat.meta), edge_attrs=lat.edge_attrs)
    out.node_kind = np.where(out.degree() >= 2, NODE_JOINT, NODE_END).astype(np.int8)
    return out, cut


#: two ends of members drawn twice are one joint when they lie within this many tolerances of each other
TWIN_TOLS = 0.5


def merge_twins(lat: Lattice, tol: float) -> tuple[Lattice, int]:
    """``lat`` with each member drawn twice made one: two members parallel within :data:`PARALLEL_DEG` whose
    ends pair up -- each pair one joint, or two joints within :data:`TWIN_TOLS` tolerances (a few centimetres:
    the same joint made twice, by the trace and by a brace landed on it) -- are one member between one pair
    of joints; of two joints merged the one with a leg, else with more members, stays where it is and the
    other's members end there.  Returns the lattice and how many members went."""
    if lat is None or lat.n_edges < 2 or not tol > 0:
        return lat, 0
    nodes, edges = lat.nodes, lat.edges
    A, B = nodes[edges[:, 0]], nodes[edges[:, 1]]
    L = np.linalg.norm(B - A, axis=1)
    u = (B - A) / np.maximum(L, 1e-12)[:, None]
    r = TWIN_TOLS * tol
    cos_par = np.cos(np.radians(PARALLEL_DEG))
    mid = 0.5 * (A + B)
    deg = lat.degree()
    cls = list(lat.edge_class)
    on_leg = np.zeros(lat.n_nodes, dtype=bool)
    leg = np.array([c == "leg" for c in cls], dtype=bool)
    on_leg[edges[leg].ravel()] = True
    rank = on_leg.astype(np.int64) * (deg.max() + 1) + deg  # which of two merged joints stays
    root = np.arange(lat.n_nodes)

    def find(x):
        return find_root(root, x)

    pairs = cKDTree(mid).query_pairs(r, output_type="ndarray")  # twins' midpoints lie within r too
    merged = 0
    for i, j in pairs.tolist():
        if abs(u[i] @ u[j]) < cos_par:
            continue
        a, b = (find(int(x)) for x in edges[i])
        c, d = (find(int(x)) for x in edges[j])
        if u[i] @ u[j] < 0:
            c, d = d, c
        if a == b or c == d:
            continue
        if np.linalg.norm(nodes[a] - nodes[c]) > r or np.linalg.norm(nodes[b] - nodes[d]) > r:
            continue
        for x, y in ((a, c), (b, d)):
            if x != y:
                keep, go = (x, y) if rank[x] >= rank[y] else (y, x)
                root[go] = keep
        merged += 1
    if not merged:
        return lat, 0
    ids = np.array([find(x) for x in range(lat.n_nodes)])
    E = ids[edges]
    order = np.lexsort((-L, ~leg))  # of one member drawn twice a leg stays, else the longer as drawn
    key = np.sort(E[order], axis=1)
    _, first = np.unique(key, axis=0, return_index=True)
    keep = np.zeros(lat.n_edges, dtype=bool)
    keep[order[first]] = True
    keep &= E[:, 0] != E[:, 1]
    paths = [lat.edge_paths[k] if (E[k] == edges[k]).all() else nodes[E[k]] for k in range(lat.n_edges)]
    out = Lattice(nodes=nodes, edges=E, offset=lat.offset, node_points=lat.node_points, node_kind=lat.node_kind,
                  edge_paths=paths, edge_voxels=lat.edge_voxels, edge_class=lat.edge_class,
                  meta=dict(lat.meta), edge_attrs=lat.edge_attrs).select_edges(keep)
    out.node_kind = np.where(out.degree() >= 2, NODE_JOINT, NODE_END).astype(np.int8)
    return out, int(lat.n_edges - keep.sum())
