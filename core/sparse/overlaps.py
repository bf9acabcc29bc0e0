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
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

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
