"""The joints of a traced lattice moved to where its members' own points put them.

The clean stage joins traced members at joints merged at a resolution of 2.5 trace tolerances
(0.3-0.4 m on a UAV scan), so a joint can sit a few decimetres from where the members' lines meet,
and every member into it leans off its points near that end.  Here each member's line is fitted
again through the points nearest it (its ends trimmed by a tolerance: a joint's points are every
member's), and each joint moved to the point nearest the lines of the members meeting there
(least squares, a light pull towards where it was: a joint of collinear members stays on their
line), by at most :data:`MAX_MOVE_TOLS` tolerances; a joint with one fitted member is moved onto
its line.  Members with too few points (:data:`MIN_POINTS`, over :data:`MIN_EXTENT` of the member)
keep their ends.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .support import sample_segments

#: a member's line is fitted again from this many points at least ...
MIN_POINTS = 4
#: ... spread over this share of its length
MIN_EXTENT = 0.5
#: a joint moves at most this many trace tolerances
MAX_MOVE_TOLS = 2.5
#: the pull towards the joint's place, against one member's line (a joint of collinear members stays put along them)
ANCHOR = 0.05
#: lines closer than this angle to the first add nothing across it (degrees)
PARALLEL_DEG = 12.0


def member_lines(lat, pts: np.ndarray, tol: float):
    """(centre (K, 3), direction (K, 3), fitted (K,)) of each member's line through the points nearest it."""
    K = lat.n_edges
    C = np.zeros((K, 3))
    D = np.zeros((K, 3))
    ok = np.zeros(K, dtype=bool)
    if not K or not len(pts):
        return C, D, ok
    A, B = lat.nodes[lat.edges[:, 0]], lat.nodes[lat.edges[:, 1]]
    s, owner = sample_segments(A, B, tol / 3.0)
    d, j = cKDTree(s).query(pts, distance_upper_bound=1.5 * tol)
    near = np.isfinite(d)
    e = owner[j[near]]
    p = pts[near]
    L = np.linalg.norm(B - A, axis=1)
    u = (B - A) / np.maximum(L, 1e-12)[:, None]
    t = np.einsum("ij,ij->i", p - A[e], u[e])
    inner = (t > tol) & (t < L[e] - tol)
    e, p, t = e[inner], p[inner], t[inner]
    order = np.argsort(e, kind="stable")
    e, p, t = e[order], p[order], t[order]
    starts = np.searchsorted(e, np.arange(K))
    ends = np.searchsorted(e, np.arange(K), side="right")
    for k in np.flatnonzero(ends - starts >= MIN_POINTS).tolist():
        q, tk = p[starts[k]:ends[k]], t[starts[k]:ends[k]]
        if np.ptp(tk) < MIN_EXTENT * L[k]:
            continue
        c = q.mean(axis=0)
        _, _, vt = np.linalg.svd(q - c, full_matrices=False)
        v = vt[0] if vt[0] @ u[k] >= 0 else -vt[0]
        if v @ u[k] < np.cos(np.radians(2 * PARALLEL_DEG)):
            continue  # the points nearest it run elsewhere: not its own
        C[k], D[k], ok[k] = c, v, True
    return C, D, ok


def fit_joints(lat, pts: np.ndarray, tol: float):
    """``lat`` with its joints moved (module doc; a new lattice, straight members) and how many moved."""
    from ..lattice import Lattice

    if lat is None or lat.n_edges == 0 or len(pts) < MIN_POINTS:
        return lat, 0
    C, D, ok = member_lines(lat, np.asarray(pts, dtype=np.float64), tol)
    nodes = lat.nodes.copy()
    inc: list = [[] for _ in range(lat.n_nodes)]
    for k in np.flatnonzero(ok).tolist():
        a, b = lat.edges[k]
        inc[a].append(k)
        inc[b].append(k)
    moved = 0
    cos_par = np.cos(np.radians(PARALLEL_DEG))
    for n, ks in enumerate(inc):
        if not ks:
            continue
        x0 = lat.nodes[n]
        M = ANCHOR * len(ks) * np.eye(3)
        rhs = ANCHOR * len(ks) * x0
        for k in ks:
            P = np.eye(3) - np.outer(D[k], D[k])
            M += P
            rhs += P @ C[k]
        dirs = D[ks]
        if len(ks) == 1 or np.all(np.abs(dirs @ dirs[0]) > cos_par):
            # one direction: onto the line (no move along it)
            c, v = C[ks[0]], D[ks[0]]
            x = c + ((x0 - c) @ v) * v
        else:
            x = np.linalg.solve(M, rhs)
        step = np.linalg.norm(x - x0)
        if step > MAX_MOVE_TOLS * tol or not np.all(np.isfinite(x)):
            continue
        nodes[n] = x
        moved += int(step > 1e-6)
    out = Lattice(nodes=nodes, edges=lat.edges.copy(), offset=lat.offset.copy(), node_points=lat.node_points,
                  node_kind=lat.node_kind, edge_paths=None, edge_voxels=lat.edge_voxels, edge_class=list(lat.edge_class),
                  meta=dict(lat.meta), edge_attrs=dict(lat.edge_attrs))
    return out, moved
