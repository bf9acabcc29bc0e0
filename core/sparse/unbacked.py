"""Members split where the points stop backing them: the stretch no point shows drawn as its own member.

A member is measured when points lie within the tolerance along 70 % of its length
(:mod:`towerskel.core.evidence`), so a measured member may run up to 30 % of its length through what the
scan does not show -- on an airborne scan a leg through the shadow of the body, a fitted arm beyond its
last points.  Drawn whole, that stretch looks measured.  Here each member is tested every half tolerance
along its axis; a stretch of :data:`GAP_TOLS` tolerance (and :data:`MIN_GAP` metres) at least without a
point within the tolerance is cut out as a member of its own, between nodes where the points stop and
start again; the evidence then finds that piece unsupported (inferred, with the member's own reason when
it had one: ``template`` for a fitted leg) and the pieces the points back measured.  A backed piece
shorter than a gap stays with the gaps beside it (a point or two inside a shadow backs no member); a
hole shorter than a gap, or than :data:`GAP_SHARE` of the member's length, is the scan's sampling; so, on a
scan sampling its members along their length, is a hole the member's line is backed on both sides of when the
trace follows a line across it (``interior_gap``).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..lattice import NODE_END, NODE_JOINT, Lattice

#: a stretch without a point is cut out when it is this many tolerances long ...
GAP_TOLS = 1.0
#: ... and at least this long (m) ...
MIN_GAP = 0.3
#: ... and this share of the member's length (a short hole in a long member is the scan's sampling)
GAP_SHARE = 0.1


def _cuts(covered: np.ndarray, t: np.ndarray, min_len: float, min_backed: float,
          interior_gap: float = 0.0) -> list[tuple[float, float, bool]]:
    """The pieces (t0, t1, backed) of a member tested at ``t`` (ascending, from 0 to its length): the
    stretches without a point at least ``min_len`` long are unbacked pieces; backed pieces shorter than
    ``min_backed`` join the unbacked ones beside them; a stretch without a point between two backed pieces
    and shorter than ``interior_gap`` is the scan's sampling (the member's line shown on both sides of it)."""
    n = len(t)
    if n < 2:
        return [(float(t[0]) if n else 0.0, float(t[-1]) if n else 0.0, True)]
    # runs of equal coverage, each spanning half a step beyond its first and last test position
    change = np.flatnonzero(np.diff(covered.astype(np.int8))) + 1
    starts, ends = np.r_[0, change], np.r_[change, n]
    mid = np.r_[0.0, 0.5 * (t[1:] + t[:-1]), t[-1]]
    runs = [[float(mid[s]), float(mid[e]), bool(covered[s])] for s, e in zip(starts, ends)]
    for r in runs:  # a short stretch without a point is sampling, not a gap
        if not r[2] and r[1] - r[0] < min_len:
            r[2] = True
    runs = _merged(runs)
    for r in runs:  # a short backed stretch between gaps (or at an end beside one) backs nothing
        if r[2] and r[1] - r[0] < min_backed:
            r[2] = False
    merged = _merged(runs)
    for k in range(1, len(merged) - 1):  # a hole with the member's line shown on both sides of it
        if not merged[k][2] and merged[k][1] - merged[k][0] < interior_gap:
            merged[k][2] = True
    merged = _merged(merged)
    if any(not r[2] for r in merged) and any(r[2] for r in merged):
        return [tuple(r) for r in merged]
    return [(0.0, float(t[-1]), bool(covered.mean() >= 0.5))]


def _merged(runs: list) -> list:
    """``runs`` ([start, end, backed]) with neighbours of one kind joined into one run."""
    out: list = []
    for r in runs:
        if out and out[-1][2] == r[2]:
            out[-1][1] = r[1]
        else:
            out.append(list(r))
    return out


def member_pieces(tree: cKDTree, A: np.ndarray, B: np.ndarray, tol: float,
                  interior_gap: float = 0.0) -> list[list[tuple[float, float, bool]]]:
    """Per member ``A[k]`` -> ``B[k]``: its pieces (t0, t1, backed), metres along it from ``A[k]`` -- one piece
    when it is not split (module doc; ``interior_gap``: :func:`_cuts`)."""
    min_len = max(MIN_GAP, GAP_TOLS * tol)
    L = np.linalg.norm(B - A, axis=1)
    if not len(L):
        return []
    step = tol / 2.0
    n = np.maximum(2, np.ceil(L / step).astype(np.int64) + 1)
    owner = np.repeat(np.arange(len(L)), n)
    k = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    t = k / np.repeat(n - 1, n) * L[owner]
    q = A[owner] + (B - A)[owner] * (t / np.maximum(L[owner], 1e-12))[:, None]
    d, _ = tree.query(q, distance_upper_bound=tol)
    hit = np.isfinite(d)
    starts = np.r_[0, np.cumsum(n)[:-1]]
    out = []
    for e in range(len(L)):
        if L[e] < 2 * min_len:
            out.append([(0.0, float(L[e]), True)])
            continue
        s = slice(starts[e], starts[e] + n[e])
        gap = max(min_len, GAP_SHARE * L[e])
        out.append(_cuts(hit[s], t[s], gap, gap, interior_gap))
    return out


def split_unbacked(lat: Lattice, pts: np.ndarray, tol: float,
                   interior_gap: float = 0.0) -> tuple[Lattice, dict]:
    """``lat`` with each member's stretches the points (local coordinates) do not show cut out as members of
    their own (module doc), and what was cut: ``members_split``, ``pieces_unbacked``, ``length_unbacked_m``.
    ``interior_gap``: a stretch without a point shorter than this, the member's line backed on both sides of
    it, stays in its member (:func:`_cuts`)."""
    report = {"members_split": 0, "pieces_unbacked": 0, "length_unbacked_m": 0.0}
    if lat is None or lat.n_edges == 0 or not len(pts) or not tol > 0:
        return lat, report
    tree = cKDTree(np.asarray(pts, dtype=np.float64))
    A, B = lat.nodes[lat.edges[:, 0]], lat.nodes[lat.edges[:, 1]]
    L = np.linalg.norm(B - A, axis=1)
    cuts = member_pieces(tree, A, B, tol, interior_gap)
    nodes = [p for p in lat.nodes]
    edges, parent = [], []
    for e in range(lat.n_edges):
        a, b = (int(x) for x in lat.edges[e])
        pieces = cuts[e]
        if len(pieces) == 1:
            edges.append((a, b))
            parent.append(e)
            continue
        u = (B[e] - A[e]) / L[e]
        ids = [a]
        for t0, t1, _ in pieces[:-1]:
            nodes.append(A[e] + t1 * u)
            ids.append(len(nodes) - 1)
        ids.append(b)
        for (t0, t1, backed), i, j in zip(pieces, ids[:-1], ids[1:]):
            edges.append((i, j))
            parent.append(e)
            if not backed:
                report["pieces_unbacked"] += 1
                report["length_unbacked_m"] += t1 - t0
        report["members_split"] += 1
    if not report["members_split"]:
        return lat, report
    report["length_unbacked_m"] = round(report["length_unbacked_m"], 2)
    nodes = np.array(nodes)
    edges = np.array(edges, dtype=np.int64)
    parent = np.array(parent, dtype=np.int64)
    deg = np.bincount(edges.ravel(), minlength=len(nodes))
    kind = np.where(deg >= 2, NODE_JOINT, NODE_END).astype(np.int8)
    npts = np.r_[lat.node_points, np.zeros(len(nodes) - lat.n_nodes, dtype=np.int64)]
    whole = np.bincount(parent, minlength=lat.n_edges)[parent] == 1
    paths = [lat.edge_paths[parent[i]] if whole[i] else nodes[list(edges[i])] for i in range(len(edges))]
    out = Lattice(nodes=nodes, edges=edges, offset=lat.offset.copy(), node_points=npts, node_kind=kind,
                  edge_paths=paths, edge_voxels=lat.edge_voxels[parent],
                  edge_class=[lat.edge_class[i] for i in parent.tolist()], meta=dict(lat.meta),
                  edge_attrs={name: v[parent] for name, v in lat.edge_attrs.items()})
    return out, report
