"""What one survey's points say about a member: are they there, where is its centreline, how bent is it.

Every member is a straight *chord* ``A -> B`` of the comparison's model
(the earlier survey's clean lattice, and the later survey's members the
earlier one lacks), in the common frame.  Both surveys' clouds are measured
against the same chords, so the difference of two measurements is the
change, whatever each survey's lattice made of the member.

1. **Points of a member**: the space around the chords is cut in cells of
   ``radius / 2`` (or a survey's own voxel grid is used, when the job made
   one); each cell goes to the chord nearest its centre (a
   :class:`ChordGrid`), and a cloud point to its cell's chord when it lies
   within ``radius`` of that chord's segment.  So a point near a joint goes
   to one member only.  The later survey is measured in its own frame, the
   chords moved there by the inverse of the alignment (its points stay as
   they are).
2. **Slices**: each chord is cut in slices of about :data:`SLICE_M`; the
   middle ones (leaving out :data:`END_MARGIN` of the chord, and at least
   :data:`MARGIN_RADII` radii, at either end: there the braces meet it)
   count.  Per slice: its points, and the *median* of each across
   component (from a histogram of 1 mm bins, interpolated): one streaming
   pass over the points, in blocks, with ``np.bincount`` sums only.
3. **Coverage**: the share of the middle slices holding
   :data:`MIN_SLICE_POINTS` points or more (a stray match or an outlier alone
   does not make a member).  A member that is gone leaves its middle empty;
   an occlusion gap empties a few.
4. **Centreline**: in the chord's frame (``t`` along it, 0 at A and 1 at B;
   ``d`` the two components across it) the slice medians are fitted by
   weighted least squares (weight: the slice's points) with
   ``d(t) = c0 + c1 t + s 4 t (1 - t)`` (the model of
   :mod:`towerskel.core.inspection.panels`; ``s`` is the bow, the rise at
   mid-member over the straight line between the centreline's ends).  A
   slice much denser than the member's median slice (a blob of matching
   noise smeared on it) is left out; the first fit leaves out the slices far
   from the member's median (:data:`START_MADS`: another member's points at a
   joint), and the fit is repeated with Tukey's biweight on the slices'
   residuals (:data:`IRLS_PASSES`, :data:`BIWEIGHT_C`).  The
   unit variance comes from the slice medians' scatter about the fit (so it
   holds whatever moves a slice: noise, blobs, uneven density), never below
   what the points' own scatter gives; the full covariance of
   ``(c0, c1, s)`` is kept, so every linear combination -- the bow, the
   centreline's ends -- has its standard error.
5. **The change between two surveys** (:func:`change_fit`): the same model
   fitted, the same way, on the two surveys' slice medians' differences,
   slice by slice over the whole chord (the ends too: what both surveys'
   slices hold alike there -- the joint's braces, a gusset -- cancels), each
   weighted by the inverse of the two medians' variances; a median's
   variance is read from its own points' quantiles about it
   (:func:`_median_variance`: an angle seen edge-on piles its points on one
   value and has a far steadier median than their spread says).  The bow's
   change and its error come from it: per member, per pair.

All of it is vectorized over the members (one 3 x 3 inverse per member).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: share of the chord at each end left out of the fit and of the coverage (the joints and their braces) ...
END_MARGIN = 0.08
#: ... and at least this many radii (m / m) from either end, at most MAX_MARGIN of the chord
MARGIN_RADII = 2.0
MAX_MARGIN = 0.3
#: a member is cut in slices of about this length (m), between MIN_SLICES and MAX_SLICES of them
SLICE_M = 0.1
MIN_SLICES = 10
MAX_SLICES = 60
#: a slice holding over this many times the member's median slice count is a blob, left out of the fit
DENSE_SLICE = 1.35
#: a slice counts for the coverage, and its median is fitted, when it has this many points
MIN_SLICE_POINTS = 3
#: a sparse scan's backing test: a middle slice is backed when the middle's slices within a window of this many
#: of the scan's point spacings along its members (:func:`member_spacing`) about it hold MIN_SLICE_POINTS points
#: (a member seen as well as the scan's best put twice that many there; a dense scan's window is the slice itself)
BACKING_SPACINGS = 2 * MIN_SLICE_POINTS
#: the scan's spacing along its members is read on the members it shows best: this percentile of their points
#: per metre
SPACING_QUANTILE = 75
#: the fit is repeated IRLS_PASSES times with Tukey's biweight (constant BIWEIGHT_C robust standard
#: deviations) on the slice medians' residuals
IRLS_PASSES = 4
BIWEIGHT_C = 4.685
#: the first fit leaves out slice medians beyond START_MADS x the member's median distance of its slice
#: medians from their median (at least START_FLOOR_M): another member's points at a joint, a blob
START_MADS = 5.0
START_FLOOR_M = 0.02
#: fewest slices for a centreline (three coefficients per component, and their errors)
MIN_FIT_SLICES = 6
#: the slice medians' histogram bins (m)
BIN_M = 0.001
#: a slice median's standard error is read from the quantiles 1/2 -+ MEDIAN_Z / (2 sqrt(n)) of its points
#: (the distribution-free 95 % interval of a median, MEDIAN_Z standard errors either side)
MEDIAN_Z = 1.96
#: points are measured in blocks of this many
BLOCK = 1_000_000
#: :meth:`ChordGrid.assign` takes the points in passes of this many: its per-point temporaries (a 3 x 3 frame and
#: an offset per point, about 100 bytes) stay in the cache instead of going through memory (a block's took half
#: its time); each point's figures are the same whatever the pass
ASSIGN_PASS = 65536


@dataclass
class Chords:
    """The members measured: straight chords in the common (local) frame."""

    a: np.ndarray  # (K, 3)
    b: np.ndarray  # (K, 3)

    def __post_init__(self):
        self.a = np.asarray(self.a, dtype=np.float64).reshape(-1, 3)
        self.b = np.asarray(self.b, dtype=np.float64).reshape(-1, 3)
        u = self.b - self.a
        self.length = np.linalg.norm(u, axis=1)
        self.u = u / np.maximum(self.length, 1e-12)[:, None]
        ref = np.where((np.abs(self.u[:, 2]) < 0.9)[:, None], np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
        e1 = np.cross(ref, self.u)
        self.e1 = e1 / np.maximum(np.linalg.norm(e1, axis=1), 1e-12)[:, None]
        self.e2 = np.cross(self.u, self.e1)

    def __len__(self) -> int:
        return len(self.a)

    def moved(self, fn, rotation: np.ndarray) -> "Chords":
        """The chords in another frame: ends through ``fn`` (a rigid motion), the across axes turned by
        ``rotation`` (so across components read the same in both frames)."""
        out = Chords(fn(self.a), fn(self.b))
        out.u = self.u @ rotation.T
        out.e1 = self.e1 @ rotation.T
        out.e2 = self.e2 @ rotation.T
        out.length = self.length.copy()
        return out

    def across(self, v: np.ndarray) -> np.ndarray:
        """(K, 2) components of vectors ``v`` (K, 3) across each chord (along e1, e2)."""
        return np.stack([(v * self.e1).sum(axis=1), (v * self.e2).sum(axis=1)], axis=1)

    def to_xyz(self, d: np.ndarray, which=None) -> np.ndarray:
        """Vectors (n, 3) from across components ``d`` (n, 2) of the chords ``which`` (default: all)."""
        d = np.asarray(d, dtype=np.float64).reshape(-1, 2)
        e1 = self.e1 if which is None else self.e1[np.atleast_1d(which)]
        e2 = self.e2 if which is None else self.e2[np.atleast_1d(which)]
        return d[:, :1] * e1 + d[:, 1:] * e2


@dataclass
class Slices:
    """One survey's slices of every chord (the :class:`ChordGrid`'s order): what a difference of two surveys'
    centrelines is fitted on (:func:`change_fit`)."""

    med: np.ndarray  # (S, 2) the median across offset of each slice's points (0 where empty)
    cnt: np.ndarray  # (S,) its points
    var: np.ndarray  # (S,) the variance of its median, per across component (:func:`_median_variance`)
    ok: np.ndarray  # (S,) not a blob, with MIN_SLICE_POINTS points or more (anywhere along the chord)
    own: np.ndarray  # (S,) its chord (the grid's)
    tc: np.ndarray  # (S,) its centre along the chord (t)
    mid: np.ndarray  # (S,) a middle slice


@dataclass
class Evidence:
    """One survey's points measured against the chords (per member; NaN where not fitted)."""

    points: np.ndarray  # (K,) points within the radius, over the whole chord
    fit_points: np.ndarray  # (K,) points the centreline was fitted on (after trimming)
    coverage: np.ndarray  # (K,) share of the middle's slices with a point
    coef: np.ndarray  # (K, 3, 2) c0, c1, s per across-component
    cov: np.ndarray  # (K, 3, 3) covariance of (c0, c1, s) per across-component (m^2, times s2)
    s2: np.ndarray  # (K,) 1 (NaN where not fitted): a scale of cov
    rms: np.ndarray  # (K,) RMS distance of the fitted slice medians from the centreline (m)
    t_ends: np.ndarray | None = None  # (K, 2) where the measured stretch of each chord starts and ends (t)
    slices: Slices | None = None  # the slices the centrelines were fitted on

    @property
    def fitted(self) -> np.ndarray:
        return np.isfinite(self.coef[:, 0, 0])

    def combo(self, w) -> tuple[np.ndarray, np.ndarray]:
        """(value (K, 2), standard error (K,) per component) of ``w[0] c0 + w[1] c1 + w[2] s``."""
        w = np.asarray(w, dtype=np.float64)
        val = np.einsum("j,kjc->kc", w, self.coef)
        var = np.einsum("i,kij,j->k", w, self.cov, w) * self.s2
        return val, np.sqrt(np.maximum(var, 0.0))

    def at(self, t: np.ndarray, bow: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """(value (K, 2), standard error (K,)) of the centreline's offset at position ``t`` (K,) of each chord
        (``bow`` False: of the straight line between its ends)."""
        t = np.asarray(t, dtype=np.float64)
        W = np.stack([np.ones_like(t), t, 4.0 * t * (1.0 - t) * bow], axis=1)
        val = np.einsum("kj,kjc->kc", W, self.coef)
        var = np.einsum("ki,kij,kj->k", W, self.cov, W) * self.s2
        return val, np.sqrt(np.maximum(var, 0.0))

    def stretch_end(self, which: int):
        """The offset of the straight line between the centreline's ends (its bow left out) at the start (0) or
        end (1) of the measured stretch: where the member lies, whatever its bow."""
        return self.at(self.t_ends[:, which], bow=False)

    def bow(self):
        return self.combo((0.0, 0.0, 1.0))

    def end(self, which: int):
        """The centreline's offset from the chord at A (0) or B (1)."""
        return self.combo((1.0, 0.0, 0.0) if which == 0 else (1.0, 1.0, 0.0))

    def mid(self):
        """The straight line between the centreline's ends, at mid-chord."""
        return self.combo((1.0, 0.5, 0.0))


def _samples(ch: Chords, step: float):
    n = np.ceil(ch.length / step).astype(np.int64) + 1
    own = np.repeat(np.arange(len(ch)), n)
    k = np.arange(len(own)) - np.repeat(np.cumsum(n) - n, n)
    t = (k / np.maximum(n - 1, 1)[own])[:, None]
    return ch.a[own] + t * (ch.b[own] - ch.a[own]), own


class ChordGrid:
    """The chords' slices, and the lookup of a point's chord: cells of ``radius / 2`` around the chords (or a
    survey's own voxels), each with the chord nearest its centre."""

    def __init__(self, ch: Chords, radius: float):
        self.chords, self.radius = ch, float(radius)
        K = len(ch)
        self.ns = np.clip(np.round(ch.length / SLICE_M), MIN_SLICES, MAX_SLICES).astype(np.int64)
        self.first = np.cumsum(self.ns) - self.ns
        self.margin = np.clip(np.maximum(END_MARGIN, MARGIN_RADII * radius / np.maximum(ch.length, 1e-9)), 0.0,
                              MAX_MARGIN)
        self.n_slices = int(self.ns.sum())
        self.own = np.repeat(np.arange(K), self.ns)
        self.tc = (np.arange(self.n_slices) - self.first[self.own] + 0.5) / self.ns[self.own]
        self.mid = (self.tc >= self.margin[self.own]) & (self.tc <= 1.0 - self.margin[self.own])
        self.nbins = int(np.ceil(2 * radius / BIN_M)) + 1
        self._cells = None
        self._frame = None

    def with_chords(self, ch: Chords) -> "ChordGrid":
        """The same slices on the same chords given in another frame (rigidly moved: same lengths)."""
        g = object.__new__(ChordGrid)
        g.__dict__.update(self.__dict__)
        g.chords, g._cells, g._frame = ch, None, None
        return g

    def cells(self):
        """(lower corner, cell size, shape, chord of each cell) of the cells within reach of a chord."""
        if self._cells is not None:
            return self._cells
        ch, radius = self.chords, self.radius
        cell = 0.5 * radius
        if len(ch) == 0:
            self._cells = (np.zeros(3), cell, np.ones(3, np.int64), np.full(1, -1, np.int32))
            return self._cells
        lo = np.minimum(ch.a.min(axis=0), ch.b.min(axis=0)) - radius
        hi = np.maximum(ch.a.max(axis=0), ch.b.max(axis=0)) + radius
        shape = np.maximum(np.ceil((hi - lo) / cell).astype(np.int64), 1)
        samples, own = _samples(ch, cell)
        near = np.zeros(tuple(shape), dtype=bool)
        near[tuple(np.clip(np.floor((samples - lo) / cell).astype(np.int64), 0, shape - 1).T)] = True
        reach = int(np.ceil(radius / cell))
        ball = np.linalg.norm(np.stack(np.meshgrid(*[np.arange(-reach, reach + 1)] * 3, indexing="ij")), axis=0)
        near = dilate(near, ball <= reach + 0.5)
        flat = np.flatnonzero(near.ravel())
        centres = (np.stack(np.unravel_index(flat, shape), axis=1) + 0.5) * cell + lo
        table = np.full(int(np.prod(shape)), -1, dtype=np.int32)
        table[flat] = self.nearest(centres, cell)
        self._cells = (lo, cell, shape, table)
        return self._cells

    def nearest(self, centres: np.ndarray, size: float) -> np.ndarray:
        """(n,) the chord nearest each of ``centres`` (boxes of side ``size``) within reach, else -1."""
        from ..spatial import cKDTree

        from ..cpus import query_workers

        if len(self.chords) == 0 or len(centres) == 0:
            return np.full(len(centres), -1, dtype=np.int32)
        samples, own = _samples(self.chords, 0.5 * self.radius)
        d, idx = cKDTree(samples).query(centres, distance_upper_bound=self.radius + 0.25 * self.radius
                                        + 0.87 * size, workers=query_workers())
        out = np.full(len(centres), -1, dtype=np.int32)
        ok = np.isfinite(d)
        out[ok] = own[idx[ok]]
        return out

    def chords_of(self, xyz: np.ndarray) -> np.ndarray:
        """(n,) the chord of each point's cell (-1: none within reach)."""
        lo, cell, shape, table = self.cells()
        ijk = np.floor((xyz - lo) * (1.0 / cell)).astype(np.int64)
        inside = np.all((ijk >= 0) & (ijk < shape), axis=1)
        m = np.full(len(xyz), -1, dtype=np.int32)
        ijk = ijk[inside]
        m[inside] = table[(ijk[:, 0] * shape[1] + ijk[:, 1]) * shape[2] + ijk[:, 2]]
        return m

    def assign(self, xyz: np.ndarray, chord=None):
        """(row, member, t along the chord, across offsets (n, 2)) of the points of ``xyz`` within the radius
        of their chord (``chord``: each row's, -1 for none; default: its cell's); in passes of
        :data:`ASSIGN_PASS` points."""
        if len(xyz) <= ASSIGN_PASS:
            row, m, o = self._assign(xyz, self.chords_of(xyz) if chord is None else chord)
            return row, m, o[:, 0], o[:, 1:]
        parts = []
        for s in range(0, len(xyz), ASSIGN_PASS):
            part = xyz[s:s + ASSIGN_PASS]
            row, m, o = self._assign(part, self.chords_of(part) if chord is None else chord[s:s + ASSIGN_PASS])
            parts.append((row + s, m, o))
        row, m, o = (np.concatenate([p[i] for p in parts]) for i in range(3))
        return row, m, o[:, 0], o[:, 1:]

    def assign_into(self, xyz: np.ndarray, chord: np.ndarray, member: np.ndarray, tdd: np.ndarray) -> int:
        """:meth:`assign` of ``xyz`` (each point's chord given) written into ``member`` and ``tdd`` (rows: t and
        the two across offsets) from their start, pass by pass: no arrays of a block's size made anew (what
        :func:`measure` reuses block after block); returns how many points it wrote."""
        n = 0
        for s in range(0, len(xyz), ASSIGN_PASS):
            _, m, o = self._assign(xyz[s:s + ASSIGN_PASS], chord[s:s + ASSIGN_PASS], rows=False)
            k = len(m)
            member[n:n + k] = m
            tdd[n:n + k] = o
            n += k
        return n

    def _assign(self, xyz: np.ndarray, m: np.ndarray, rows: bool = True):
        """(rows, members, (t, d1, d2) per point) of one pass; ``rows`` False: None for the rows.  The points'
        figures are the same operations on the same numbers whatever gathers them (``np.take``, faster than
        fancy indexing on rows)."""
        ch, r = self.chords, self.radius
        sel = np.flatnonzero(m >= 0)
        m = np.take(m, sel).astype(np.int64)
        if self._frame is None:  # per chord: (t per metre, e1, e2) as the rows of one 3 x 3
            self._frame = np.stack([ch.u / np.maximum(ch.length, 1e-12)[:, None], ch.e1, ch.e2], axis=1)
        v = np.take(xyz, sel, axis=0)
        v -= np.take(ch.a, m, axis=0)
        out = np.einsum("nij,nj->ni", np.take(self._frame, m, axis=0), v)
        t, d = out[:, 0], out[:, 1:]
        keep = np.flatnonzero((t >= 0.0) & (t <= 1.0) & (np.einsum("ij,ij->i", d, d) <= r * r))
        return (np.take(sel, keep) if rows else None), np.take(m, keep), np.take(out, keep, axis=0)


def dilate(mask: np.ndarray, structure: np.ndarray) -> np.ndarray:
    """``scipy.ndimage.binary_dilation(mask, structure)`` of a sparse 3-D mask and a centred, symmetric
    ``structure`` (odd sides): each set cell's neighbours at the structure's offsets set, outside the grid
    nothing -- the same cells, without importing scipy.ndimage (about 0.15 s of CPU)."""
    shape = np.asarray(mask.shape)
    on = np.argwhere(mask)
    out = np.zeros(mask.shape, dtype=bool)
    for off in np.argwhere(structure) - np.asarray(structure.shape) // 2:
        q = on + off
        q = q[np.all((q >= 0) & (q < shape), axis=1)]
        out[q[:, 0], q[:, 1], q[:, 2]] = True
    return out


def _hist_median(hist: np.ndarray, lo: float, width: float) -> np.ndarray:
    """(S,) the median of each row's histogram (bins of ``width`` from ``lo``), interpolated in its bin; NaN
    for an empty row."""
    return _hist_quantile(hist, lo, width, 0.5)


def _hist_quantile(hist: np.ndarray, lo: float, width: float, q) -> np.ndarray:
    """(S,) the quantile ``q`` (a share, or one per row) of each row's histogram, interpolated in its bin; NaN
    for an empty row."""
    c = np.cumsum(hist, axis=1)
    tot = c[:, -1]
    half = np.asarray(q, dtype=np.float64) * tot
    b = np.minimum((c < half[:, None]).sum(axis=1), hist.shape[1] - 1)
    rows = np.arange(len(hist))
    below = np.where(b > 0, c[rows, np.maximum(b - 1, 0)], 0.0)
    inbin = hist[rows, b]
    frac = np.where(inbin > 0, (half - below) / np.maximum(inbin, 1e-12), 0.5)
    out = lo + (b + frac) * width
    return np.where(tot > 0, out, np.nan)


def _median_variance(hist: np.ndarray, lo: float, width: float, cnt: np.ndarray) -> np.ndarray:
    """(S,) the variance of each row's median from the row's own distribution about it, whatever its shape:
    ``((q(1/2 + d) - q(1/2 - d)) / (2 z))^2`` with ``d = z / (2 sqrt(n))``, ``z`` :data:`MEDIAN_Z` -- the
    distribution-free confidence interval of a median (its order statistics) read as a standard error.  A
    member's section seen from one side (an angle's flange edge-on piles its points on one value) puts far
    less scatter in its median than the points' spread says; a wide blur, more.  At least the bins' own
    rounding (``width^2 / 12`` over the points)."""
    n = np.maximum(cnt, 1.0)
    d = np.minimum(MEDIAN_Z / (2.0 * np.sqrt(n)), 0.5)
    gap = _hist_quantile(hist, lo, width, 0.5 + d) - _hist_quantile(hist, lo, width, 0.5 - d)
    var = (gap / (2.0 * MEDIAN_Z)) ** 2
    return np.maximum(np.where(np.isfinite(var), var, 0.0), width * width / 12.0 / n)


def _robust_start(own: np.ndarray, med: np.ndarray, use: np.ndarray, K: int, spread2: np.ndarray,
                  cnt: np.ndarray) -> np.ndarray:
    """(S,) 1 for the slices within :data:`START_MADS` scaled median absolute deviations (at least
    :data:`START_FLOOR_M`, and the slice median's own error) of their member's median slice median, else 0."""
    keep = np.zeros(len(own))
    if not use.any():
        return keep
    dev = np.zeros((len(own), 2))
    for c in range(2):
        o = np.flatnonzero(use)
        m0 = _group_median(own[o], med[o, c], K)
        dev[:, c] = med[:, c] - np.where(np.isfinite(m0), m0, 0.0)[own]
    r = np.sqrt((dev * dev).sum(axis=1))
    o = np.flatnonzero(use)
    mad = _group_median(own[o], r[o], K)
    own_err = np.sqrt(2.0 * spread2 / np.maximum(cnt, 1.0))
    lim = np.maximum(START_MADS * np.where(np.isfinite(mad), mad, 0.0)[own], START_FLOOR_M) + 3.0 * own_err
    keep[use & (r <= lim)] = 1.0
    return keep


def _group_median(key: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """The median of ``values`` per group ``key`` (0..n-1; NaN for an empty group)."""
    out = np.full(n, np.nan)
    if len(key) == 0:
        return out
    span = float(np.ptp(values)) or 1.0
    o = np.argsort(key + 0.999 * (values - values.min()) / span)
    v = values[o]
    cnt = np.bincount(key, minlength=n)
    st = np.cumsum(cnt) - cnt
    ok = cnt > 0
    out[ok] = 0.5 * (v[st[ok] + (cnt[ok] - 1) // 2] + v[st[ok] + cnt[ok] // 2])
    return out


def _sandwich(own, X, w, r2, Ninv, base_w, spread2, s2, K) -> np.ndarray:
    """(K, 3, 3) covariance of the coefficients, per across-component: the jackknife-like sandwich
    ``N^-1 (sum w^2 e^2 x x^T / (1 - h)^2) N^-1`` (HC3: a slice with a large residual where the fit has
    leverage -- an end -- widens the error of what it pulls), each slice's squared residual at least its
    statistical variance; never below the model's ``s2 N^-1``."""
    h = w * np.einsum("si,sij,sj->s", X, np.where(np.isfinite(Ninv), Ninv, 0.0)[own], X)
    e2 = np.maximum(0.5 * r2, (np.pi / 2) * spread2 / np.maximum(base_w, 1e-12))
    g = (w * w * e2 / np.maximum(1.0 - h, 0.05) ** 2)
    M = np.zeros((K, 3, 3))
    for i in range(3):
        for j in range(i, 3):
            M[:, i, j] = M[:, j, i] = np.bincount(own, weights=g * X[:, i] * X[:, j], minlength=K)
    C = np.einsum("kij,kjl,klm->kim", Ninv, M, Ninv)
    model = s2[:, None, None] * Ninv
    # the larger of the two, direction by direction (their difference made positive semi-definite)
    d = C - model
    vals, vecs = np.linalg.eigh(np.where(np.isfinite(d), d, 0.0))
    return model + np.einsum("kij,kj,klj->kil", vecs, np.maximum(vals, 0.0), vecs)


def _fit(own, tc, medz, use, base_w, spread2, cnt, K):
    """The centrelines ``d(t) = c0 + c1 t + s 4t(1-t)`` of ``K`` members fitted on slice values ``medz`` (S, 2)
    at ``tc`` (S,) of their member ``own`` (S,): the slices ``use``, weighted ``base_w`` (a slice value's
    variance ~ 1 / weight), ``spread2`` (S,) per unit weight the values' statistical variance times
    ``2 / pi`` (a median's), ``cnt`` (S,) the weight the robust start's own error is taken from.  A robust
    start, then Tukey's biweight (module doc); returns (coef (K, 3, 2), cov (K, 3, 3), rms (K,), the last
    weights (S,), fitted (K,)), NaN where not fitted."""
    X = np.stack([np.ones(len(tc)), tc, 4.0 * tc * (1.0 - tc)], axis=1)
    # a robust start: slices far from the member's median of slice medians (another member's points near a
    # joint, a blob) are left out of the first fit, which the ends' leverage would let them bend
    w = base_w * _robust_start(own, medz, use, K, spread2, cnt)
    coef = np.full((K, 3, 2), np.nan)
    cov = np.full((K, 3, 3), np.nan)
    rms = np.full(K, np.nan)
    nsl = np.zeros(K, dtype=np.int64)
    for it in range(IRLS_PASSES + 1):
        N = np.zeros((K, 3, 3))
        R = np.zeros((K, 3, 2))
        for i in range(3):
            for j in range(i, 3):
                N[:, i, j] = N[:, j, i] = np.bincount(own, weights=w * X[:, i] * X[:, j], minlength=K)
            for c in range(2):
                R[:, i, c] = np.bincount(own, weights=w * X[:, i] * medz[:, c], minlength=K)
        nsl = np.bincount(own, weights=w > 0, minlength=K).astype(np.int64)
        ok = nsl >= MIN_FIT_SLICES
        ok[ok] &= np.abs(np.linalg.det(N[ok])) > 1e-12 * np.maximum(N[ok, 0, 0], 1.0) ** 3
        Ninv = np.full((K, 3, 3), np.nan)
        Ninv[ok] = np.linalg.inv(N[ok])
        coef = np.einsum("kij,kjc->kic", Ninv, R)
        res = medz - np.einsum("si,sic->sc", X, coef[own])
        r2 = np.where(use, (res * res).sum(axis=1), 0.0)
        r2 = np.where(np.isfinite(r2), r2, 0.0)
        W = np.bincount(own, weights=w, minlength=K)
        # per component: the residual variance of a unit-weight slice, from the slice medians' scatter about
        # the fit, never below what the points' own scatter gives (a median's variance: about pi/2 sigma^2 / n)
        emp = np.bincount(own, weights=w * r2, minlength=K) / (2.0 * np.maximum(nsl - 3, 1))
        floor = (np.pi / 2) * np.bincount(own, weights=w * spread2, minlength=K) / np.maximum(W, 1e-12)
        s2 = np.maximum(emp, floor)
        rms = np.sqrt(np.bincount(own, weights=w * r2, minlength=K) / np.maximum(W, 1e-12))
        if it == IRLS_PASSES:
            cov = _sandwich(own, X, w, r2, Ninv, base_w, spread2, s2, K)
            break
        # Tukey's biweight on the unit-weight residuals, scaled by their robust spread per member (the median
        # of a 2-D Gaussian residual's length is 1.1774 sigma)
        zr = np.sqrt(r2 * base_w)
        o = np.flatnonzero(use & (base_w > 0))
        scale = _group_median(own[o], zr[o], K) / 1.1774
        scale = np.maximum(np.where(np.isfinite(scale), scale, 0.0), np.sqrt(floor))
        u = zr / np.maximum(BIWEIGHT_C * scale[own], 1e-12)
        w = np.where(use & (u < 1.0), base_w * (1.0 - u * u) ** 2, 0.0)
    fitted = (nsl >= MIN_FIT_SLICES) & np.isfinite(coef[:, 0, 0])
    coef[~fitted] = np.nan
    cov[~fitted] = np.nan
    rms[~fitted] = np.nan
    return coef, cov, rms, w, fitted


def measure(grid: ChordGrid, xyz: np.ndarray, transform=None, voxels=None) -> Evidence:
    """The evidence of the points ``xyz`` for every chord of ``grid`` (see the module doc); ``transform``:
    a function applied to each block of points first; ``voxels``: (centres (A, 3) in the points' frame, side,
    each point's voxel (N,)) -- the survey's own voxel grid, looked up once per voxel instead of per point."""
    ch, r = grid.chords, grid.radius
    K, S, nb = len(ch), grid.n_slices, grid.nbins
    # counts as integers (added block by block, exact), the float sums block by block in the points' order
    points = np.zeros(K, dtype=np.int64)
    cnt = np.zeros(S, dtype=np.int64)
    sums = np.zeros((S, 2))
    sq = np.zeros(S)
    hist = np.zeros((2, S * nb), dtype=np.int64)
    vox_chord = grid.nearest(voxels[0], voxels[1]) if voxels is not None and transform is None else None
    size = min(BLOCK, len(xyz))
    member, tdd = np.empty(size, dtype=np.int64), np.empty((size, 3))  # one block's points, reused
    for start in range(0, len(xyz), BLOCK):
        block = xyz[start:start + BLOCK]
        if transform is not None:
            block = transform(block)
        chord = np.take(vox_chord, voxels[2][start:start + BLOCK]) if vox_chord is not None else \
            grid.chords_of(block)
        n = grid.assign_into(block, chord, member, tdd)
        m, t, d = member[:n], tdd[:n, 0], tdd[:n, 1:]
        points += np.bincount(m, minlength=K)
        ns = np.take(grid.ns, m)
        key = np.take(grid.first, m)
        key += np.minimum((t * ns).astype(np.int64), ns - 1)
        cnt += np.bincount(key, minlength=S)
        at = key * nb
        for c in range(2):
            dc = np.ascontiguousarray(d[:, c])
            sums[:, c] += np.bincount(key, weights=dc, minlength=S)
            b = ((dc + r) * (1.0 / BIN_M)).astype(np.int64)
            np.clip(b, 0, nb - 1, out=b)
            b += at
            hist[c] += np.bincount(b, minlength=S * nb)
        sq += np.bincount(key, weights=(d * d).sum(axis=1), minlength=S)
    points, cnt, hist = points.astype(np.float64), cnt.astype(np.float64), hist.astype(np.float64)
    own, mid, tc = grid.own, grid.mid, grid.tc
    n_mid = np.bincount(own, weights=mid, minlength=K)
    coverage = np.bincount(own, weights=mid & (cnt >= MIN_SLICE_POINTS), minlength=K) / np.maximum(n_mid, 1)
    # the median count of each member's middle slices
    med_cnt = _group_median(own[mid], cnt[mid], K)
    med_cnt = np.where(np.isfinite(med_cnt), med_cnt, 0.0)
    dense = cnt > DENSE_SLICE * np.maximum(med_cnt[own], 1.0)
    use = mid & ~dense & (cnt >= MIN_SLICE_POINTS)
    med = np.stack([_hist_median(hist[c].reshape(S, nb), -r, BIN_M) for c in range(2)], axis=1)
    # each slice median's own variance (per component, the mean of the two)
    med_var = 0.5 * sum(_median_variance(hist[c].reshape(S, nb), -r, BIN_M, cnt) for c in range(2))
    # the points' scatter about their slice median (from the moments), per component
    n1 = np.maximum(cnt, 1.0)
    spread2 = np.maximum((sq - 2 * (med * sums).sum(axis=1) + cnt * (med * med).sum(axis=1)) / (2 * n1), 0.0)
    spread2 = np.where(np.isfinite(spread2), spread2, 0.0)
    base_w = np.where(use, cnt, 0.0)  # a slice median's weight (its variance ~ 1 / n)
    medz = np.where(np.isfinite(med), med, 0.0)
    coef, cov, rms, w, ok = _fit(own, tc, medz, use, base_w, spread2, cnt, K)
    fit_points = np.bincount(own, weights=np.where(w > 0, cnt, 0.0), minlength=K).round().astype(np.int64)
    bad = ~ok
    return Evidence(points=points.round().astype(np.int64), fit_points=fit_points, coverage=coverage, coef=coef,
                    cov=cov, s2=np.where(bad, np.nan, 1.0), rms=rms, t_ends=np.stack([grid.margin, 1.0 - grid.margin], axis=1),
                    slices=Slices(medz, cnt, med_var, ~dense & (cnt >= MIN_SLICE_POINTS), own, tc, mid))


def member_spacing(ev: Evidence, lengths: np.ndarray) -> float:
    """The scan's point spacing along its members (m): one over the points per metre of the members' middles that
    the scan shows best (the upper quartile, of the members with :data:`MIN_SLICE_POINTS` middle points or more:
    a UAV scan's members crossing its scan lines hold a point per line, those lying in them many); NaN without
    slices."""
    sl = ev.slices
    if sl is None:
        return float("nan")
    K = len(ev.points)
    n_mid = middle_points(ev)
    share = np.bincount(sl.own, weights=sl.mid, minlength=K) / np.maximum(np.bincount(sl.own, minlength=K), 1)
    mid_len = np.asarray(lengths, dtype=np.float64) * share
    ok = (n_mid >= MIN_SLICE_POINTS) & (mid_len > 0)
    if not ok.any():
        return float("nan")
    return float(1.0 / np.percentile(n_mid[ok] / mid_len[ok], SPACING_QUANTILE))


def middle_points(ev: Evidence) -> np.ndarray:
    """(K,) the points in each member's middle slices (NaN without slices)."""
    sl = ev.slices
    if sl is None:
        return np.full(len(ev.points), np.nan)
    return np.bincount(sl.own, weights=np.where(sl.mid, sl.cnt, 0.0), minlength=len(ev.points))


def backed_coverage(ev: Evidence, lengths: np.ndarray, spacing: float) -> np.ndarray:
    """(K,) the share of each member's middle slices backed in the scan's own spacing: a middle slice is backed
    when the middle slices within :data:`BACKING_SPACINGS` x ``spacing`` about it (at least the slice itself) hold
    :data:`MIN_SLICE_POINTS` points.  With a spacing under a slice's length / :data:`BACKING_SPACINGS` this is
    :attr:`Evidence.coverage` (each slice on its own)."""
    sl = ev.slices
    K = len(ev.points)
    if sl is None or not np.isfinite(spacing) or spacing <= 0:
        return ev.coverage
    own, mid = sl.own, sl.mid
    ns = np.bincount(own, minlength=K)
    first = np.cumsum(ns) - ns
    slice_len = np.asarray(lengths, dtype=np.float64) / np.maximum(ns, 1)
    half = np.ceil(np.maximum(BACKING_SPACINGS * spacing / np.maximum(slice_len, 1e-12) - 1.0, 0.0) / 2.0)
    half = np.minimum(half, ns).astype(np.int64)
    idx = np.arange(len(own))
    lo = np.maximum(idx - half[own], first[own])
    hi = np.minimum(idx + half[own], first[own] + ns[own] - 1)
    c = np.concatenate([[0.0], np.cumsum(np.where(mid, sl.cnt, 0.0))])
    window = c[hi + 1] - c[lo]
    n_mid = np.bincount(own, weights=mid, minlength=K)
    return np.bincount(own, weights=mid & (window >= MIN_SLICE_POINTS), minlength=K) / np.maximum(n_mid, 1)


def change_fit(ea: Evidence, eb: Evidence) -> Evidence:
    """The change of every member's centreline between two surveys measured on the same chords (``ea``
    earlier, ``eb`` later, both with their :class:`Slices`): the model ``d(t) = c0 + c1 t + s 4t(1-t)``
    fitted, as :func:`measure` fits one survey's, on the *differences* of the two surveys' slice medians,
    slice by slice (the slices both surveys use), each weighted by the inverse of its variance (the sum of
    the two medians' own variances, :func:`_median_variance`).  What one member's slices hold in both surveys alike --
    its section, a gusset or bracket, the joint's other members, an uneven centreline -- cancels in the
    difference, so its residual scatter, and the error of the bow's change, is only what differs between the
    two surveys (noise, blur, blobs), per member and per pair.  ``points``: the fewer of the two surveys'
    points; ``coverage``: the share of the middle slices both use."""
    sa, sb = ea.slices, eb.slices
    K = len(ea.points)
    own, tc = sa.own, sa.tc
    use = sa.ok & sb.ok
    v = np.maximum(sa.var + sb.var, 1e-12)
    base_w = np.where(use, 1.0 / v, 0.0)
    diff = np.where(use[:, None], sb.med - sa.med, 0.0)
    # _fit's spread2 is per unit weight, times pi / 2 a slice's variance: 2 / pi makes it v
    coef, cov, rms, w, ok = _fit(own, tc, diff, use, base_w, np.full(len(own), 2.0 / np.pi), base_w, K)
    n_mid = np.bincount(own, weights=sa.mid, minlength=K)
    coverage = np.bincount(own, weights=use & sa.mid, minlength=K) / np.maximum(n_mid, 1)
    return Evidence(points=np.minimum(ea.points, eb.points), fit_points=np.minimum(ea.fit_points, eb.fit_points),
                    coverage=coverage, coef=coef, cov=cov, s2=np.where(ok, 1.0, np.nan), rms=rms,
                    t_ends=ea.t_ends)
