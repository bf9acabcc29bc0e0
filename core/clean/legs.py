"""The tower's legs, found from the members nearly along its axis (rule 2 of :mod:`.classify`).

A leg of a real cloud's lattice is seldom one connected track from foot to
top: it is broken where the cloud was thin, fitted panel by panel (wide
angle legs), missing for a stretch, or joined at a node by a diagonal nearly
along the axis (the single diagonal of a tall, narrow panel).  So a leg is
put together from its pieces (:func:`find_legs`):

1. **chains** (:func:`leg_chains`): near-axis members chained up the tower,
   each continuing the one below it from its top node (the straightest) or
   across a gap along its line, never turning by ``leg_angle`` or more;
2. **outside** (:func:`_outer_chains`): chains on the plan convex hull of the
   tall chains at their height (not the pole, nor the ladder rails);
3. **steady azimuth** (:func:`_steady_pieces`): about the axis line (the
   cloud's mean plan position slab by slab, :func:`_centre_line`) a leg keeps
   its azimuth, so a chain is cut where it turns about the axis; and a leg
   stands about as far from the axis as the others (:func:`_at_leg_distance`);
4. **one leg per azimuth** (:func:`_azimuth_groups`, :func:`_assemble_leg`):
   pieces at one azimuth are one leg, joined while each lies on the leg so
   far, its long pieces first; pieces standing much nearer or farther than
   the other legs are left out (:func:`_like_the_others`), and a leg spans at
   least ``leg_span_share`` of the tallest leg's height.

:class:`Legs` then gives each leg's plan position at any height.  Where no
height has three tall chains (a narrow body whose skeleton is one line up
its middle, as a sparse pylon's) the section is seen nowhere: the chains are
taken whole, azimuth and distance tell nothing there.
"""

from __future__ import annotations

import numpy as np

from ..components import component_labels
from .frame import TowerFrame
from .params import CleanParams

#: continuations of near-axis edges are looked for in blocks of edges: about this many pairs at a time (memory)
_PAIRS_AT_ONCE = 2_000_000
#: the cloud stands for the tower in the axis line when it has more points than this (else the lattice does)
_MIN_CLOUD_POINTS = 100
#: a leg piece stands at least this share of the farthest long piece's distance from the axis at its
#: height, and between this share of the other legs' distance there and its inverse
_LEG_DISTANCE_SHARE = 0.6
#: turns about the axis within this (radians) are rounding, not turns
_ROUNDING = 1e-9
#: beyond its ends a leg goes on along the line through its nodes in this share of its height at that end
_END_SHARE = 0.25


# ------------------------------------------------------------------ chains
def _up_ends(edges, fr: TowerFrame, idx):
    """(lower node, upper node, unit direction pointing up the tower) of edges ``idx``."""
    e = edges[idx]
    up = fr.h[e[:, 1]] >= fr.h[e[:, 0]]
    lo = np.where(up, e[:, 0], e[:, 1])
    hi = np.where(up, e[:, 1], e[:, 0])
    return lo, hi, fr.u[idx] * np.where(up, 1.0, -1.0)[:, None]


def _plan_at(fr: TowerFrame, lo, hi, hh):
    """Plan positions at heights ``hh`` of the lines through nodes ``lo`` and ``hi`` (one each)."""
    dh = fr.h[hi] - fr.h[lo]
    t = (hh - fr.h[lo]) / np.where(np.abs(dh) > 1e-9, dh, 1e-9)
    return fr.P[lo] + t[:, None] * (fr.P[hi] - fr.P[lo])


def _continuations(fr: TowerFrame, lo, hi, tol, max_gap):
    """Candidate pairs (I below J) of the edges with ends ``lo`` / ``hi``: J starts at I's top node,
    or above it across a gap of up to ``max_gap``, each one's near end within ``tol`` of the other's
    line.  Returns I, J and whether the two share the node."""
    from ..spatial import cKDTree

    h, P = fr.h, fr.P
    X = np.column_stack([h, P])
    tree = cKDTree(X[lo])
    block = max(16, _PAIRS_AT_ONCE // max(len(lo), 1))
    out = []
    for s in range(0, len(lo), block):
        near = tree.query_ball_point(X[hi[s:s + block]], r=max_gap + tol)
        I = np.repeat(np.arange(s, s + len(near)), [len(q) for q in near])
        J = np.fromiter((j for q in near for j in q), dtype=np.int64, count=len(I))
        keep = (I != J) & (h[lo[J]] >= h[hi[I]] - tol)  # J above I
        I, J = I[keep], J[keep]
        shared = hi[I] == lo[J]
        off_j = np.linalg.norm(_plan_at(fr, lo[I], hi[I], h[lo[J]]) - P[lo[J]], axis=1)
        off_i = np.linalg.norm(_plan_at(fr, lo[J], hi[J], h[hi[I]]) - P[hi[I]], axis=1)
        ok = shared | ((off_i <= tol) & (off_j <= tol))
        out.append((I[ok], J[ok], shared[ok]))
    return tuple(np.concatenate(c) for c in zip(*out))


def leg_chains(edges, fr: TowerFrame, idx, p: CleanParams) -> list[np.ndarray]:
    """Near-axis edges ``idx`` chained end to end up the tower: one edge array per chain.

    An edge continues the one below it when it starts at that one's top node, or across a gap of
    up to ``leg_gap_share`` of the edges' height span when each one's near end lies within
    ``face_tolerance`` of the other's line.  Each edge has at most one continuation above and one
    below, turning by less than ``leg_angle``: at a node first, the straightest first, then across
    the shortest gaps -- so a diagonal nearly along the axis leaving a leg's node does not take the
    leg over to the next one, and a leg broken by a gap is one chain."""
    lo, hi, u = _up_ends(edges, fr, idx)
    max_gap = p.leg_gap_share * float(fr.h[hi].max() - fr.h[lo].min())
    I, J, shared = _continuations(fr, lo, hi, p.face_tolerance, max_gap)
    turn = np.degrees(np.arccos(np.clip((u[I] * u[J]).sum(axis=1), -1.0, 1.0)))
    ok = turn < p.leg_angle
    I, J, turn, shared = I[ok], J[ok], turn[ok], shared[ok]
    gap = fr.h[lo[J]] - fr.h[hi[I]]
    above = -np.ones(len(idx), dtype=np.int64)
    below = -np.ones(len(idx), dtype=np.int64)
    for k in np.lexsort((turn, np.where(shared, 0.0, gap), ~shared)):  # a greedy matching: few pairs
        i, j = I[k], J[k]
        if above[i] < 0 and below[j] < 0:
            above[i], below[j] = j, i
    has = above >= 0
    comp = component_labels(len(idx), np.column_stack([np.flatnonzero(has), above[has]]))
    order = np.argsort(comp, kind="stable")
    return np.split(np.asarray(idx)[order], np.flatnonzero(np.diff(comp[order])) + 1)


# ------------------------------------------------------------------ outside of the section
def hull_margin(pts) -> float | None:
    """The largest signed distance of the last of the plan points ``pts`` ((m, 2)) from the lines of the
    edges of their convex hull (outward positive: 0 for a point on the hull, minus its distance to the
    boundary inside): what ``(eq[:, :2] @ p + eq[:, 2]).max()`` gives for Qhull's edge equations ``eq``
    (``scipy.spatial.ConvexHull``; unit outward normals), here from Andrew's monotone chain, so a clean run
    needs no Qhull (nor the scipy.linalg it imports: 0.05-0.1 s of CPU).  None when the points are all on one
    line; points on one line but for rounding, which Qhull also refuses, make a sliver on which every point
    lies to rounding (a margin within 1e-12 of 0: on the hull either way)."""
    pts = np.asarray(pts, dtype=np.float64)
    me = pts[-1]
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    P = [tuple(v) for v in pts[order].tolist()]

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for q in P:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 0:
            lower.pop()
        lower.append(q)
    for q in reversed(P):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 0:
            upper.pop()
        upper.append(q)
    ring = np.array(lower[:-1] + upper[:-1])  # counter-clockwise
    if len(ring) < 3:
        return None
    e = np.roll(ring, -1, axis=0) - ring
    n = np.column_stack([e[:, 1], -e[:, 0]]) / np.hypot(e[:, 0], e[:, 1])[:, None]  # outward for CCW
    d = -(n * ring).sum(axis=1)
    return float((n @ me + d).max())


def _on_hull(edges, fr: TowerFrame, cand_edges, ref, window, tol):
    """Whether each candidate edge lies on the outer plan hull of itself and the reference edges
    (``ref``, a mask over ``cand_edges``: those of the tall chains) at its mid-height, and whether
    the section is seen there.  The hull is that of the reference edges spanning that height, taken
    there; with fewer than 3 of them, of every reference edge reaching within ``window`` of it,
    taken there along its line (so that a tapering section is compared at one height); with fewer
    than 3 of those either (a narrow body's one skeleton line, the pole above the legs' top) the
    section is not seen and the edge counts as on the hull.  Short strands of noise around the
    tower do not make the section: they would hide the legs inside it."""
    lo, hi, _ = _up_ends(edges, fr, cand_edges)
    hl, hh = fr.h[lo], fr.h[hi]
    on = np.ones(len(cand_edges), dtype=bool)
    seen = np.zeros(len(cand_edges), dtype=bool)
    for i, hk in enumerate(fr.hm[cand_edges]):
        near = np.flatnonzero(ref & (hl <= hk) & (hh >= hk))
        if len(near) < 3:
            near = np.flatnonzero(ref & (hl - window <= hk) & (hh + window >= hk))
        if len(near) < 3:
            continue
        seen[i] = True
        others = near[near != i]
        pts = _plan_at(fr, lo[others], hi[others], np.full(len(others), hk))
        me = _plan_at(fr, lo[i:i + 1], hi[i:i + 1], np.array([hk]))[0]
        margin = hull_margin(np.vstack([pts, me]))
        if margin is None:  # all on one line: every one is on the hull
            continue
        on[i] = margin >= -tol
    return on, seen


def _outer_chains(edges, fr: TowerFrame, chains, p: CleanParams):
    """The chains spanning at least ``hull_window_min`` with ``leg_hull_share`` of their length on the
    outside of the section (made by the chains spanning ``leg_span_share`` of the tallest one's
    height); the edges where the section is seen (:func:`_on_hull`); the hull window."""
    h, L = fr.h, fr.L
    spans = [float(np.ptp(h[edges[ks]])) for ks in chains]
    cand = [ks for ks, s in zip(chains, spans) if s >= p.hull_window_min]
    if not cand:
        return [], np.zeros(0, dtype=np.int64), p.hull_window_min
    top_span = max(spans)
    tall = np.concatenate([ks for ks, s in zip(chains, spans) if s >= p.leg_span_share * top_span])
    cand_edges = np.sort(np.concatenate(cand))
    window = max(p.hull_window_share * top_span, p.hull_window_min)
    on, seen = _on_hull(edges, fr, cand_edges, np.isin(cand_edges, tall), window, p.face_tolerance)
    outer = [ks for ks in cand if L[ks][on[np.searchsorted(cand_edges, ks)]].sum() >= p.leg_hull_share * L[ks].sum()]
    return outer, cand_edges[seen], window


# ------------------------------------------------------------------ azimuth about the axis line
class _CentreLine:
    """The plan position of the tower's axis line, linear in height: ``c0 + c1 * h``."""

    def __init__(self, c0, c1):
        self.c0, self.c1 = np.asarray(c0, dtype=np.float64), np.asarray(c1, dtype=np.float64)

    def at(self, hh):
        return self.c0 + np.asarray(hh, dtype=np.float64)[..., None] * self.c1


def axis_points(nodes, edges, fr: TowerFrame, cloud_xyz):
    """(heights, plan positions, weights) standing for the tower in the axis line: the cloud's points
    (weights None: one each), else the lattice's edges (their mid-points, weighted by length)."""
    if cloud_xyz is not None and len(cloud_xyz) > _MIN_CLOUD_POINTS:
        ph, pP = fr.points(cloud_xyz)
        return ph, pP, None
    return fr.hm, fr.Pm, fr.L


def _centre_line(ph, pP, pw, h_lo, h_hi, slab) -> _CentreLine:
    """The axis line from points (heights ``ph``, plan ``pP``, weights ``pw``, None: one each) between ``h_lo`` and
    ``h_hi``: the weighted mean plan position in each slab ``slab`` thick across the axis, a
    straight line fitted through them, slabs far off it (more than 3 x the median miss) dropped.

    The mean of a slab is off the axis by a share of the section where the cloud is denser on one
    side (up to a tenth of it on the generator's clouds): azimuths about it are good to a few degrees."""
    sel = (ph >= h_lo) & (ph <= h_hi)
    if not sel.any():
        sel = np.ones(len(ph), dtype=bool)
    ph, pP = ph[sel], pP[sel]
    k = np.floor((ph - ph.min()) / max(slab, 1e-9)).astype(np.int64)
    if pw is None:  # unit weights: the same sums (1.0 * x is x; whole counts are exact) without the products
        w = np.bincount(k).astype(np.float64)
        full = w > 0
        hs = np.bincount(k, weights=ph)[full] / w[full]
        cs = np.stack([np.bincount(k, weights=pP[:, j])[full] for j in (0, 1)], axis=1) / w[full][:, None]
    else:
        pw = pw[sel]
        w = np.bincount(k, weights=pw)
        full = w > 0
        hs = np.bincount(k, weights=pw * ph)[full] / w[full]
        cs = np.stack([np.bincount(k, weights=pw * pP[:, j])[full] for j in (0, 1)], axis=1) / w[full][:, None]
    if len(hs) < 3:
        return _CentreLine(cs.mean(axis=0), np.zeros(2))
    keep = np.ones(len(hs), dtype=bool)
    for _ in range(2):
        A = np.column_stack([np.ones(keep.sum()), hs[keep]])
        coef = np.linalg.lstsq(A, cs[keep], rcond=None)[0]
        miss = np.linalg.norm(cs - coef[0] - hs[:, None] * coef[1], axis=1)
        keep = miss <= max(3.0 * float(np.median(miss)), 1e-9)
        if keep.sum() < 3:
            break
    return _CentreLine(coef[0], coef[1])


def _azimuths(fr: TowerFrame, centre: _CentreLine, nid):
    """Azimuth (radians) of nodes ``nid`` about the axis line."""
    d = fr.P[nid] - centre.at(fr.h[nid])
    return np.arctan2(d[:, 1], d[:, 0])


def _mean_azimuth(az, w):
    return float(np.arctan2((w * np.sin(az)).sum(), (w * np.cos(az)).sum()))


def _steady_pieces(edges, fr: TowerFrame, chains, seen, centre: _CentreLine, close):
    """The chains cut into runs that keep their azimuth about the axis within ``close`` (radians):
    an edge turning by more is left out (a diagonal nearly along the axis, from one leg to the next,
    taken for a leg's continuation), and a run turning slowly (a long diagonal fitted in several
    pieces) is cut where it has turned by more.  Where the section is seen nowhere (no ``seen``
    edges: a narrow body's one skeleton line, whose azimuth means nothing) the chains stay whole.
    Returns the runs and their mean azimuths."""
    pieces, az = [], []
    judge = len(seen) > 0
    for ks in chains:
        ks = ks[np.argsort(fr.hm[ks])]  # a chain runs up the tower: in order along it
        a = _azimuths(fr, centre, edges[ks].ravel()).reshape(-1, 2)
        run, start = [], None
        for k in range(len(ks)):
            turned = np.abs(np.angle(np.exp(1j * (a[k] - (a[k, 0] if start is None else start))))).max()
            if judge and np.abs(np.angle(np.exp(1j * (a[k, 1] - a[k, 0])))) > close + _ROUNDING:
                run.append(-1)  # left out
                start = None
                continue
            if start is None or (judge and turned > close + _ROUNDING):
                start = a[k, 0]
                run.append(k)  # a new run starts here
            else:
                run.append(run[-1])
        run = np.array(run)
        for r in np.unique(run[run >= 0]):
            sel = run == r
            pieces.append(ks[sel])
            az.append(_mean_azimuth(a[sel].ravel(), np.repeat(fr.L[ks][sel], 2)))
    return pieces, np.array(az)


def _at_leg_distance(edges, fr: TowerFrame, pieces, seen, centre: _CentreLine, long_span):
    """Whether each piece stands about as far from the axis as the other long pieces (spanning at
    least ``long_span``) at its height, as the legs of a section do: at least ``_LEG_DISTANCE_SHARE``
    times the farthest of them there (across heights none spans: interpolated; beyond them: at
    their nearest height), at most of its nodes.  A ladder's rails, or the pole on the top, are
    nearer.  Where the section is seen nowhere (no ``seen`` edges: a narrow body's one skeleton
    line) every piece does."""
    if not len(seen) or not len(pieces):
        return np.ones(len(pieces), dtype=bool)
    nodes = [np.unique(edges[ks].ravel()) for ks in pieces]
    allh = np.concatenate([fr.h[q] for q in nodes])
    dist = [np.linalg.norm(fr.P[q] - centre.at(fr.h[q]), axis=1) for q in nodes]
    # the long pieces' distances at every height (one row each; the short pieces give none): each piece is
    # judged against the farthest of the others there -- the largest of a column, or its second largest for
    # the piece that holds the largest (a matrix of every piece, copied per piece, grew with the square of
    # their number: a 774 k-point airborne tile, thousands of pieces, took over 15 minutes and 1.1 GB here)
    long = [k for k, q in enumerate(nodes) if np.ptp(fr.h[q]) >= long_span]
    ref = np.full((len(long), len(allh)), -np.inf)
    for j, k in enumerate(long):
        q = nodes[k]
        o = np.argsort(fr.h[q])
        span = (allh >= fr.h[q][o][0]) & (allh <= fr.h[q][o][-1])
        ref[j, span] = np.interp(allh[span], fr.h[q][o], dist[k][o])
    fin = np.isfinite(ref)
    count = fin.sum(axis=0)
    cols = np.arange(len(allh))
    if len(long):
        top = np.argmax(ref, axis=0)
        first = ref[top, cols]
        rest = ref.copy()
        rest[top, cols] = -np.inf
        second = rest.max(axis=0)
    row = {k: j for j, k in enumerate(long)}
    out = []
    for k, (q, r) in enumerate(zip(nodes, dist)):
        j = row.get(k)
        spanned = (count - (fin[j] if j is not None else 0)) > 0
        if not spanned.any():
            out.append(True)
            continue
        farthest = first if j is None else np.where(top == j, second, first)
        o = np.argsort(allh[spanned])
        far = np.interp(fr.h[q], allh[spanned][o], farthest[spanned][o])
        out.append(float(np.mean(r < _LEG_DISTANCE_SHARE * far)) <= 0.5)
    return np.array(out, dtype=bool)


def _azimuth_groups(az, length, close):
    """Indices of ``az`` grouped by azimuth, groups in increasing azimuth: the longest piece not yet
    grouped leads a group, which the pieces within ``close`` (radians) of its azimuth join (no
    chaining: pieces scattered all round do not join two legs into one)."""
    lead = []
    member = -np.ones(len(az), dtype=np.int64)
    for i in np.argsort(-np.asarray(length), kind="stable"):
        if lead:
            d = np.abs(np.angle(np.exp(1j * (az[i] - az[lead]))))
            j = int(np.argmin(d))
            if d[j] < close:
                member[i] = j
                continue
        member[i] = len(lead)
        lead.append(i)
    return [list(np.flatnonzero(member == j)) for j in np.argsort(az[lead])]


# ------------------------------------------------------------------ legs
def _fits_leg(edges, fr: TowerFrame, nid, piece, p: CleanParams):
    """Whether most nodes of ``piece`` lie within ``face_tolerance`` of the leg through nodes ``nid``,
    plus tan(``leg_angle``) x their height from its nearest node (a leg's plan position moves by at
    most that much per metre: the pole standing on the top, at a leg's azimuth, does not fit)."""
    h, P = fr.h, fr.P
    q = np.unique(edges[piece].ravel())
    o = np.argsort(h[nid])
    hs, ps = h[nid][o], P[nid][o]
    at = np.stack([np.interp(h[q], hs, ps[:, 0]), np.interp(h[q], hs, ps[:, 1])], axis=1)
    k = np.searchsorted(hs, h[q])
    reach = np.minimum(np.abs(h[q] - hs[np.maximum(k - 1, 0)]), np.abs(h[q] - hs[np.minimum(k, len(hs) - 1)]))
    slope = np.tan(np.radians(p.leg_angle))
    return (np.linalg.norm(P[q] - at, axis=1) <= p.face_tolerance + slope * reach).mean() >= 0.5


def _assemble_leg(edges, fr: TowerFrame, pieces, extent, p: CleanParams):
    """The pieces making one leg, from the pieces at its azimuth, or None without a piece
    ``leg_piece_length`` long.  The long pieces join longest first, each when it fits the leg so
    far (:func:`_fits_leg`); then the short ones lying beyond the leg's ends but within the height
    ``extent`` of all long pieces (not the pole on the top), nearest first: they tell where the
    leg goes where no long piece does; within its height its line through the long pieces is
    better known than a short piece's direction and place (a stray fragment there would bend it)."""
    h, min_length, tol = fr.h, p.leg_piece_length, p.face_tolerance
    length = np.array([fr.L[ks].sum() for ks in pieces])
    order = [i for i in np.argsort(-length, kind="stable") if length[i] >= min_length]
    if not order:
        return None
    taken = [pieces[order[0]]]
    nid = np.unique(edges[taken[0]].ravel())
    for i in order[1:]:
        if _fits_leg(edges, fr, nid, pieces[i], p):
            taken.append(pieces[i])
            nid = np.union1d(nid, edges[pieces[i]].ravel())
    short = [i for i in range(len(pieces)) if length[i] < min_length
             and h[edges[pieces[i]]].min() >= extent[0] - tol and h[edges[pieces[i]]].max() <= extent[1] + tol]
    while short:
        lo, hi = h[nid].min(), h[nid].max()
        gap = [max(lo - h[edges[pieces[i]]].max(), h[edges[pieces[i]]].min() - hi) for i in short]
        j = int(np.argmin(gap))
        i = short.pop(j)
        if gap[j] >= 0 and _fits_leg(edges, fr, nid, pieces[i], p):
            taken.append(pieces[i])
            nid = np.union1d(nid, edges[pieces[i]].ravel())
    return taken


def _weighted_median(values, weights):
    """Median of each column of ``values`` ((k, n), NaN: no value) with row weights ``weights`` ((k,))."""
    o = np.argsort(values, axis=0)  # NaN last
    w = np.where(np.isfinite(np.take_along_axis(values, o, axis=0)), np.asarray(weights, dtype=np.float64)[o], 0.0)
    c = np.cumsum(w, axis=0)
    first = np.argmax(c >= 0.5 * c[-1], axis=0)
    return np.take_along_axis(values, o, axis=0)[first, np.arange(values.shape[1])]


def _like_the_others(edges, fr: TowerFrame, legs, seen, centre: _CentreLine, p: CleanParams):
    """The legs (lists of pieces) without the pieces standing much nearer the axis or farther from it
    than the other legs at their height (the legs of a section stand about as far from the axis):
    at most of their nodes, outside ``_LEG_DISTANCE_SHARE`` and its inverse times the median of the
    others' distances where they stand (each leg weighted by its length: a few long legs outweigh
    many short strings of noise).  Strands of noise around the tower strung into a leg, far
    outside it at the foot, are left out; with fewer than 3 legs, or where the section is seen
    nowhere (no ``seen`` edges), nothing is."""
    if len(legs) < 3 or not len(seen):
        return legs
    models = [Legs.of(edges, fr, [np.concatenate(leg)], p) for leg in legs]
    weight = np.array([sum(fr.L[q].sum() for q in leg) for leg in legs])
    out = []
    for i, leg in enumerate(legs):
        kept = []
        others = [j for j in range(len(legs)) if j != i]
        for q in leg:
            nid = np.unique(edges[q].ravel())
            hq = fr.h[nid]
            c = centre.at(hq)
            d = np.array([np.where((hq >= models[j].legs[0][0][0]) & (hq <= models[j].legs[0][0][-1]),
                                   np.linalg.norm(models[j].at(0, hq) - c, axis=1), np.nan) for j in others])
            standing = np.isfinite(d).any(axis=0)  # heights where another leg stands
            if not standing.any():
                kept.append(q)
                continue
            others_d = _weighted_median(d[:, standing], weight[others])
            r = np.linalg.norm(fr.P[nid][standing] - c[standing], axis=1)
            off = (r < _LEG_DISTANCE_SHARE * others_d) | (r > others_d / _LEG_DISTANCE_SHARE)
            if np.mean(off) <= 0.5:
                kept.append(q)
        out.append(kept)
    return out


def find_legs(edges, fr: TowerFrame, idx, points, p: CleanParams) -> list[np.ndarray]:
    """The legs among the near-axis edges ``idx``: one edge array per leg, in increasing azimuth.

    ``points``: (heights, plan positions, weights) standing for the tower (:func:`axis_points`)."""
    outer, seen, window = _outer_chains(edges, fr, leg_chains(edges, fr, idx, p), p)
    if not outer:
        return []
    ends = fr.h[edges[np.concatenate(outer)]]
    centre = _centre_line(*points, float(ends.min()), float(ends.max()), window)
    close = np.radians(p.leg_merge_angle)
    pieces, az = _steady_pieces(edges, fr, outer, seen, centre, close)
    keep = _at_leg_distance(edges, fr, pieces, seen, centre, window)
    pieces, az = [q for q, k in zip(pieces, keep) if k], az[keep]
    if not pieces:
        return []
    length = np.array([fr.L[ks].sum() for ks in pieces])
    if not (length >= p.leg_piece_length).any():
        return []
    tall = fr.h[edges[np.concatenate([q for q, n in zip(pieces, length) if n >= p.leg_piece_length])]]
    extent = (float(tall.min()), float(tall.max()))
    legs = []
    for g in _azimuth_groups(az, length, close):
        leg = _assemble_leg(edges, fr, [pieces[i] for i in g], extent, p)
        if leg is not None:  # a group of short pieces only is no leg (strands of noise around the tower)
            legs.append(leg)
    legs = [np.concatenate(leg) for leg in _like_the_others(edges, fr, legs, seen, centre, p) if leg]
    if not legs:
        return []
    span = [float(np.ptp(fr.h[edges[ks]])) for ks in legs]
    return [ks for ks, s in zip(legs, span) if s >= p.leg_span_share * max(span)]


def side_by_side(spans, n):
    """Length of height along which at least ``n`` of the height ranges ``spans`` ((k, 2): low, high) overlap."""
    ends = np.concatenate([spans[:, 0], spans[:, 1]])
    step = np.concatenate([np.ones(len(spans)), -np.ones(len(spans))])
    o = np.lexsort((-step, ends))  # at one height, a range starting counts before one ending
    count = np.cumsum(step[o])
    return float((np.diff(ends[o]) * (count[:-1] >= n)).sum())


class Legs:
    """Each leg's plan position as a piecewise-linear function of height through its nodes, legs in
    increasing azimuth; beyond a leg's ends, along the line through its nodes in the last quarter
    of its height there (no steeper than ``max_slope``)."""

    def __init__(self, legs, max_slope):
        self.legs = legs  # [(heights sorted, plan positions)], one per leg
        self.n = len(legs)
        self.ends = [(self._end_line(hs, ps, True, max_slope), self._end_line(hs, ps, False, max_slope))
                     for hs, ps in legs]

    @classmethod
    def of(cls, edges, fr: TowerFrame, legs, p: CleanParams) -> "Legs":
        """The legs made of the edge arrays ``legs`` (from :func:`find_legs`), through their nodes."""
        out = []
        for ks in legs:
            nid = np.unique(edges[ks].ravel())
            o = np.argsort(fr.h[nid], kind="stable")
            out.append((fr.h[nid][o], fr.P[nid][o]))
        return cls(out, np.tan(np.radians(p.leg_angle)))

    @staticmethod
    def _end_line(hs, ps, low, max_slope):
        span = hs[-1] - hs[0]
        sel = hs <= hs[0] + _END_SHARE * span if low else hs >= hs[-1] - _END_SHARE * span
        h0, p0 = (hs[0], ps[0]) if low else (hs[-1], ps[-1])
        if np.ptp(hs[sel]) <= 1e-9:
            return h0, p0, np.zeros(2)
        A = np.column_stack([np.ones(sel.sum()), hs[sel] - h0])
        slope = np.linalg.lstsq(A, ps[sel], rcond=None)[0][1]
        n = np.linalg.norm(slope)
        return h0, p0, slope * (max_slope / n) if n > max_slope else slope

    def at(self, i, hh):
        """Plan position of leg ``i`` at heights ``hh``."""
        hs, ps = self.legs[i]
        hh = np.asarray(hh, dtype=np.float64)
        out = np.stack([np.interp(hh, hs, ps[:, 0]), np.interp(hh, hs, ps[:, 1])], axis=-1)
        for (h0, p0, slope), beyond in zip(self.ends[i], (hh < hs[0], hh > hs[-1])):
            if beyond.any():
                out[beyond] = p0 + (hh[beyond] - h0)[:, None] * slope
        return out

    def centre(self, hh):
        """Mean plan position of the legs at heights ``hh``: the axis line."""
        return np.mean([self.at(i, hh) for i in range(self.n)], axis=0)

    def along(self, edges, fr: TowerFrame, cand, tol):
        """Which of the edges ``cand`` lie along a leg, below its top: both ends within ``tol`` of it
        (below its lowest node, of its end line: the foot of a leg found higher up; above its top
        stands the pole)."""
        ha, hb = fr.h[edges[cand, 0]], fr.h[edges[cand, 1]]
        Pa, Pb = fr.P[edges[cand, 0]], fr.P[edges[cand, 1]]
        out = np.zeros(len(cand), dtype=bool)
        for i in range(self.n):
            hs = self.legs[i][0]
            out |= ((np.maximum(ha, hb) <= hs[-1] + tol)
                    & (np.linalg.norm(Pa - self.at(i, ha), axis=1) <= tol)
                    & (np.linalg.norm(Pb - self.at(i, hb), axis=1) <= tol))
        return out
