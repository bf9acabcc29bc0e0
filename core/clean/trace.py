"""Members traced in the points: straight runs of points, for clouds that sample members along their length.

A UAV laser scan of a pylon (0.1-0.3 m between points along a member, a few cm of
noise, members not sampled across their width) shows every member as a line of
points.  Voxels there bridge the holes between the points, but their skeleton
merges the members where they come close (joints, crossings) and the lattice
misses whole braces.  Here the lines are found in the points themselves:

1. **local lines** (:func:`local_lines`): for every point, among the lines through
   it and one of its ``k`` nearest neighbours (within ``radius``), the one that
   passes within ``tol`` of the most neighbours -- a line sampled by a few points
   of a member even where other members meet it (a principal axis would average
   the two);
2. **growth** (:func:`grow_line`): from the point whose local line holds the most
   neighbours, the line is followed through the points within ``tol`` of it while
   no gap along it exceeds ``gap``, refitted on its run (principal axis) and
   followed again; a run of at least ``min_points`` points and ``min_length`` metres
   that explains enough points no earlier line explained is a member; its points no
   longer seed lines; the next seed is the best unexplained point.  Seeds are grown several at a time
   ahead of their turn (:func:`in_turn`, :func:`grow_lines`: one ball query a round for all the lines
   being followed), those a member found before their turn passed over: the members are those one
   seed at a time gives;
3. the lines are :class:`~.members.Members` (centre, direction, extent, support and
   the moments of their points), so the clean stage's joints, edges, pruning and
   classification (:func:`~.clean.lattice_from_members`) build the lattice from
   them as from members fitted to a skeleton.

The tolerance follows the scatter of the points about their lines: measured on the
local lines (the RMS distance of their inliers), ``TOL_FACTOR`` times it, within
``TOL_RANGE``.  Lengths follow the point spacing (:class:`TraceParams`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from itertools import chain

import numpy as np
from ..spatial import cKDTree

from ..errors import ParameterError
from .members import Members

#: the tolerance is this many times the RMS scatter of the points about their local lines ...
TOL_FACTOR = 3.0
#: ... within these bounds (m)
TOL_RANGE = (0.04, 0.25)
#: a point's own local line says something of a run through it when it holds this many neighbours ...
CONSISTENT_COUNT = 3
#: ... and agrees with the run when it is within this angle of it (degrees)
CONSISTENT_ANGLE = 20.0
#: the first local lines, which measure the scatter, take this tolerance (m)
FIRST_TOL = 0.08
#: points within this many tolerances of a member found seed no other line (they may still be on one)
SEED_BAND = 1.5
#: a line grown from a seed point gathers its points within this many tolerances first (the seed's own
#: scatter offsets it), then within the tolerance of the line refitted through them
FIRST_BAND = 1.5


@dataclass
class TraceParams:
    """How members are traced; lengths in metres, ``None``: from the point spacing."""

    #: neighbours tried for each point's local line
    neighbours: int = 24
    #: the local lines look this far (m); None: max(0.6, 5 x spacing)
    radius: float | None = None
    #: a point lies on a line within this distance (m); None: measured (TOL_FACTOR x the scatter)
    tol: float | None = None
    #: a line is followed across gaps along it of at most this (m); None: max(0.6, 4 x spacing)
    gap: float | None = None
    #: a member is at least this long (m); None: max(0.5, 3 x spacing)
    min_length: float | None = None
    #: ... and holds at least this many points
    min_points: int = 5
    #: a line is a member only when this share of its points (and at least min_points / 2) were
    #: explained by no earlier line
    new_share: float = 0.3
    #: at most this many members are traced
    max_members: int = 20_000
    #: a run is a member only when this share of its points whose own local line is sure agree with it
    #: (CONSISTENT_COUNT, CONSISTENT_ANGLE); 0: no check
    consistent_share: float = 0.5
    #: the second pass, on the points the first left: the local lines look this far (m); None:
    #: max(2.5, 15 x spacing) ...
    far_radius: float | None = None
    #: ... through this many neighbours ...
    far_neighbours: int = 48
    #: ... and follow gaps of at most this (m); None: max(1.0, 6 x spacing)
    far_gap: float | None = None

    def resolved(self, spacing: float, tol: float) -> "TraceParams":
        s = float(spacing)
        if not (s > 0 and math.isfinite(s)):
            raise ParameterError(f"trace: the point spacing must be > 0, got {spacing}")
        out = TraceParams(**asdict(self))
        out.radius = self.radius or max(0.6, 5.0 * s)
        out.tol = self.tol or tol
        out.gap = self.gap or max(0.6, 4.0 * s)
        out.min_length = self.min_length or max(0.5, 3.0 * s)
        out.far_radius = self.far_radius or max(2.5, 15.0 * s)
        out.far_gap = self.far_gap or max(1.0, 6.0 * s)
        return out

    def as_dict(self) -> dict:
        return asdict(self)


def nearest(tree: cKDTree, q: np.ndarray, k: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """(distances, indices) of the ``k`` nearest points of ``tree`` to each of ``q`` within ``radius``, the
    point itself first (what the local lines look at)."""
    return tree.query(q, k=min(k + 1, tree.n), distance_upper_bound=radius)


def local_lines(xyz: np.ndarray, tree: cKDTree, radius: float, tol: float, k: int = 24,
                chunk: int = 4000, rows: np.ndarray | None = None,
                near: tuple | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each point (of ``rows``, default all) the best line through it and one of its neighbours (of
    all the points, in ``tree``): (direction (n, 3), neighbours within ``tol`` of it (n,), RMS distance of
    those to it (n,)).  ``near``: :func:`nearest` for those points when known."""
    q = xyz if rows is None else xyz[rows]
    n = len(q)
    dirs = np.zeros((n, 3))
    count = np.zeros(n, dtype=np.int64)
    rms = np.full(n, np.nan)
    if n < 1 or len(xyz) < 2:
        return dirs, count, rms
    dist, nb = nearest(tree, q, k, radius) if near is None else near
    dist, nb = dist[:, 1:], nb[:, 1:]
    valid = np.isfinite(dist)
    nb = np.where(valid, nb, 0)
    for s in range(0, n, chunk):
        e = min(n, s + chunk)
        P = xyz[nb[s:e]] - q[s:e, None, :]  # (C, K, 3) neighbours about the point
        v = valid[s:e]
        L = np.sqrt((P * P).sum(axis=2))
        D = P / np.maximum(L, 1e-12)[..., None]
        cand = v & (L > radius / 4)  # a direction from a neighbour too close is noise
        proj = np.einsum("ckx,cjx->cjk", P, D)  # (C, candidate j, neighbour k)
        d2 = (L * L)[:, None, :] - proj * proj
        inl = (d2 < tol * tol) & v[:, None, :]
        cnt = np.where(cand, inl.sum(axis=2), -1)
        j = cnt.argmax(axis=1)
        rows = np.arange(e - s)
        count[s:e] = np.maximum(cnt[rows, j], 0)
        dirs[s:e] = D[rows, j]
        d2b = np.where(inl[rows, j], np.maximum(d2[rows, j], 0.0), 0.0)
        nin = inl[rows, j].sum(axis=1)
        rms[s:e] = np.where(nin > 0, np.sqrt(d2b.sum(axis=1) / np.maximum(nin, 1)), np.nan)
    return dirs, count, rms


def _refit_scatter(xyz: np.ndarray, tree: cKDTree, rows: np.ndarray, radius: float, tol: float, k: int,
                   near: tuple | None = None) -> np.ndarray:
    """For each point of ``rows``: the RMS distance of the inliers of its local line (:func:`local_lines`) to
    the line refitted through them (their principal axis; NaN with fewer than 5).  ``near``: :func:`nearest`
    for those points when known."""
    q = xyz[rows]
    near = nearest(tree, q, k, radius) if near is None else near
    dirs, count, _ = local_lines(xyz, tree, radius, tol, k, rows=rows, near=near)
    dist, nb = near
    valid = np.isfinite(dist)
    nb = np.where(valid, nb, 0)
    P = xyz[nb] - q[:, None, :]
    t = np.einsum("ckx,cx->ck", P, dirs)
    d2 = (P * P).sum(axis=2) - t * t
    w = (valid & (d2 < tol * tol)).astype(np.float64)
    n = w.sum(axis=1)
    mean = np.einsum("ck,ckx->cx", w, P) / np.maximum(n, 1)[:, None]
    C = P - mean[:, None, :]
    cov = np.einsum("ck,ckx,cky->cxy", w, C, C) / np.maximum(n, 1)[:, None, None]
    ev = np.linalg.eigvalsh(cov)  # ascending: the two smallest are the spread across the line
    out = np.sqrt(np.maximum(ev[:, 0] + ev[:, 1], 0.0))
    return np.where(n >= 5, out, np.nan)


def measure_tolerance(xyz: np.ndarray, tree: cKDTree, radius: float, k: int,
                      near: tuple | None = None) -> tuple[float, float]:
    """(tolerance, scatter): the RMS distance of the points about their local lines refitted through their
    inliers (median over the points), and TOL_FACTOR times it within TOL_RANGE.  Measured twice: the
    inliers of the first lines are those within FIRST_TOL, of the second within the first tolerance (a
    cut-off narrower than the scatter hides its tails, one wider takes in other members' points).  ``near``:
    :func:`nearest` for every point when known."""
    rows = np.arange(0, len(xyz), max(1, len(xyz) // 20_000))
    near = nearest(tree, xyz[rows], k, radius) if near is None else (near[0][rows], near[1][rows])
    tol, scatter = FIRST_TOL, FIRST_TOL / TOL_FACTOR
    for _ in range(2):
        sc = _refit_scatter(xyz, tree, rows, radius, tol, k, near)
        good = np.isfinite(sc)
        if good.sum() < 10:
            break
        scatter = float(np.median(sc[good]))
        tol = float(np.clip(TOL_FACTOR * scatter, *TOL_RANGE))
    return tol, scatter


#: the points near a line are gathered from balls along it this many tolerances apart (radius to match)
RUN_STEP = 3.0
#: a line is followed (its range widened, the points along it gathered again) at most this many times a fit
MAX_FOLLOW = 200


def _run_near(xyz, tree, c, d, lo, hi, tol):
    """Indices of the points within ``tol`` of the line c + t d for t in [lo, hi], sorted by t, and their t."""
    step = RUN_STEP * tol
    ns = max(2, int(math.ceil((hi - lo) / step)) + 1)
    S = c + np.outer(np.linspace(lo, hi, ns), d)
    gap = (hi - lo) / (ns - 1)
    found = tree.query_ball_point(S, r=math.sqrt(tol * tol + 0.25 * gap * gap) * 1.001)
    cand = np.unique(np.concatenate([np.asarray(f, dtype=np.int64) for f in found]))
    if not len(cand):
        return cand, np.zeros(0)
    rel = xyz[cand] - c
    t = rel @ d
    r2 = (rel * rel).sum(axis=1) - t * t
    ok = (r2 < tol * tol) & (t >= lo) & (t <= hi)
    cand, t = cand[ok], t[ok]
    o = np.argsort(t, kind="stable")
    return cand[o], t[o]


def grow_line(xyz, tree, c, d, tol, gap, iterations: int = 3):
    """The run of points along the line through ``c`` (direction ``d``) with no gap longer than ``gap``:
    (indices, centre, direction, t min, t max) after refitting it ``iterations`` times, or None."""
    lo, hi, t0 = -2.0 * gap, 2.0 * gap, 0.0
    run = np.zeros(0, dtype=np.int64)
    for it in range(iterations):
        # the first line runs through the seed, whose own scatter it carries: a wider band at first
        band = FIRST_BAND * tol if it == 0 and iterations > 1 else tol
        for _ in range(MAX_FOLLOW):  # follow the points along the line while they continue
            idx, t = _run_near(xyz, tree, c, d, lo, hi, band)
            if not len(idx):
                return None
            k = int(np.argmin(np.abs(t - t0)))
            breaks = np.flatnonzero(np.diff(t) > gap)
            before, after = breaks[breaks < k], breaks[breaks >= k]
            i0 = before[-1] + 1 if len(before) else 0
            i1 = after[0] if len(after) else len(t) - 1
            run, r0, r1 = idx[i0:i1 + 1], t[i0], t[i1]
            grew = False
            step = max(2.0 * gap, 0.5 * (hi - lo))  # geometric: a long member is followed in few queries
            if i1 == len(t) - 1 and r1 > hi - gap:
                hi, grew = r1 + step, True
            if i0 == 0 and r0 < lo + gap:
                lo, grew = r0 - step, True
            if not grew:
                break
        if len(run) < 3:
            return None
        c, d, tt = _principal_line(xyz[run], d)
        t0 = float(np.median(tt))
        lo, hi = float(tt.min()) - gap, float(tt.max()) + gap
    tt = (xyz[run] - c) @ d
    return run, c, d, float(tt.min()), float(tt.max())



def _principal_line(p, d):
    """The line through the points ``p``: (centre, direction -- their principal axis, turned as ``d`` --, the
    points' positions along it)."""
    cn = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - cn, full_matrices=False)
    dn = vt[0] if vt[0] @ d >= 0 else -vt[0]
    return cn, dn, (p - cn) @ dn


def _runs_near(xyz, tree, C, D, lo, hi, tol):
    """:func:`_run_near` for many lines at once (rows of ``C``, ``D``; ``lo``, ``hi`` arrays): (indices, t,
    the line each belongs to), sorted by line then t -- each line's part exactly what :func:`_run_near`
    gives for it (one ball query for all; t by the same product as there)."""
    m = len(C)
    step = RUN_STEP * tol
    ns = np.maximum(2, np.ceil((hi - lo) / step).astype(np.int64) + 1)
    spacing = (hi - lo) / (ns - 1)
    line = np.repeat(np.arange(m), ns)
    first = np.cumsum(ns) - ns
    along = lo[line] + spacing[line] * (np.arange(len(line)) - first[line])
    S = C[line] + along[:, None] * D[line]
    radius = np.sqrt(tol * tol + 0.25 * spacing * spacing) * 1.001
    found = tree.query_ball_point(S, r=radius[line], return_sorted=False)
    sizes = np.fromiter(map(len, found), dtype=np.int64, count=len(found))
    flat = np.fromiter(chain.from_iterable(found), dtype=np.int64, count=int(sizes.sum()))
    n = len(xyz)
    key = np.unique(np.repeat(line, sizes) * n + flat)  # each line's points once, by line then index
    of = key // n
    idx = key - of * n
    rel = xyz[idx] - C[of]
    t = np.empty(len(idx))
    bounds = np.searchsorted(of, np.arange(m + 1))
    for j in range(m):  # the same product as _run_near's (a row's dot product depends on how it is computed)
        a, b = bounds[j], bounds[j + 1]
        if b > a:
            t[a:b] = rel[a:b] @ D[j]
    r2 = (rel * rel).sum(axis=1) - t * t
    ok = (r2 < tol * tol) & (t >= lo[of]) & (t <= hi[of])
    idx, t, of = idx[ok], t[ok], of[ok]
    o = np.lexsort((t, of))  # stable: ties in t keep the index order, as _run_near's sort
    return idx[o], t[o], of[o]


def grow_lines(xyz, tree, C, D, tol, gap, iterations: int = 3) -> list:
    """:func:`grow_line` from many lines at once (rows of ``C``, ``D``): for each, exactly what
    :func:`grow_line` returns for it -- the lines still being followed gather their points in one query a
    round, the refits one by one (the same arithmetic)."""
    C = np.array(C, dtype=np.float64).reshape(-1, 3)
    D = np.array(D, dtype=np.float64).reshape(-1, 3)
    n = len(C)
    out: list = [None] * n
    lo, hi, t0 = np.full(n, -2.0 * gap), np.full(n, 2.0 * gap), np.zeros(n)
    tmin, tmax = np.zeros(n), np.zeros(n)
    runs: list = [None] * n
    alive = np.arange(n)
    for it in range(iterations):
        band = FIRST_BAND * tol if it == 0 and iterations > 1 else tol
        follow = alive
        for _ in range(MAX_FOLLOW):
            if not len(follow):
                break
            idx, t, of = _runs_near(xyz, tree, C[follow], D[follow], lo[follow], hi[follow], band)
            m = len(follow)
            start = np.searchsorted(of, np.arange(m))
            end = np.searchsorted(of, np.arange(m), side="right")
            has = end > start
            if not has.all():  # nothing near the line: no run
                alive = np.setdiff1d(alive, follow[~has], assume_unique=True)
            # the point nearest t0 (the first of equals), the stretch between the breaks about it
            dist = np.abs(t - t0[follow][of])
            low = np.full(m, np.inf)
            low[has] = np.minimum.reduceat(dist, start[has]) if len(dist) else np.zeros(0)
            at = np.flatnonzero(dist == low[of])
            _, firsts = np.unique(of[at], return_index=True)
            k = np.zeros(m, dtype=np.int64)
            k[np.unique(of[at])] = at[firsts]
            brk = np.ones(len(t), dtype=bool)  # a break after each point: a gap, or the line's last point
            if len(t):
                brk[:-1] = (np.diff(t) > gap) | (of[1:] != of[:-1])
            label = np.cumsum(np.r_[False, brk[:-1]]) if len(t) else np.zeros(0, dtype=np.int64)
            i0 = np.searchsorted(label, label[k[has]], side="left")
            i1 = np.searchsorted(label, label[k[has]], side="right") - 1
            grew = np.zeros(m, dtype=bool)
            rows = np.flatnonzero(has)
            f = follow[rows]
            r0, r1 = t[i0], t[i1]
            step = np.maximum(2.0 * gap, 0.5 * (hi[f] - lo[f]))
            up = (i1 == end[rows] - 1) & (r1 > hi[f] - gap)
            down = (i0 == start[rows]) & (r0 < lo[f] + gap)
            hi[f[up]] = (r1 + step)[up]
            lo[f[down]] = (r0 - step)[down]
            grew[rows] = up | down
            for j, s in enumerate(f.tolist()):
                runs[s] = idx[i0[j]:i1[j] + 1]
            follow = follow[grew]
        alive = np.array([s for s in alive.tolist() if len(runs[s]) >= 3], dtype=np.int64)
        if not len(alive):
            break
        along = []
        for s in alive.tolist():  # the lines refitted through their runs one by one ...
            C[s], D[s], tt = _principal_line(xyz[runs[s]], D[s])
            along.append(tt)
        t0[alive], tmin[alive], tmax[alive] = _medians_and_ends(along)  # ... their points' spread at once
        lo[alive], hi[alive] = tmin[alive] - gap, tmax[alive] + gap
    for s in alive.tolist():
        out[s] = (runs[s], C[s].copy(), D[s].copy(), float(tmin[s]), float(tmax[s]))
    return out


def _medians_and_ends(values: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The median (as np.median), least and greatest of each array of ``values`` (none empty)."""
    sizes = np.fromiter(map(len, values), dtype=np.int64, count=len(values))
    flat = np.concatenate(values)
    which = np.repeat(np.arange(len(values)), sizes)
    o = np.lexsort((flat, which))
    ordered = flat[o]
    first = np.cumsum(sizes) - sizes
    mid_lo, mid_hi = ordered[first + (sizes - 1) // 2], ordered[first + sizes // 2]
    median = np.where(sizes % 2 == 1, mid_lo, (mid_lo + mid_hi) / 2)
    return median, ordered[first], ordered[first + sizes - 1]


def _consistent(dirs: np.ndarray, count: np.ndarray, d: np.ndarray, p: "TraceParams") -> bool:
    """Whether a run's points agree with its direction ``d``: of those whose own local line holds at least
    ``CONSISTENT_COUNT`` neighbours, at least ``p.consistent_share`` run within ``CONSISTENT_ANGLE`` of ``d``
    (with fewer than three such points nothing is said against it)."""
    sure = count >= CONSISTENT_COUNT
    if sure.sum() < 3:
        return True
    agree = np.abs(dirs[sure] @ d) >= math.cos(math.radians(CONSISTENT_ANGLE))
    return float(agree.mean()) >= p.consistent_share


#: seeds grown ahead of their turn at once: at first this many ...
FIRST_BATCH = 8
#: ... at most this many (the batch doubles while few of its seeds are passed over at their turn, halves when
#: most are)
MAX_BATCH = 256


def in_turn(order, passed: np.ndarray, grow):
    """(seed, what ``grow`` gives for it) for the seeds of ``order`` in turn, leaving out those ``passed`` marks
    at their turn (the caller marks them as it goes).  ``grow(seeds)`` (a list, one item a seed) is asked for
    several seeds at once ahead of their turn: those marked before their turn come are grown for nothing, so
    the batch follows how many were (what the caller sees is what one seed at a time would give it: ``grow``
    must depend on its seeds alone)."""
    order = np.asarray(order, dtype=np.int64)
    at, size = 0, FIRST_BATCH
    while at < len(order):
        ahead = at + np.flatnonzero(~passed[order[at:]])  # where the seeds not passed over yet stand
        if not len(ahead):
            return
        batch = order[ahead[:size]]
        at = int(ahead[:size][-1]) + 1
        grown = grow(batch)
        wasted = 0
        for s, res in zip(batch.tolist(), grown):
            if passed[s]:
                wasted += 1
                continue
            yield s, res
        if wasted * 4 <= len(batch):
            size = min(2 * size, MAX_BATCH)
        elif wasted * 2 > len(batch):
            size = max(size // 2, 1)


@dataclass
class Trace:
    members: Members
    point_member: np.ndarray  # (N,) the member that first explained each point, -1: none
    tol: float
    scatter: float
    params: TraceParams
    seeds_tried: int = 0


def trace_members(xyz: np.ndarray, spacing: float, params: TraceParams | None = None) -> Trace:
    """Members traced in ``xyz`` (see the module doc)."""
    xyz = np.ascontiguousarray(xyz, dtype=np.float64).reshape(-1, 3)
    base = params or TraceParams()
    tree = cKDTree(xyz)
    radius = base.radius or max(0.6, 5.0 * float(spacing))
    first_near = nearest(tree, xyz, base.neighbours, radius)  # every point's: the tolerance's and the first pass's
    if base.tol:
        tol, scatter = float(base.tol), float("nan")
    else:
        tol, scatter = measure_tolerance(xyz, tree, radius, base.neighbours, first_near)
    p = base.resolved(spacing, tol)
    owner = np.full(len(xyz), -1, dtype=np.int64)
    rows: list = []
    tried = 0
    # pass 1: lines the points show densely; pass 2: from the points left, lines seen over a longer
    # reach (a brace sampled every half metre: few neighbours near a point, many along its line)
    point_dir = point_count = None  # every point's own local line (pass 1): the direction its neighbours show
    for radius, gap, k in ((p.radius, p.gap, p.neighbours), (p.far_radius, p.far_gap, p.far_neighbours)):
        seeds = np.flatnonzero(owner < 0)
        if len(seeds) < p.min_points:
            break
        dirs, count, _ = local_lines(xyz, tree, radius, p.tol, k, rows=seeds,
                                     near=first_near if point_dir is None else None)  # pass 1: every point
        if point_dir is None:
            point_dir, point_count = dirs, count
        by_count = np.argsort(-count, kind="stable")
        by_count = by_count[count[by_count] >= p.min_points - 1]  # the rest seed nothing
        dir_of = np.zeros((len(xyz), 3))
        dir_of[seeds] = dirs
        seeded = owner >= 0

        def grow(batch, gap=gap):
            """The lines grown from the seeds ``batch``, each with the line followed on across the longer gaps
            when it is a member's length (what the loop below asks for, ahead of its turn)."""
            grown = grow_lines(xyz, tree, xyz[batch], dir_of[batch], p.tol, gap)
            longer: list = [None] * len(grown)
            if gap < p.far_gap:
                long_enough = [j for j, res in enumerate(grown)
                               if res is not None and len(res[0]) >= p.min_points and res[4] - res[3] >= p.min_length]
                if long_enough:
                    on = grow_lines(xyz, tree, [grown[j][1] for j in long_enough], [grown[j][2] for j in long_enough],
                                    p.tol, p.far_gap, iterations=1)
                    for j, res in zip(long_enough, on):
                        longer[j] = res
            return list(zip(grown, longer))

        for s, (res, longer) in in_turn(seeds[by_count], seeded, grow):
            seeded[s] = True
            tried += 1
            if res is None:
                continue
            run, c, d, t0, t1 = res
            if len(run) < p.min_points or t1 - t0 < p.min_length:
                continue
            # a line found is followed on across the longer gaps (a stretch seen thinly)
            if longer is not None and np.isin(run, longer[0]).all():
                run, c, d, t0, t1 = longer
            fresh = owner[run] < 0
            if fresh.sum() < max(p.min_points / 2.0, p.new_share * len(run)):
                continue
            if not _consistent(point_dir[run[fresh]], point_count[run[fresh]], d, p):
                continue  # points of other members lined up by chance: their own lines run elsewhere
            owner[run[fresh]] = len(rows)
            seeded[run] = True
            near, _ = _run_near(xyz, tree, c, d, t0, t1, SEED_BAND * p.tol)
            seeded[near] = True  # a seed beside a member found would follow it again
            rel = xyz[run] - c
            t = rel @ d
            across = (rel * rel).sum(axis=1) - t * t
            rows.append((c, d, t0, t1, len(run), float(np.mean(t * t)), float(np.mean(np.maximum(across, 0.0)))))
            if len(rows) >= p.max_members:
                break
    if rows:
        C, D, T0, T1, N, AV, CV = (np.array(col) for col in zip(*rows))
    else:
        C = D = np.zeros((0, 3))
        T0 = T1 = N = AV = CV = np.zeros(0)
    members = Members(piece_member=np.zeros(0, dtype=np.int64), centre=C.reshape(-1, 3), dir=D.reshape(-1, 3),
                      tmin=T0, tmax=T1, support=N.astype(np.float64), along_var=AV, across_var=CV)
    return Trace(members=members, point_member=owner, tol=tol, scatter=scatter, params=p, seeds_tried=tried)


#: the clean stage's lengths for traced members follow this many tolerances (its "resolution")
RESOLUTION_PER_TOL = 2.5


def trace_clean_params(trace: Trace, spacing: float, clean_params=None):
    """The clean stage's settings (joints, pruning, classes) for members traced with ``trace``: resolved at
    ``RESOLUTION_PER_TOL`` x the tolerance, at least 1.5 x the spacing (unless ``clean_params`` sets one)."""
    from .params import CleanParams

    cp = clean_params or CleanParams()
    return cp.resolved(cp.resolution or max(RESOLUTION_PER_TOL * trace.tol, 1.5 * float(spacing)))


def traced_lattice(xyz: np.ndarray, offset, spacing: float, params: TraceParams | None = None,
                   clean_params=None, trace: Trace | None = None):
    """The clean lattice of the members traced in ``xyz`` (local coordinates, ``offset`` their offset; or of a
    ``trace`` made on them already): ``meta["stage"] = "traced"``, ``meta["trace"]`` what was traced.
    ``clean_params``: the joints', pruning's and classification's settings (:func:`trace_clean_params`)."""
    import time

    from .clean import lattice_from_members

    t0 = time.perf_counter()
    tr = trace if trace is not None else trace_members(xyz, spacing, params)
    cp = trace_clean_params(tr, spacing, clean_params)
    m = tr.members
    keep = (m.tmax - m.tmin) >= cp.min_member_length
    t1 = time.perf_counter()
    lat = lattice_from_members(m, keep, cp, xyz, offset, meta={"stage": "traced", "trace": trace_report(tr, xyz, spacing)},
                               member_origin=["measured"] * len(m))
    lat.meta["trace"]["seconds"] = round(time.perf_counter() - t0, 3)
    lat.meta["trace"]["build_seconds"] = round(time.perf_counter() - t1, 3)
    return lat


def trace_report(tr: Trace, xyz: np.ndarray, spacing: float) -> dict:
    """What a trace found, for the lattice's meta."""
    return {"members_traced": len(tr.members), "tolerance_m": round(tr.tol, 4),
            "scatter_m": None if not math.isfinite(tr.scatter) else round(tr.scatter, 4),
            "points_explained": int((tr.point_member >= 0).sum()), "points": int(len(xyz)),
            "seeds_tried": tr.seeds_tried, "params": tr.params.as_dict(), "spacing_m": round(float(spacing), 4)}
