"""Which cloud points support which member, and what they say about its size.

Every beam of the lattice is sampled every :data:`SAMPLE_STEP_M` along its
straight node-to-node line; each cloud point (an even subset of at most
:data:`MAX_POINTS`) goes to the beam of its nearest sample when that lies
within :data:`SUPPORT_RADIUS_M`.  Per beam:

* ``support`` -- its points, scaled back to the whole cloud;
* ``coverage`` -- the share of its length (in tenths) with at least one point;
* ``width`` -- the outer size of its section: across the beam, the points'
  robust extent (5th to 95th percentile) is taken in two perpendicular
  directions, their larger is the width of the section at that rotation, and
  the smallest over rotations by 0, 30 and 60 degrees is the section's width
  (an angle or a box gives its leg or its larger side, a tube its diameter;
  scan noise widens it a little, see docs/inspection.md), from at least
  :data:`MIN_WIDTH_POINTS` points, else none; with its standard error
  ``width_sigma`` from the spread of the widths of four disjoint shares of
  its points;
* ``distance`` -- each point's distance to its beam's line (for the
  antenna search, which takes the points far from every structural member).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..cpus import query_workers

SAMPLE_STEP_M = 0.05
SUPPORT_RADIUS_M = 0.25
MAX_POINTS = 700_000
#: at most this many points per beam go into its width
WIDTH_POINTS = 600
#: a width needs this many points; its standard error needs WIDTH_SPLITS shares of MIN_SPLIT_POINTS each
MIN_WIDTH_POINTS = 20
WIDTH_SPLITS = 4
MIN_SPLIT_POINTS = 10
_ROTATIONS_DEG = (0.0, 30.0, 60.0)
_Q_LO, _Q_HI = 0.05, 0.95


@dataclass
class Support:
    xyz: np.ndarray  # (N, 3) the points looked at (the subset), local
    beam: np.ndarray  # (N,) beam of each point, -1: none within the radius
    distance: np.ndarray  # (N,) distance to that beam's line (inf: none)
    scale: float  # points of the whole cloud per point of the subset
    support: np.ndarray  # (K,) points per beam (whole cloud)
    coverage: np.ndarray  # (K,) share of tenths of the beam with points
    width: np.ndarray  # (K,) estimated section width (NaN: too few points)
    width_sigma: np.ndarray = None  # (K,) its standard error from the scatter of its points (NaN: too few)


def _samples(a: np.ndarray, b: np.ndarray, step: float):
    L = np.linalg.norm(b - a, axis=1)
    n = np.ceil(L / step).astype(np.int64) + 1
    own = np.repeat(np.arange(len(a)), n)
    k = np.arange(len(own)) - np.repeat(np.cumsum(n) - n, n)
    t = (k / np.maximum(n - 1, 1)[own])[:, None]
    return a[own] + t * (b[own] - a[own]), own


def group_quantile(values: np.ndarray, group: np.ndarray, n_groups: int, q: float) -> np.ndarray:
    """The ``q`` quantile (lower) of ``values`` in each of ``n_groups`` groups (NaN for an empty group)."""
    span = float(values.max() - values.min()) if len(values) else 0.0
    o = np.argsort(group + 0.999 * (values - (values.min() if len(values) else 0.0)) / (span or 1.0))
    cnt = np.bincount(group, minlength=n_groups)
    start = np.cumsum(cnt) - cnt
    pos = start + np.floor(q * np.maximum(cnt - 1, 0)).astype(np.int64)
    out = np.full(n_groups, np.nan)
    ok = cnt > 0
    out[ok] = values[o][pos[ok]]
    return out


def measure_support(lattice, xyz: np.ndarray, seed: int = 0) -> Support:
    """Support, coverage and width of every beam of ``lattice`` from the cloud points ``xyz`` (same local frame)."""
    from scipy.spatial import cKDTree

    K = lattice.n_edges
    stride = max(1, int(np.ceil(len(xyz) / MAX_POINTS)))
    pts = xyz[::stride]
    a, b = lattice.nodes[lattice.edges[:, 0]], lattice.nodes[lattice.edges[:, 1]]
    beam = np.full(len(pts), -1, dtype=np.int64)
    dist = np.full(len(pts), np.inf)
    empty = Support(pts, beam, dist, float(stride), np.zeros(K), np.zeros(K), np.full(K, np.nan), np.full(K, np.nan))
    if K == 0 or len(pts) == 0:
        return empty
    samples, own = _samples(a, b, SAMPLE_STEP_M)
    d, idx = cKDTree(samples).query(pts, distance_upper_bound=SUPPORT_RADIUS_M + SAMPLE_STEP_M,
                                    workers=query_workers())
    hit = np.flatnonzero(np.isfinite(d))
    m = own[idx[hit]]
    u = b[m] - a[m]
    L = np.linalg.norm(u, axis=1)
    u /= np.maximum(L, 1e-12)[:, None]
    rel = pts[hit] - a[m]
    t = (rel * u).sum(axis=1)
    lat = rel - t[:, None] * u
    r = np.linalg.norm(lat, axis=1)
    near = r <= SUPPORT_RADIUS_M
    hit, m, t, lat, r, L = hit[near], m[near], t[near], lat[near], r[near], L[near]
    beam[hit], dist[hit] = m, r
    support = np.bincount(m, minlength=K) * float(stride)
    tenth = np.clip((t / np.maximum(L, 1e-12) * 10).astype(np.int64), 0, 9)
    cov = np.zeros((K, 10), dtype=bool)
    cov[m, tenth] = True
    coverage = cov.mean(axis=1)
    width, width_sigma = _widths(lattice, m, lat, K, seed)
    return Support(pts, beam, dist, float(stride), support, coverage, width, width_sigma)


def _widths(lattice, m: np.ndarray, lat: np.ndarray, K: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The section width of every beam from its points' sideways offsets ``lat`` (see the module doc), and its
    standard error: the spread of the widths of :data:`WIDTH_SPLITS` disjoint shares of the points (each at
    least :data:`MIN_SPLIT_POINTS`), over the square root of their number; NaN where too few points."""
    rng = np.random.default_rng(seed)
    shuffle = rng.permutation(len(m))
    o = shuffle[np.argsort(m[shuffle], kind="stable")]  # each beam's points in a random order
    m, lat = m[o], lat[o]
    cnt = np.bincount(m, minlength=K)
    rank = np.arange(len(m)) - np.repeat(np.cumsum(cnt) - cnt, cnt)  # a beam without points repeats nothing
    keep = rank < WIDTH_POINTS
    m, lat = m[keep], lat[keep]
    d = lattice.nodes[lattice.edges[:, 1]] - lattice.nodes[lattice.edges[:, 0]]
    d /= np.maximum(np.linalg.norm(d, axis=1), 1e-12)[:, None]
    ref = np.where((np.abs(d[:, 2]) < 0.9)[:, None], np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
    e1 = np.cross(ref, d)
    e1 /= np.maximum(np.linalg.norm(e1, axis=1), 1e-12)[:, None]
    e2 = np.cross(d, e1)
    x, y = (lat * e1[m]).sum(axis=1), (lat * e2[m]).sum(axis=1)
    rank = rank[keep]

    def width_of(sel, groups, n_groups):
        best = np.full(n_groups, np.inf)
        for deg in _ROTATIONS_DEG:
            c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
            ext = []
            for v in (c * x[sel] + s * y[sel], -s * x[sel] + c * y[sel]):
                ext.append(group_quantile(v, groups, n_groups, _Q_HI) - group_quantile(v, groups, n_groups, _Q_LO))
            best = np.fmin(best, np.fmax(*ext))
        return best

    every = np.ones(len(m), dtype=bool)
    best = width_of(every, m, K)
    enough = np.bincount(m, minlength=K) >= MIN_WIDTH_POINTS
    width = np.where(enough & np.isfinite(best), best, np.nan)
    part = rank % WIDTH_SPLITS  # each beam's points (in random order) dealt into WIDTH_SPLITS shares
    parts = width_of(every, m * WIDTH_SPLITS + part, K * WIDTH_SPLITS).reshape(K, WIDTH_SPLITS)
    counts = np.bincount(m * WIDTH_SPLITS + part, minlength=K * WIDTH_SPLITS).reshape(K, WIDTH_SPLITS)
    ok = (counts >= MIN_SPLIT_POINTS).all(axis=1) & np.isfinite(parts).all(axis=1) & np.isfinite(width)
    sigma = np.full(K, np.nan)
    if ok.any():
        # a share's width scatters sqrt(WIDTH_SPLITS) times more than the whole's
        sigma[ok] = parts[ok].std(axis=1, ddof=1) / np.sqrt(WIDTH_SPLITS)
    return width, sigma
