"""Braces traced in the points no member explains, carried to the lattice at both ends (or at one, seen plainly).

:mod:`.backed` tests braces between two joints the lattice holds; a brace seen in a few points whose
ends meet a leg or another brace where the lattice has no joint (the traced leg runs through, the brace
it meets was not traced either) is missed there.  Here the brace is found from its points first:

* on the points no member explains (farther than the trace's tolerance from every member), each point's
  best local line over the trace's far reach (:func:`towerskel.core.clean.trace.local_lines`: a brace
  sampled every half metre has few neighbours near a point but many along its line), best first;
* the line is followed through those points while no gap along it exceeds the trace's gap
  (:func:`towerskel.core.clean.trace.grow_line`), at least :data:`MIN_POINTS` points; the seeds are grown
  several at a time ahead of their turn (:func:`~towerskel.core.clean.trace.in_turn`,
  :func:`~towerskel.core.clean.trace.grow_lines`), those a line followed before their turn passed over: the
  braces are those one seed at a time gives;
* each end is carried on along the line to the lattice -- the first joint within the tolerance of the
  line, or the first member the line meets within the tolerance -- at most the trace's gap beyond its
  last point (a brace's last points lie a tolerance or two short of the member it meets); a member met
  between its joints is split there, at a new joint;
* an end of a line the points show plainly (below) that the ray does not carry to the lattice so lands where
  the ray first passes within :data:`NEAR_TOLS` tolerances of a joint, or of a member it crosses at
  :data:`NEAR_ANGLE` or more (on the member, where it passes nearest), within :data:`NEAR_GAPS` gaps (both
  ends so first; if the points do not back that, one end so and the other free; else as before): a
  brace whose last points stop short of, or a little aside of, the chord or the leg it meets -- drawn a few
  decimetres off its points, or the scan losing the brace's last metre (on the real UAV towers most lines
  that met nothing ended 0.2-0.4 m from a member); a member running along it is not met so (no duplicate);
* a line that reaches the lattice at one end only is still a member when the points show it plainly --
  :data:`ONE_END_POINTS` points at least, over :data:`ONE_END_LENGTHS` times the trace's shortest member
  (a web diagonal of a cross-arm truss whose chord the fitted frame draws a few decimetres off its points,
  a K-brace meeting another brace the lattice does not hold): it ends at its last point, a free end; a
  line reaching the lattice at neither end is left out (it would be a part of its own);
* a segment between the two ends that runs along a member (parallel within :data:`ALONG_DEG`, its middle within
  the tolerance of it: a member drawn beside its own points, which were free, the line landed onto it) is
  not drawn again;
* the segment between the two ends is then tested as :mod:`.backed` tests a brace between joints (the
  points cover :data:`.backed.COVERED` of it, no hole longer than the gap, one point per
  :data:`.backed.SPACINGS_PER_POINT` spacings, their principal axis along it); its points back no other
  line.
"""

from __future__ import annotations

import math

import numpy as np

from ..lattice import Lattice
from ..spatial import cKDTree
from . import backed

#: a line is followed from this many free points at least
MIN_POINTS = 3
#: a point whose own local line runs within this angle of a line followed seeds no other (cosine)
AGREE_COS = math.cos(math.radians(20.0))
#: a line is carried on to the lattice at most this many gaps beyond its last point
REACH_GAPS = 1.0
#: a line reaching the lattice at one end only is a member when it holds this many points (4 x MIN_POINTS) ...
ONE_END_POINTS = 12
#: ... and is at least this many times the trace's shortest member long
ONE_END_LENGTHS = 2.0
#: an end of a line shown plainly that the ray does not carry to the lattice lands where the ray first passes
#: within NEAR_TOLS tolerances of a joint, or of a member it crosses at NEAR_ANGLE degrees or more, within
#: NEAR_GAPS gaps beyond its last point
NEAR_TOLS, NEAR_ANGLE, NEAR_GAPS = 2.0, 20.0, 2.0
#: a brace between its landings running along a member (parallel within this, its middle within the tolerance of
#: it) is that member's steel again -- drawn beside its points, so they were free -- and not drawn twice
ALONG_DEG = 6.0


def _arrays(nodes: list, edges: list) -> tuple:
    """The lists being rebuilt as arrays for :func:`_landing`: (nodes (n, 3), the live edges' indices (an
    array), their first and second ends' positions, the live edges' boxes' least and greatest corners)."""
    N = np.asarray(nodes)
    live = np.array([j for j, e in enumerate(edges) if e is not None], dtype=np.int64)
    E = np.array([edges[j] for j in live], dtype=np.int64).reshape(-1, 2)
    A, B = N[E[:, 0]], N[E[:, 1]]
    return N, live, A, B, np.minimum(A, B), np.maximum(A, B)


#: the boxes about a ray's reach are widened by this (m) against rounding: a row left out could not have met it
BOX_MARGIN = 1e-3


def _about(x, radius, arrays) -> tuple[np.ndarray, np.ndarray]:
    """The rows of the nodes and of the live edges of ``arrays`` (:func:`_arrays`) whose boxes come within
    ``radius`` of ``x`` in each coordinate (all a ray from ``x`` can meet within ``radius``), each at least two
    rows long when the lattice has two (a one-row product is worked out otherwise than a row of a longer one:
    the rows kept give the numbers all the rows give)."""
    N, _, _, _, lo, hi = arrays
    r = radius + BOX_MARGIN
    nodes = np.flatnonzero((np.abs(N - x) <= r).all(axis=1))
    edges = np.flatnonzero(((lo - r <= x) & (x <= hi + r)).all(axis=1))
    return _two(nodes, len(N)), _two(edges, len(lo))


def _two(rows: np.ndarray, n: int) -> np.ndarray:
    """``rows`` (increasing) with a row put in beside a lone one, when there are ``n`` >= 2."""
    if len(rows) != 1 or n < 2:
        return rows
    return np.array([0, rows[0]] if rows[0] else [0, 1], dtype=np.int64)


def _landing(x, u, reach, arrays, tol):
    """Where the ray from ``x`` along ``u`` first meets the lattice (:func:`_arrays`) within ``reach``:
    (distance, node or None, edge or None, fraction along the edge) or None.  Only the nodes and edges within
    the ray's reach are looked at (:func:`_about`): the same landing as over them all."""
    N, live, A, B, _, _ = arrays
    kn, ke = _about(x, max(reach, tol) + tol, arrays)
    rel = N[kn] - x
    t = rel @ u
    side = np.linalg.norm(rel - np.outer(t, u), axis=1)
    ok = (t > -tol) & (t <= reach) & (side <= tol)
    best = (float(t[ok].min()), int(kn[np.flatnonzero(ok)[np.argmin(t[ok])]]), None, None) if ok.any() else None
    if len(ke):
        s, f, hit = backed._seg_hits(x, u, reach, A[ke], B[ke], tol, lo=-tol)
        if hit.any():
            i = int(np.argmin(np.where(hit, s, np.inf)))
            if best is None or s[i] < best[0] - tol:
                best = (float(s[i]), None, int(live[ke[i]]), float(f[i]))
    return best


def _near_landing(x, u, reach, arrays, near):
    """Where the ray from ``x`` along ``u`` first passes within ``near`` of a joint, or of a member it crosses at
    :data:`NEAR_ANGLE` or more, within ``reach``: (distance along the ray, node or None, edge or None, fraction
    along the edge, the landing point: the joint, or the member's point nearest the ray) or None."""
    N, live, A, B, _, _ = arrays
    kn, ke = _about(x, max(reach, near) + near, arrays)  # all the ray can pass near (as in _landing)
    rel = N[kn] - x
    t = rel @ u
    side = np.linalg.norm(rel - np.outer(t, u), axis=1)
    ok = (t > -near) & (t <= reach) & (side <= near)
    best = None
    if ok.any():
        j = int(np.flatnonzero(ok)[np.argmin(t[ok])])
        best = (float(t[j]), int(kn[j]), None, None, N[kn[j]])
    if len(ke):
        A, B = A[ke], B[ke]
        s, f, hit = backed._seg_hits(x, u, reach, A, B, near, lo=-near)
        D = B - A
        crossing = np.abs(D @ u) <= math.cos(math.radians(NEAR_ANGLE)) * np.maximum(np.linalg.norm(D, axis=1), 1e-12)
        hit &= crossing
        if hit.any():
            i = int(np.argmin(np.where(hit, s, np.inf)))
            if best is None or s[i] < best[0] - near:
                best = (float(s[i]), None, int(live[ke[i]]), float(f[i]), A[i] + f[i] * D[i])
    return best


def _along_member(xa, xb, arrays, tol) -> bool:
    """Whether the segment ``xa`` -> ``xb`` runs along a member of the lattice (:func:`_arrays`): parallel within
    :data:`ALONG_DEG` degrees, its middle within ``tol`` of it."""
    _, _, A, B, _, _ = arrays
    if not len(A):
        return False
    d = xb - xa
    L = float(np.linalg.norm(d))
    D = B - A
    LD = np.linalg.norm(D, axis=1)
    par = np.abs(D @ d) >= math.cos(math.radians(ALONG_DEG)) * np.maximum(LD, 1e-12) * max(L, 1e-12)
    if not par.any():
        return False
    m = 0.5 * (xa + xb)
    f = np.clip(((m - A[par]) * D[par]).sum(axis=1) / np.maximum(LD[par] ** 2, 1e-12), 0.0, 1.0)
    return bool((np.linalg.norm(A[par] + f[:, None] * D[par] - m, axis=1) <= tol).any())


def _land(best, x, nodes, edges, parent):
    """The node index of a landing (a new joint splitting the edge met when it lands between joints; no landing,
    ``best`` None: a new free end at ``x``)."""
    if best is None:
        nodes.append(np.asarray(x, dtype=np.float64))
        return len(nodes) - 1
    _, node, edge, frac = best
    if node is not None:
        return node
    return backed.split_edge(nodes, edges, parent, edge, frac)


def trace_free_braces(lat: Lattice, pts: np.ndarray, tol: float, spacing: float) -> tuple[Lattice, dict]:
    """``lat`` with the braces traced in its unexplained ``pts`` and carried to it (module doc), and what was
    found; the new members are measured, split with the members they cross at crossing joints."""
    from ..clean.trace import TraceParams, grow_lines, in_turn, local_lines

    report = {"members_found": 0, "length_m": 0.0}
    if lat is None or lat.n_edges == 0 or len(pts) < MIN_POINTS or not (tol > 0 and spacing > 0):
        return lat, report
    pts = np.asarray(pts, dtype=np.float64)
    p = TraceParams().resolved(spacing, tol)
    gap = p.gap
    free = ~backed._explained(lat.nodes[lat.edges[:, 0]], lat.nodes[lat.edges[:, 1]], pts, tol)
    F = pts[free]
    if len(F) < MIN_POINTS:
        return lat, report
    tree = cKDTree(F)
    dirs, count, _ = local_lines(F, tree, p.far_radius, tol, p.far_neighbours)  # seeds: lines seen far
    nodes = [x for x in lat.nodes]
    edges = [tuple(e) for e in lat.edges.tolist()]
    parent = list(range(len(edges)))
    arrays = None  # nodes and edges as arrays, built again after they change
    used = np.zeros(len(F), dtype=bool)  # the points backing a brace found
    passed = np.zeros(len(F), dtype=bool)  # those and the points along a line followed already: seed nothing
    new = []
    reach = REACH_GAPS * gap
    order = np.argsort(-count, kind="stable")
    order = order[count[order] >= MIN_POINTS - 1]  # the rest seed nothing

    def grow(batch):
        """The lines grown from the seeds ``batch`` (ahead of their turn: :func:`~..clean.trace.in_turn`)."""
        return grow_lines(F, tree, F[batch], dirs[batch], tol, gap)

    for s, res in in_turn(order, passed, grow):
        if res is None:
            continue
        run, c, d, t0, t1 = res
        passed[run[np.abs(dirs[run] @ d) >= AGREE_COS]] = True  # their own lines run along it: followed
        run = run[~used[run]]
        if len(run) < MIN_POINTS:
            continue
        if arrays is None:
            arrays = _arrays(nodes, edges)
        last = ((c + t1 * d, d), (c + t0 * d, -d))
        ends = [_landing(x, u, reach, arrays, tol) for x, u in last]
        plain = len(run) >= ONE_END_POINTS and t1 - t0 >= ONE_END_LENGTHS * p.min_length
        at = [None if e is None else x + e[0] * u for e, (x, u) in zip(ends, last)]
        tries = [(ends, at)]
        if plain and (ends[0] is None or ends[1] is None):  # an end stopping short, or aside, of the member it
            near = [_near_landing(x, u, NEAR_GAPS * gap, arrays, NEAR_TOLS * tol) if e is None else None  # meets
                    for e, (x, u) in zip(ends, last)]
            for k in (0, 1):  # each end landed near alone (the other as the ray leaves it), then both
                if near[k] is not None and ends[1 - k] is None:
                    tries.insert(0, ([near[0][:4], None] if k == 0 else [None, near[1][:4]],
                                     [near[0][4], None] if k == 0 else [None, near[1][4]]))
            if any(n is not None for n in near):
                tries.insert(0, ([e if n is None else n[:4] for e, n in zip(ends, near)],
                                 [a if n is None else n[4] for a, n in zip(at, near)]))
        found = None  # landed near first; if the points do not back that, one end so, then as the ray carries it
        for ends, at in tries:
            if ends[0] is None and ends[1] is None:
                continue
            if (ends[0] is None or ends[1] is None) and not plain:
                continue  # one end in the air: only a line the points show plainly
            xa = at[0] if ends[0] else c + t1 * d  # a free end at the line's last point
            xb = at[1] if ends[1] else c + t0 * d
            if np.linalg.norm(xa - xb) < max(backed.MIN_LENGTH, 3.0 * spacing):
                continue
            if _along_member(xa, xb, arrays, tol):
                continue  # landed onto a member drawn beside its own points: the same steel drawn twice
            # the brace between its landings, tested as a brace between joints
            tl = Lattice(nodes=np.array([xa, xb]), edges=np.array([(0, 1)]))
            ok, backing = backed._test(tl, tl.edges, F, tree, tol, spacing, gap)
            if ok[0] and used[backing[0]].mean() <= 1.0 - backed.COVERED:
                found = ends, xa, xb, backing
                break
        if found is None:
            continue
        ends, xa, xb, backing = found
        arrays = None
        ia = _land(ends[0], xa, nodes, edges, parent)
        ib = _land(ends[1], xb, nodes, edges, parent)
        if ia == ib or any(e is not None and set(e) == {ia, ib} for e in edges):
            continue
        edges.append((ia, ib))
        parent.append(-1)
        new.append(len(edges) - 1)
        used[backing[0]] = True
        used[run] = True
        passed[backing[0]] = True
        passed[run] = True
        report["members_found"] += 1
        report["length_m"] += float(np.linalg.norm(nodes[ia] - nodes[ib]))
    if not new:
        return lat, report
    keep = [i for i, e in enumerate(edges) if e is not None]
    E = np.array([edges[i] for i in keep], dtype=np.int64)
    par = np.array([parent[i] for i in keep], dtype=np.int64)
    is_new = par < 0
    E, is_new, par2, N, crossings = backed._split_crossings(np.array(nodes), E, is_new, tol)
    par = np.where(is_new, -1, par[par2])
    report["crossings"] = int(crossings)
    report["length_m"] = round(report["length_m"], 2)
    return backed.rebuild(lat, N, E, par), report
