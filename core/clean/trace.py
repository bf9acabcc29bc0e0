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
   longer seed lines; the next seed is the best unexplained point;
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


def local_lines(xyz: np.ndarray, tree: cKDTree, radius: float, tol: float, k: int = 24,
                chunk: int = 4000, rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each point (of ``rows``, default all) the best line through it and one of its neighbours (of
    all the points, in ``tree``): (direction (n, 3), neighbours within ``tol`` of it (n,), RMS distance of
    those to it (n,))."""
    q = xyz if rows is None else xyz[rows]
    n = len(q)
    dirs = np.zeros((n, 3))
    count = np.zeros(n, dtype=np.int64)
    rms = np.full(n, np.nan)
    if n < 1 or len(xyz) < 2:
        return dirs, count, rms
    kk = min(k + 1, len(xyz))
    dist, nb = tree.query(q, k=kk, distance_upper_bound=radius)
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


def _refit_scatter(xyz: np.ndarray, tree: cKDTree, rows: np.ndarray, radius: float, tol: float, k: int) -> np.ndarray:
    """For each point of ``rows``: the RMS distance of the inliers of its local line (:func:`local_lines`) to
    the line refitted through them (their principal axis; NaN with fewer than 5)."""
    dirs, count, _ = local_lines(xyz, tree, radius, tol, k, rows=rows)
    q = xyz[rows]
    dist, nb = tree.query(q, k=min(k + 1, len(xyz)), distance_upper_bound=radius)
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


def measure_tolerance(xyz: np.ndarray, tree: cKDTree, radius: float, k: int) -> tuple[float, float]:
    """(tolerance, scatter): the RMS distance of the points about their local lines refitted through their
    inliers (median over the points), and TOL_FACTOR times it within TOL_RANGE.  Measured twice: the
    inliers of the first lines are those within FIRST_TOL, of the second within the first tolerance (a
    cut-off narrower than the scatter hides its tails, one wider takes in other members' points)."""
    rows = np.arange(0, len(xyz), max(1, len(xyz) // 20_000))
    tol, scatter = FIRST_TOL, FIRST_TOL / TOL_FACTOR
    for _ in range(2):
        sc = _refit_scatter(xyz, tree, rows, radius, tol, k)
        good = np.isfinite(sc)
        if good.sum() < 10:
            break
        scatter = float(np.median(sc[good]))
        tol = float(np.clip(TOL_FACTOR * scatter, *TOL_RANGE))
    return tol, scatter


#: the points near a line are gathered from balls along it this many tolerances apart (radius to match)
RUN_STEP = 3.0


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
        for _ in range(200):  # follow the points along the line while they continue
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
        p = xyz[run]
        cn = p.mean(axis=0)
        _, _, vt = np.linalg.svd(p - cn, full_matrices=False)
        dn = vt[0] if vt[0] @ d >= 0 else -vt[0]
        tt = (p - cn) @ dn
        c, d = cn, dn
        t0 = float(np.median(tt))
        lo, hi = float(tt.min()) - gap, float(tt.max()) + gap
    tt = (xyz[run] - c) @ d
    return run, c, d, float(tt.min()), float(tt.max())


def _consistent(dirs: np.ndarray, count: np.ndarray, d: np.ndarray, p: "TraceParams") -> bool:
    """Whether a run's points agree with its direction ``d``: of those whose own local line holds at least
    ``CONSISTENT_COUNT`` neighbours, at least ``p.consistent_share`` run within ``CONSISTENT_ANGLE`` of ``d``
    (with fewer than three such points nothing is said against it)."""
    sure = count >= CONSISTENT_COUNT
    if sure.sum() < 3:
        return True
    agree = np.abs(dirs[sure] @ d) >= math.cos(math.radians(CONSISTENT_ANGLE))
    return float(agree.mean()) >= p.consistent_share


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
    if base.tol:
        tol, scatter = float(base.tol), float("nan")
    else:
        tol, scatter = measure_tolerance(xyz, tree, radius, base.neighbours)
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
        dirs, count, _ = local_lines(xyz, tree, radius, p.tol, k, rows=seeds)
        if point_dir is None:
            point_dir, point_count = dirs, count
        order = seeds[np.argsort(-count, kind="stable")]
        count_of = dict(zip(seeds.tolist(), count.tolist()))
        dir_of = {i: dirs[j] for j, i in enumerate(seeds.tolist())}
        seeded = owner >= 0
        for s in order.tolist():
            if count_of[s] < p.min_points - 1:
                break
            if seeded[s]:
                continue
            seeded[s] = True
            tried += 1
            res = grow_line(xyz, tree, xyz[s].copy(), dir_of[s], p.tol, gap)
            if res is None:
                continue
            run, c, d, t0, t1 = res
            if len(run) < p.min_points or t1 - t0 < p.min_length:
                continue
            if gap < p.far_gap:  # a line found is followed on across the longer gaps (a stretch seen thinly)
                longer = grow_line(xyz, tree, c, d, p.tol, p.far_gap, iterations=1)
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
