"""Braces the points show between the lattice's joints: found where the traced lattice left them out.

On a UAV scan the members traced in the points (:mod:`towerskel.core.clean.trace`) miss braces seen in a
few points each (a 1-2 m diagonal with 3-8 points, a run broken by a gap longer than the trace follows),
and the clean stage loses some traced ones where their ends meet a joint; the lattice then holds both ends
of such a brace -- the joints where the other members of its panel meet the legs, or an X's crossing --
but not the brace.  Here every pair of the lattice's nodes :data:`MIN_LENGTH`-:data:`MAX_LENGTH` apart that
no member joins yet is a hypothesis, tested on the points no member explains (farther than the trace's
tolerance from every member):

* its axis, its ends trimmed by two tolerances (a joint's points are the other members'), is tested
  every half tolerance; a test position is covered when an unexplained point lies within the tolerance
  of the axis and within :data:`REACH_SPACINGS` point spacings of the position along it;
* it is a member when :data:`COVERED` of its positions are covered, no uncovered stretch is longer than
  the trace's gap, it holds :data:`MIN_POINTS` distinct points at least and one per
  :data:`SPACINGS_PER_POINT` spacings of its length, and those points run along it (their principal axis
  within :data:`AGREE_DEG` of it: points of other members lined up by chance do not);
* the hypotheses are taken best first (most points), each point backing one member only; a new member
  crossing another one (an X's second diagonal) is split at a crossing joint, and so is the member it
  crosses.

The members found are ``measured`` (the points show them; the evidence then measures them as any other);
the report says how many and how long.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from ..lattice import NODE_END, NODE_JOINT, Lattice
from .support import sample_segments

#: hypotheses join nodes at least this far apart (m; and 3 point spacings) ...
MIN_LENGTH = 0.5
#: ... and at most this far
MAX_LENGTH = 5.0
#: a member's test positions covered by unexplained points at least this share
COVERED = 0.7
#: a member holds at least this many distinct points ...
MIN_POINTS = 3
#: ... and one per this many point spacings of its tested length
SPACINGS_PER_POINT = 4.0
#: along it, a point covers a test position this many point spacings away (at least the tolerance): a brace
#: seen in a few points has them 2-3 spacings apart
REACH_SPACINGS = 1.5
#: its points' principal axis within this angle of it (degrees)
AGREE_DEG = 12.0
#: the ends of a hypothesis are trimmed by this many tolerances
TRIM_TOLS = 2.0
#: a member found crosses another one when their axes pass within the tolerance at a point this far (m)
#: from the ends of both
CROSS_CLEAR = 0.3
#: a member at most this steep is a horizontal (its rise over its length), else a diagonal
LEVEL_SLOPE = math.sin(math.radians(10.0))


def _explained(A, B, pts, tol):
    """True for the points within ``tol`` of one of the segments A[k] -> B[k] (to tol / 4: sampled)."""
    if not len(A) or not len(pts):
        return np.zeros(len(pts), dtype=bool)
    s, _ = sample_segments(A, B, tol / 2.0)
    d, _ = cKDTree(s).query(pts, distance_upper_bound=tol * 1.03)
    return np.isfinite(d)


def _hypotheses(lat: Lattice, spacing: float) -> np.ndarray:
    """Node pairs (i < j) within the lengths that no member joins."""
    lo = max(MIN_LENGTH, 3.0 * spacing)
    pairs = np.array(sorted(cKDTree(lat.nodes).query_pairs(MAX_LENGTH)), dtype=np.int64).reshape(-1, 2)
    if not len(pairs):
        return pairs
    L = np.linalg.norm(lat.nodes[pairs[:, 1]] - lat.nodes[pairs[:, 0]], axis=1)
    pairs = pairs[L >= lo]
    have = {(min(a, b), max(a, b)) for a, b in lat.edges.tolist()}
    return np.array([p for p in pairs.tolist() if tuple(p) not in have], dtype=np.int64).reshape(-1, 2)


def _test(lat, pairs, free_pts, tree, tol, spacing, gap):
    """For each hypothesis: (accepted, the indices of the free points backing it)."""
    A, B = lat.nodes[pairs[:, 0]], lat.nodes[pairs[:, 1]]
    trim = TRIM_TOLS * tol
    reach = max(tol, REACH_SPACINGS * spacing)  # along the member, a point covers this far either side
    L = np.linalg.norm(B - A, axis=1)
    usable = L - 2 * trim
    ok = usable > 2 * spacing
    out_ok = np.zeros(len(pairs), dtype=bool)
    backing = [np.zeros(0, dtype=np.int64)] * len(pairs)
    idx_ok = np.flatnonzero(ok)
    if not len(idx_ok) or tree is None:
        return out_ok, backing
    # a first sieve: test positions with a free point within the reach of both (any direction)
    q, own = sample_segments(A[idx_ok], B[idx_ok], tol / 2.0, trim)
    d, _ = tree.query(q, distance_upper_bound=math.hypot(tol, reach))
    n = np.bincount(own, minlength=len(idx_ok))
    share = np.bincount(own, weights=np.isfinite(d), minlength=len(idx_ok)) / np.maximum(n, 1)
    cos_agree = math.cos(math.radians(AGREE_DEG))
    for k in idx_ok[share >= COVERED].tolist():
        a, b = A[k], B[k]
        u = (b - a) / L[k]
        near = tree.query_ball_point(0.5 * (a + b), r=0.5 * L[k] + tol)
        if not near:
            continue
        near = np.asarray(near, dtype=np.int64)
        rel = free_pts[near] - a
        t = rel @ u
        r2 = (rel * rel).sum(axis=1) - t * t
        on = (r2 < tol * tol) & (t >= trim - reach) & (t <= L[k] - trim + reach)
        pts_on, t_on = near[on], np.sort(t[on])
        need = max(MIN_POINTS, int(math.ceil(usable[k] / (SPACINGS_PER_POINT * spacing))))
        if len(pts_on) < need:
            continue
        # positions along the tested stretch within the reach of a point; no uncovered stretch beyond the gap
        pos = np.linspace(trim, L[k] - trim, max(2, int(math.ceil(usable[k] / (tol / 2.0))) + 1))
        j = np.clip(np.searchsorted(t_on, pos), 1, len(t_on) - 1)
        dist = np.minimum(np.abs(pos - t_on[j - 1]), np.abs(pos - t_on[j]))
        if (dist <= reach).mean() < COVERED:
            continue
        holes = np.diff(np.r_[trim, t_on[(t_on > trim) & (t_on < L[k] - trim)], L[k] - trim])
        if holes.max() > gap:
            continue
        p = free_pts[pts_on]
        _, _, vt = np.linalg.svd(p - p.mean(axis=0), full_matrices=False)
        if abs(vt[0] @ u) < cos_agree:
            continue
        out_ok[k] = True
        backing[k] = pts_on
    return out_ok, backing


def _cross(p0, p1, q0, q1):
    """(s, t, distance) of the nearest points p0 + s (p1 - p0) and q0 + t (q1 - q0) of two segments' lines."""
    d1, d2, r = p1 - p0, q1 - q0, q0 - p0
    a, b, c = d1 @ d1, d1 @ d2, d2 @ d2
    den = a * c - b * b
    if den < 1e-12:
        return None
    s = (r @ d1 * c - r @ d2 * b) / den
    t = (r @ d1 * b - r @ d2 * a) / den
    return s, t, float(np.linalg.norm(p0 + s * d1 - (q0 + t * d2)))


def find_braces(lat: Lattice, pts: np.ndarray, tol: float, spacing: float, gap: float | None = None,
                rounds: int = 2) -> tuple[Lattice, dict]:
    """``lat`` with the braces its ``pts`` (local coordinates) show between its nodes (module doc) and what
    was found: ``tol`` the trace's tolerance, ``spacing`` the point spacing, ``gap`` the longest uncovered
    stretch (default the trace's, max(0.6, 4 x spacing))."""
    report = {"members_found": 0, "crossings": 0, "hypotheses": 0}
    if lat is None or lat.n_edges == 0 or len(pts) < MIN_POINTS or not (tol > 0 and spacing > 0):
        return lat, report
    gap = gap or max(0.6, 4.0 * spacing)
    pts = np.asarray(pts, dtype=np.float64)
    nodes = [p for p in lat.nodes]
    new_edges: list = []
    for _ in range(rounds):
        cur = Lattice(nodes=np.array(nodes), edges=np.r_[lat.edges, np.array(new_edges, dtype=np.int64).reshape(-1, 2)])
        A, B = cur.nodes[cur.edges[:, 0]], cur.nodes[cur.edges[:, 1]]
        free = ~_explained(A, B, pts, tol)
        free_pts = pts[free]
        if len(free_pts) < MIN_POINTS:
            break
        tree = cKDTree(free_pts)
        pairs = _hypotheses(cur, spacing)
        report["hypotheses"] += int(len(pairs))
        if not len(pairs):
            break
        ok, backing = _test(cur, pairs, free_pts, tree, tol, spacing, gap)
        order = sorted(np.flatnonzero(ok).tolist(), key=lambda k: -len(backing[k]))
        used = np.zeros(len(free_pts), dtype=bool)
        added = 0
        for k in order:
            b = backing[k]
            if used[b].mean() > 1.0 - COVERED:  # its points back a better member already
                continue
            used[b] = True
            new_edges.append(tuple(pairs[k]))
            added += 1
        if not added:
            break
    if not new_edges:
        return lat, report
    new = np.array(new_edges, dtype=np.int64)
    nodes = np.array(nodes)
    edges = np.r_[lat.edges, new]
    is_new = np.r_[np.zeros(lat.n_edges, dtype=bool), np.ones(len(new), dtype=bool)]
    edges, is_new, parent, nodes, crossings = _split_crossings(nodes, edges, is_new, tol)
    n_old = lat.n_edges
    cls = []
    for e, (a, b) in enumerate(edges.tolist()):
        if parent[e] < n_old:
            cls.append(lat.edge_class[parent[e]])
        else:
            d = nodes[b] - nodes[a]
            cls.append("horizontal" if abs(d[2]) <= LEVEL_SLOPE * np.linalg.norm(d) else "diagonal")
    attrs = {}
    for name, v in lat.edge_attrs.items():
        col = np.empty(len(edges), dtype=v.dtype)
        old = parent < n_old
        col[old] = v[parent[old]]
        col[~old] = "measured" if name == "origin" else (np.zeros(1, dtype=v.dtype)[0] if v.dtype != object else None)
        attrs[name] = col
    deg = np.bincount(edges.ravel(), minlength=len(nodes))
    kind = np.where(deg >= 2, NODE_JOINT, NODE_END).astype(np.int8)
    npts = np.r_[lat.node_points, np.zeros(len(nodes) - lat.n_nodes, dtype=np.int64)]
    paths = [nodes[[a, b]] if (parent[e] >= n_old or not _same_ends(lat, parent[e], a, b)) else lat.edge_paths[parent[e]]
             for e, (a, b) in enumerate(edges.tolist())]
    out = Lattice(nodes=nodes, edges=edges, offset=lat.offset.copy(), node_points=npts, node_kind=kind,
                  edge_paths=paths, edge_class=cls, meta=dict(lat.meta), edge_attrs=attrs)
    report.update(members_found=int(len(new)), crossings=int(crossings),
                  length_m=round(float(np.linalg.norm(nodes[new[:, 1]] - nodes[new[:, 0]], axis=1).sum()), 2))
    return out, report


def _same_ends(lat, e, a, b) -> bool:
    return e < lat.n_edges and {int(a), int(b)} == set(lat.edges[e].tolist())


def _split_crossings(nodes, edges, is_new, tol):
    """Split each new edge and the edges it crosses (within ``tol``, both at least CROSS_CLEAR from their ends)
    at one crossing node: (edges, is_new, parent edge of each, nodes, crossings)."""
    nodes = [p for p in nodes]
    E = [tuple(e) for e in edges.tolist()]
    parent = list(range(len(E)))
    newf = list(is_new.tolist())
    crossings = 0
    queue = [k for k in range(len(E)) if newf[k]]
    for k in queue:
        if E[k] is None:
            continue
        a, b = E[k]
        p0, p1 = nodes[a], nodes[b]
        Lk = np.linalg.norm(p1 - p0)
        best = None
        for j in range(len(E)):
            if j == k or E[j] is None:
                continue
            c, d = E[j]
            if len({a, b, c, d}) < 4:
                continue
            q0, q1 = nodes[c], nodes[d]
            Lj = np.linalg.norm(q1 - q0)
            r = _cross(p0, p1, q0, q1)
            if r is None:
                continue
            s, t, dist = r
            if dist > tol or not (CROSS_CLEAR / Lk < s < 1 - CROSS_CLEAR / Lk) or \
                    not (CROSS_CLEAR / Lj < t < 1 - CROSS_CLEAR / Lj):
                continue
            if best is None or dist < best[0]:
                best = (dist, j, s, t)
        if best is None:
            continue
        _, j, s, t = best
        c, d = E[j]
        x = 0.5 * (p0 + s * (p1 - p0) + nodes[c] + t * (nodes[d] - nodes[c]))
        nodes.append(x)
        m = len(nodes) - 1
        for e, (u, v) in ((k, (a, b)), (j, (c, d))):
            E[e] = None
            for uv in ((u, m), (m, v)):
                E.append(uv)
                parent.append(parent[e])
                newf.append(newf[e])
            if newf[e]:
                queue.append(len(E) - 2)
                queue.append(len(E) - 1)
        crossings += 1
    keep = [i for i, e in enumerate(E) if e is not None]
    return (np.array([E[i] for i in keep], dtype=np.int64).reshape(-1, 2), np.array([newf[i] for i in keep]),
            np.array([parent[i] for i in keep], dtype=np.int64), np.array(nodes), crossings)
