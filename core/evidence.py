"""Evidence per member: how well the cloud backs each member of a lattice, and measured vs inferred.

The cloud itself is the yardstick: a member is *supported* when points lie within the
tolerance ``tol`` of it along at least :data:`MEASURED_SHARE` (70 %) of its length; the *body coverage*
is the share of the points in the lower half of the tower that lie within ``tol`` of some member.

The tolerance (:func:`evidence_tolerance`)
------------------------------------------
``tol = spacing + 3 x noise + width / 2``:

* a member's points lie up to half its width from its axis (``width / 2``; when the width cannot be
  measured, as on every sparse cloud, :data:`DEFAULT_WIDTH` = 0.2 m, the legs and braces of lattice
  pylons being 0.1-0.2 m angles), blurred by the range noise (``3 x noise`` holds 99.7 % of a Gaussian
  spread; unmeasured: :data:`DEFAULT_NOISE`, airborne laser scanning's 4 cm);
* along the member, a test position lies at most about one point spacing from the nearest of the
  member's points (``spacing``; the points of a member narrower than the spacing are up to two
  spacings apart along it).

It gives 0.29-0.40 m for UAV-LiDAR pylons (spacing 0.13-0.21 m, noise 2-3 cm), 0.44-0.46 m for sparse
airborne ones (spacing 0.22-0.24 m, noise 4 cm or unmeasured) and 0.08-0.13 m for dense drone clouds
(spacing 0.3-1 cm, noise 1.5-2 cm, members 5-15 cm wide).  :func:`tolerance_from_measurements` takes
the automatic choice's measurements (:attr:`towerskel.core.autoparams.AutoParams.measurements`); the
measured member width is used only on a dense cloud (on a sparse one the neighbourhoods' spread is the
spacing's, not a member's).

Per member (:func:`member_evidence`)
------------------------------------
* ``support``: the share of the member's tested length with a point within ``tol`` -- test positions
  every ``step`` (default ``tol / 2``) along its axis (its followed path); a member that is not a leg
  has its ends trimmed by ``tol`` where it meets another member (the points there are the joint's and
  the leg's);
* ``support_points``: the points whose *nearest* member this is, within ``tol`` of its axis and along
  its tested stretch -- each point counts for one member only, so a member drawn beside another one's
  points gets none of them;
* ``residual``: the RMS distance of those points to the axis (m; NaN without any);
* ``longest_gap``: the longest run of test positions without a point within ``tol`` (m).

Measured vs inferred
--------------------
Every member carries an ``origin``: ``measured``, or why it is *inferred* (:data:`INFERRED_ORIGINS`):
``symmetry`` (placed as the mirror image of what the points show), ``template`` (from a tower type's
pattern), ``bridge`` (joining parts across what the cloud does not show), ``extrapolated`` (continued
beyond its points), ``unsupported`` (fitted, but the points back under :data:`MEASURED_SHARE` of it) and
``hand`` (added by a modeller).  Code that builds a member without looking at its points says why in
the lattice's ``edge_attrs["origin"]``; :func:`attach_evidence` then decides from the support: a member
the points back (``support >= measured_share``) is ``measured`` -- the cloud shows it, however it was
placed -- and one they do not is inferred, for the builder's reason when it gave one, else
``unsupported``.  ``hand`` is the modeller's word and stays whatever the support.

Points: an (N, 3) array in the lattice's local frame, or a :class:`~towerskel.core.cloud.PointCloud`
(moved to the lattice's offset).  Millions of points are measured on an even subset
(:func:`evidence_subset_size`: dense enough that its spacing stays under a third of ``tol``, at least
100,000 points, at most ``max_points``); the counts are of the points examined, and the summary says
how many those were.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

#: a member is supported (measured) when points lie within the tolerance of it along this share of its length
MEASURED_SHARE = 0.7
#: the origin of a member the points back
MEASURED = "measured"
#: why a member is inferred (its origin when it is not measured)
INFERRED_ORIGINS = ("symmetry", "template", "bridge", "extrapolated", "unsupported", "hand")
ORIGINS = (MEASURED,) + INFERRED_ORIGINS
#: the evidence's per-edge attributes (:attr:`towerskel.core.lattice.Lattice.edge_attrs`) and their types
EVIDENCE_KEYS = {"support": np.float64, "support_points": np.int64, "residual": np.float64,
                 "longest_gap": np.float64, "origin": object}
#: the numeric evidence keys (what a format stores as numbers)
EVIDENCE_NUMBERS = ("support", "support_points", "residual", "longest_gap")

#: the noise assumed where it cannot be measured (m): airborne laser scanning's range noise
DEFAULT_NOISE = 0.04
#: the member width assumed where it cannot be measured (m): lattice pylons' 0.1-0.2 m angles
DEFAULT_WIDTH = 0.2
#: a member that is no leg is tested from this many tolerances from a joint it shares with another member
TRIM = 1.0
#: the most points the evidence is measured on (an even subset of a larger cloud)
MAX_POINTS = 1_000_000
#: the fewest points of a larger cloud the evidence is measured on
MIN_POINTS = 100_000


def _finite_positive(v) -> bool:
    return v is not None and np.isfinite(v) and v > 0


def evidence_tolerance(spacing: float, noise: float | None, width: float | None = None) -> float:
    """The distance (m) within which a point backs a member: ``spacing + 3 x noise + width / 2`` (module
    doc), with :data:`DEFAULT_NOISE` / :data:`DEFAULT_WIDTH` for a noise or width that is None or NaN."""
    if not _finite_positive(spacing):
        from .errors import ParameterError

        raise ParameterError(f"the evidence tolerance needs a positive point spacing, got {spacing!r}")
    n = float(noise) if _finite_positive(noise) else DEFAULT_NOISE
    w = float(width) if _finite_positive(width) else DEFAULT_WIDTH
    return float(spacing) + 3.0 * n + 0.5 * w


def tolerance_from_measurements(meas: dict) -> tuple[float, str]:
    """:func:`evidence_tolerance` from the automatic choice's measurements (``spacing``, ``noise``,
    ``thickness``, ``regime``): (tolerance, how it was made, in words)."""
    s, n, w = meas.get("spacing"), meas.get("noise"), meas.get("thickness")
    dense = meas.get("regime") == "dense"
    width = w if dense and _finite_positive(w) else None
    tol = evidence_tolerance(s, n, width)
    parts = [f"spacing {s:.3f} m",
             f"3 x noise {n:.3f} m" if _finite_positive(n) else f"3 x noise {DEFAULT_NOISE:g} m (not measurable)",
             f"width {width:.3f} m / 2" if width is not None else
             f"width {DEFAULT_WIDTH:g} m / 2 ({'sparse cloud' if not dense else 'not measurable'})"]
    return tol, f"{tol:.3f} m = " + " + ".join(parts)


def measure_tolerance(cloud) -> tuple[float, str, dict]:
    """The tolerance measured on a cloud (when the run's parameters were given, so the automatic choice
    measured nothing): its spacing, noise and member width as :mod:`towerskel.core.autoparams` measures
    them; the width counts when the cloud is dense by the same rule.  (tolerance, how, measurements)."""
    from .autoparams import SPARSE_SPACING, SPARSE_SPACING_M, measure_members, measure_spacing

    trees = {}  # the subset's KD-tree built once for both (as the automatic choice does)
    spacing = measure_spacing(cloud, trees=trees)
    th = measure_members(cloud, trees=trees)
    T, noise = th["thickness"], th["noise"]
    reliable = th["line_like"] >= 10 and np.isfinite(T)
    dense = spacing <= SPARSE_SPACING_M and not (reliable and spacing > SPARSE_SPACING * T)
    meas = {"spacing": spacing, "noise": noise if np.isfinite(noise) else None,
            "thickness": T if reliable else None, "regime": "dense" if dense else "sparse"}
    tol, how = tolerance_from_measurements(meas)
    return tol, how, meas


# --------------------------------------------------------------------------- points
def evidence_subset_size(n_total: int, spacing: float | None, tol: float, max_points: int = MAX_POINTS) -> int:
    """How many points of a cloud of ``n_total`` to measure the evidence on: enough that an even subset's
    spacing (``spacing x sqrt(n_total / n)``) stays under ``tol / 3``, at least :data:`MIN_POINTS`, at
    most ``max_points`` (and never more than the cloud has)."""
    if not _finite_positive(spacing):
        return int(min(n_total, max_points))
    need = n_total * (3.0 * float(spacing) / tol) ** 2
    return int(min(n_total, max(min(max_points, MIN_POINTS), min(max_points, np.ceil(need)))))


def evidence_points(lattice, xyz, tol: float | None = None, spacing: float | None = None,
                    max_points: int = MAX_POINTS) -> tuple[np.ndarray, int, int]:
    """(the points to measure on, in the lattice's local frame; how many the cloud has; the subset's step)."""
    return _points_at(lattice.offset, xyz, tol, spacing, max_points)


def _points_at(offset, xyz, tol, spacing, max_points):
    """:func:`evidence_points` for a lattice at ``offset``."""
    from .cloud import PointCloud, even_step

    if isinstance(xyz, PointCloud):
        n_total = xyz.n_total
        n = evidence_subset_size(n_total, spacing, tol, max_points) if tol else min(n_total, max_points)
        try:
            pts = xyz.even_subset(n)
        except ValueError:  # a streamed sample holds only the subsets asked for when it was read
            pts = xyz.xyz[:: even_step(len(xyz.xyz), n)]
        if not np.array_equal(xyz.offset, offset):
            pts = pts + (xyz.offset - offset)
        step = max(1, int(round(n_total / max(len(pts), 1))))
        return np.asarray(pts, dtype=np.float64), n_total, step
    pts = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    n_total = len(pts)
    n = evidence_subset_size(n_total, spacing, tol, max_points) if tol else min(n_total, max_points)
    step = even_step(n_total, n)
    return (pts if step == 1 else pts[::step]), n_total, step


# --------------------------------------------------------------------------- samples along the members
def _segments(lattice):
    """Every path segment: (start (S,3), end (S,3), edge (S,), arc length at its start (S,), length (S,)),
    and each edge's whole length (K,)."""
    paths = [p if len(p) >= 2 else lattice.nodes[[a, b]] for p, (a, b) in zip(lattice.edge_paths, lattice.edges)]
    counts = np.array([max(len(p) - 1, 0) for p in paths], dtype=np.int64)
    if counts.sum() == 0:
        z3 = np.zeros((0, 3))
        return z3, z3, np.zeros(0, np.int64), np.zeros(0), np.zeros(0), np.zeros(lattice.n_edges)
    a = np.concatenate([p[:-1] for p in paths if len(p) > 1])
    b = np.concatenate([p[1:] for p in paths if len(p) > 1])
    edge = np.repeat(np.arange(len(paths)), counts)
    seg_len = np.linalg.norm(b - a, axis=1)
    total = np.bincount(edge, weights=seg_len, minlength=len(paths))
    cum = np.cumsum(seg_len)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])  # each edge's first segment
    base = np.repeat(cum[first] - seg_len[first], counts)  # cumulative length before each edge's first segment
    arc0 = cum - seg_len - base
    return a, b, edge, arc0, seg_len, total


def _sample(lattice, segs, edge_ids, u):
    """Positions at arc length ``u`` along edges ``edge_ids`` (vectorized): (xyz (n,3), segment index (n,))."""
    a, b, edge, arc0, seg_len, total = segs
    if not len(u):
        return np.zeros((0, 3)), np.zeros(0, np.int64)
    # a global key per segment start: edge-major, then arc length; edges further apart than any length
    span = float(total.max()) + 1.0
    keys = edge * span + arc0
    s = np.searchsorted(keys, edge_ids * span + u, side="right") - 1
    s = np.clip(s, 0, len(keys) - 1)
    t = np.where(seg_len[s] > 0, (u - arc0[s]) / np.where(seg_len[s] > 0, seg_len[s], 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    return a[s] + (b[s] - a[s]) * t[:, None], s


def _trims(lattice, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """The length trimmed at each edge's start and end: ``tol`` where a member that is no leg meets another."""
    deg = lattice.degree()
    brace = np.array([c != "leg" for c in lattice.edge_class], dtype=bool)
    cut = TRIM * tol
    ta = np.where(brace & (deg[lattice.edges[:, 0]] >= 2), cut, 0.0) if lattice.n_edges else np.zeros(0)
    tb = np.where(brace & (deg[lattice.edges[:, 1]] >= 2), cut, 0.0) if lattice.n_edges else np.zeros(0)
    return ta, tb


def _tested(lattice, segs, tol):
    """Each edge's tested stretch along its path: (start, end) arc lengths; a member shorter than its trims
    is tested at its middle."""
    total = segs[5]
    ta, tb = _trims(lattice, tol)
    lo, hi = ta, total - tb
    short = hi <= lo
    mid = 0.5 * total
    return np.where(short, mid, lo), np.where(short, mid, hi)


@dataclass
class MemberEvidence:
    """Per-edge evidence arrays (length K) and what they were measured with."""

    support: np.ndarray  # share of the tested length with a point within tol
    support_points: np.ndarray  # points nearest this member, within tol of its tested stretch
    residual: np.ndarray  # RMS distance of those points to the axis (m), NaN without any
    longest_gap: np.ndarray  # longest tested stretch without a point within tol (m)
    tested_length: np.ndarray  # length of the tested stretch (m; 0 for a member tested at its middle)
    length: np.ndarray  # length along the path (m)
    tol: float
    step: float

    def as_attrs(self) -> dict:
        return {"support": self.support, "support_points": self.support_points, "residual": self.residual,
                "longest_gap": self.longest_gap}


@dataclass
class _Assignment:
    """Each point's nearest member within tol (-1: none), its distance to the axis and arc length along it."""

    edge: np.ndarray
    dist: np.ndarray
    arc: np.ndarray


def _assign(lattice, pts: np.ndarray, tol: float, segs=None, order=None) -> _Assignment:
    """Each point's nearest member axis within ``tol``: a tree of samples every ``tol / 4`` along all paths,
    then the exact distance to the segment of the nearest sample."""
    n = len(pts)
    out = _Assignment(np.full(n, -1, np.int64), np.full(n, np.inf), np.zeros(n))
    if lattice.n_edges == 0 or n == 0:
        return out
    segs = segs or _segments(lattice)
    a, b, edge, arc0, seg_len, total = segs
    if not len(a):
        return out
    from .spatial import cKDTree

    fine = tol / 4.0
    per = np.maximum(1, np.ceil(seg_len / fine)).astype(np.int64) + 1  # both ends of every segment
    sid = np.repeat(np.arange(len(a)), per)
    j = np.arange(len(sid)) - np.repeat(np.cumsum(per) - per, per)
    frac = j / np.repeat(per - 1, per)
    samples = a[sid] + (b[sid] - a[sid]) * frac[:, None]
    from .kdtree import spatial_order

    if order is None:  # (given: made ahead, EvidencePoints)
        order = spatial_order(pts, tol + fine)  # neighbouring queries one after another: a third less time
    d, i = np.empty(n), np.empty(n, dtype=np.intp)
    from .cpus import query_workers

    d[order], i[order] = cKDTree(samples).query(pts[order], k=1, distance_upper_bound=tol + fine,
                                                workers=query_workers())
    hit = np.isfinite(d)
    s = sid[i[hit]]
    p = pts[hit]
    # the exact distance to the nearest sample's segment, column by column (numpy's sums over the rows of
    # an (N, 3) array are slow; x0 + x1 + x2 is what they add, in that order: the same bits)
    a_s = a[s]
    ab = [b[s, k] - a_s[:, k] for k in range(3)]
    pa = [p[:, k] - a_s[:, k] for k in range(3)]
    ll = np.maximum(ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2], 1e-300)
    t = np.clip((pa[0] * ab[0] + pa[1] * ab[1] + pa[2] * ab[2]) / ll, 0.0, 1.0)
    off = [p[:, k] - (a_s[:, k] + ab[k] * t) for k in range(3)]
    dist = np.sqrt(off[0] * off[0] + off[1] * off[1] + off[2] * off[2])
    near = dist <= tol
    idx = np.flatnonzero(hit)[near]
    out.edge[idx] = edge[s[near]]
    out.dist[idx] = dist[near]
    out.arc[idx] = arc0[s[near]] + t[near] * seg_len[s[near]]
    return out


def _member_evidence(lattice, pts, tol, step, segs, asg, tree=None) -> MemberEvidence:
    K = lattice.n_edges
    total = segs[5]
    lo, hi = _tested(lattice, segs, tol)
    eff = hi - lo
    n_s = np.where(eff > 0, np.maximum(1, np.ceil(eff / step)), 1).astype(np.int64)
    e_id = np.repeat(np.arange(K), n_s)
    j = np.arange(len(e_id)) - np.repeat(np.cumsum(n_s) - n_s, n_s)
    u = lo[e_id] + (j + 0.5) * (eff / n_s)[e_id]
    pos, _ = _sample(lattice, segs, e_id, u)
    if len(pts) and len(pos):
        from .kdtree import kd_tree

        # only whether a point is within tol is asked: the tree's shape does not matter, so the one that
        # is quickest to build (towerskel.core.kdtree)
        from .cpus import query_workers

        tree = kd_tree(pts) if tree is None else tree  # (given: made ahead, EvidencePoints)
        d, _ = tree.query(pos, k=1, distance_upper_bound=tol, workers=query_workers())
        ok = np.isfinite(d)
    else:
        ok = np.zeros(len(pos), dtype=bool)
    support = np.bincount(e_id, weights=ok, minlength=K) / np.maximum(n_s, 1)
    # the longest run of unsupported test positions per edge
    gap = np.zeros(K)
    if len(ok):
        new_run = np.ones(len(ok), dtype=bool)
        new_run[1:] = (ok[1:] != ok[:-1]) | (e_id[1:] != e_id[:-1])
        run = np.cumsum(new_run) - 1
        run_len = np.bincount(run)
        first = np.flatnonzero(new_run)
        bad = ~ok[first]
        pitch = np.where(eff > 0, eff / n_s, total)
        np.maximum.at(gap, e_id[first][bad], run_len[bad] * pitch[e_id[first][bad]])
    # the points each member explains: nearest to it, along its tested stretch (all of a short one's)
    m = asg.edge >= 0
    e, arc, dist = asg.edge[m], asg.arc[m], asg.dist[m]
    inside = (eff[e] <= 0) | ((arc >= lo[e] - 1e-9) & (arc <= hi[e] + 1e-9))
    e, dist = e[inside], dist[inside]
    cnt = np.bincount(e, minlength=K).astype(np.int64)
    ss = np.bincount(e, weights=dist * dist, minlength=K)
    with np.errstate(invalid="ignore", divide="ignore"):
        residual = np.where(cnt > 0, np.sqrt(ss / np.maximum(cnt, 1)), np.nan)
    return MemberEvidence(support=support, support_points=cnt, residual=residual, longest_gap=gap,
                          tested_length=np.maximum(eff, 0.0), length=total, tol=float(tol), step=float(step))


def member_evidence(lattice, xyz, tol: float, step: float | None = None, max_points: int = MAX_POINTS,
                    spacing: float | None = None) -> MemberEvidence:
    """The evidence of every member of ``lattice`` in the points ``xyz`` (module doc); ``step``: the
    spacing of the test positions along each member (default ``tol / 2``)."""
    tol = float(tol)
    step = float(step) if step else tol / 2.0
    pts, _, _ = evidence_points(lattice, xyz, tol, spacing, max_points)
    segs = _segments(lattice)
    return _member_evidence(lattice, pts, tol, step, segs, _assign(lattice, pts, tol, segs))


def _z_range(pts: np.ndarray) -> tuple[float, float]:
    """The height span of the points: 0.1 % and 99.9 % quantiles of z (a few outliers do not stretch it)."""
    if not len(pts):
        return 0.0, 0.0
    lo, hi = np.quantile(pts[:, 2], [0.001, 0.999])
    return float(lo), float(hi)


def _coverage(pts, asg: _Assignment, z_range, n_total: int, step: int) -> dict:
    z0, z1 = z_range if z_range is not None else _z_range(pts)
    covered = asg.edge >= 0
    n = len(pts)
    body = (pts[:, 2] >= z0) & (pts[:, 2] <= z0 + 0.5 * (z1 - z0)) if n else np.zeros(0, dtype=bool)
    nb = int(body.sum())
    return {"points": n, "points_total": int(n_total), "points_step": int(step),
            "coverage": round(float(covered.mean()), 4) if n else None,
            "body_points": nb, "body_coverage": round(float(covered[body].mean()), 4) if nb else None,
            "unexplained_points": int(n - covered.sum()), "z_range": [round(float(z0), 3), round(float(z1), 3)]}


def cloud_coverage(lattice, xyz, tol: float, z_range=None, max_points: int = MAX_POINTS,
                   spacing: float | None = None) -> dict:
    """The share of the points within ``tol`` of some member (``coverage``), the same in the lower half of
    the height span (``body_coverage``; ``z_range`` (z0, z1) in the lattice's local frame, default the
    points' 0.1-99.9 % span of z), and the points no member explains (``unexplained_points``) -- counts of
    the points examined (``points`` of ``points_total``, every ``points_step``-th)."""
    pts, n_total, sstep = evidence_points(lattice, xyz, tol, spacing, max_points)
    return _coverage(pts, _assign(lattice, pts, float(tol)), z_range, n_total, sstep)


# --------------------------------------------------------------------------- measured vs inferred
def origins(lattice) -> np.ndarray:
    """Each edge's origin (an object array of str): ``edge_attrs["origin"]``, ``measured`` where none is said."""
    o = lattice.edge_attrs.get("origin")
    if o is None:
        o = np.empty(lattice.n_edges, dtype=object)
        o[:] = MEASURED
        return o
    from .lattice import as_edge_column

    o = as_edge_column(o).copy()
    o[[not v for v in o.tolist()]] = MEASURED
    return o


def decide_origins(given: np.ndarray, support: np.ndarray, measured_share: float = MEASURED_SHARE) -> np.ndarray:
    """The origins from the builders' reasons ``given`` and the ``support`` (module doc): ``hand`` stays;
    a supported member is ``measured``; an unsupported one keeps a specific reason, else ``unsupported``."""
    out = np.empty(len(given), dtype=object)
    for k, (o, s) in enumerate(zip(given.tolist(), np.asarray(support).tolist())):
        if o == "hand":
            out[k] = o
        elif s >= measured_share:
            out[k] = MEASURED
        else:
            out[k] = o if o in INFERRED_ORIGINS else "unsupported"
    return out


def inferred_mask(lattice) -> np.ndarray:
    """True for the members whose origin is not ``measured``."""
    return np.array([v != MEASURED for v in origins(lattice).tolist()], dtype=bool)


def measured_only(lattice):
    """The lattice of the measured members only (:meth:`Lattice.select_edges`); its meta says how many
    inferred members were left out."""
    inf = inferred_mask(lattice)
    out = lattice.select_edges(~inf)
    out.meta["measured_only"] = {"inferred_members_left_out": int(inf.sum()),
                                 "inferred_length_left_out_m": round(float(lattice.path_lengths()[inf].sum()), 3)
                                 if lattice.n_edges else 0.0}
    return out


def _by_class(lattice, mask, lengths) -> dict:
    out: dict = {}
    for c, m, L in zip(lattice.edge_class, mask.tolist(), lengths.tolist()):
        if m:
            d = out.setdefault(c or "unclassified", {"count": 0, "length_m": 0.0})
            d["count"] += 1
            d["length_m"] += L
    for d in out.values():
        d["length_m"] = round(d["length_m"], 3)
    return out


def evidence_summary(lattice, ev: MemberEvidence, cov: dict, origin: np.ndarray, measured_share: float) -> dict:
    """The summary :func:`attach_evidence` writes into ``meta["evidence"]``."""
    L = ev.length
    inf = np.array([o != MEASURED for o in origin.tolist()], dtype=bool)
    total = float(L.sum())
    supported = ev.support >= measured_share
    meas_len = float(L[~inf].sum())
    counts: dict = {}
    for o in origin.tolist():
        counts[o] = counts.get(o, 0) + 1
    return {
        "tolerance_m": round(ev.tol, 4), "step_m": round(ev.step, 4), "measured_share": measured_share,
        "members": int(lattice.n_edges),
        "median_support": round(float(np.median(ev.support)), 4) if lattice.n_edges else None,
        "worst_support": round(float(ev.support.min()), 4) if lattice.n_edges else None,
        # the share of the lattice's length with points within tol, and of it in members found supported
        "length_supported_share": round(float((ev.support * L).sum() / total), 4) if total else None,
        "supported_members_length_share": round(float(L[supported].sum() / total), 4) if total else None,
        # the measured members' length far from any point (a target: at most 3 % of the measured length)
        "measured_length_unsupported_share": round(float(((1 - ev.support) * L)[~inf].sum() / meas_len), 4)
        if meas_len else None,
        "longest_gap_m": round(float(ev.longest_gap.max()), 3) if lattice.n_edges else None,
        "coverage": cov["coverage"], "body_coverage": cov["body_coverage"],
        "unexplained_points": cov["unexplained_points"], "points": cov["points"],
        "points_total": cov["points_total"], "points_step": cov["points_step"], "z_range": cov["z_range"],
        "measured": {"count": int((~inf).sum()), "length_m": round(meas_len, 3),
                     "by_class": _by_class(lattice, ~inf, L)},
        "inferred": {"count": int(inf.sum()), "length_m": round(float(L[inf].sum()), 3),
                     "by_class": _by_class(lattice, inf, L)},
        "origins": counts,
    }


class EvidencePoints:
    """What :func:`attach_evidence` makes of a cloud before it looks at the lattice: the points it measures on
    (:func:`evidence_points`), their KD-tree and their spatial order -- they depend on the cloud, the
    tolerance, the spacing and the lattice's offset only, so a run makes them beside its clean stage
    (:meth:`beside`): the same points, tree and order, so the same evidence."""

    def __init__(self, xyz, tol: float, spacing: float | None, offset, max_points: int = MAX_POINTS):
        from .kdtree import kd_tree, spatial_order

        tol = float(tol)
        self.xyz = xyz
        self.key = self.key_of(tol, spacing, max_points, offset)
        self.pts, self.n_total, self.sstep = _points_at(np.asarray(offset, dtype=np.float64), xyz, tol, spacing,
                                                        max_points)
        self.tree = kd_tree(self.pts) if len(self.pts) else None
        self.order = spatial_order(self.pts, tol + tol / 4.0)  # _assign's order of its queries

    @staticmethod
    def key_of(tol: float, spacing, max_points: int, offset) -> tuple:
        return (float(tol), None if spacing is None else float(spacing), int(max_points),
                tuple(np.asarray(offset, dtype=np.float64).reshape(3).tolist()))

    @staticmethod
    def beside(xyz, tol: float, spacing: float | None, offset, max_points: int = MAX_POINTS):
        """:class:`EvidencePoints` made in a thread (:class:`~towerskel.core.background.Background`: the
        KD-tree's build and the sort release the GIL), or None when no second core is free
        (:func:`towerskel.core.voxels.second_core_free`: the evidence then makes them itself, the same)."""
        from .background import Background
        from .voxels import second_core_free

        if not second_core_free() or not _finite_positive(tol):
            return None
        return Background(EvidencePoints, xyz, tol, spacing, offset, max_points, name="towerskel-evidence-points")


def attach_evidence(lattice, xyz, tol: float, measured_share: float = MEASURED_SHARE, step: float | None = None,
                    z_range=None, max_points: int = MAX_POINTS, spacing: float | None = None, how: str = "",
                    ahead=None):
    """Measure the evidence of ``lattice``'s members in ``xyz`` and write it on the lattice (in place, and
    returned): ``edge_attrs`` ``support``, ``support_points``, ``residual``, ``longest_gap``, ``origin``
    (:func:`decide_origins`) and the summary :func:`evidence_summary` in ``meta["evidence"]``, with the missed
    candidates and unbacked members (``missed``, ``unbacked``: :func:`towerskel.core.evidence_review.review`)
    (``how``: how the tolerance was chosen, in words).  ``ahead``: the points' :class:`EvidencePoints` made before the lattice
    existed (or the :class:`~towerskel.core.background.Background` making them), used when made for this
    cloud's points, tolerance, spacing and the lattice's offset."""
    t0 = time.perf_counter()
    tol = float(tol)
    step = float(step) if step else tol / 2.0
    if ahead is not None and not isinstance(ahead, EvidencePoints):
        ahead = ahead.result()  # its error, if it failed, is raised here
    if ahead is not None and ahead.xyz is xyz and ahead.key == EvidencePoints.key_of(tol, spacing, max_points,
                                                                                      lattice.offset):
        pts, n_total, sstep, tree, order = ahead.pts, ahead.n_total, ahead.sstep, ahead.tree, ahead.order
    else:
        pts, n_total, sstep = evidence_points(lattice, xyz, tol, spacing, max_points)
        tree = order = None
    segs = _segments(lattice)
    asg = _assign(lattice, pts, tol, segs, order=order)
    ev = _member_evidence(lattice, pts, tol, step, segs, asg, tree=tree)
    cov = _coverage(pts, asg, z_range, n_total, sstep)
    origin = decide_origins(origins(lattice), ev.support, measured_share)
    cols = {**ev.as_attrs(), "origin": origin}  # the evidence first, in EVIDENCE_KEYS order, then the rest
    lattice.edge_attrs = {**cols, **{n: v for n, v in lattice.edge_attrs.items() if n not in cols}}
    summary = evidence_summary(lattice, ev, cov, origin, measured_share)
    if how:
        summary["tolerance_how"] = how
    from .evidence_review import review

    summary.update(review(lattice, pts, asg.edge >= 0, ev, origin))  # missed candidates, unbacked members
    summary["seconds"] = round(time.perf_counter() - t0, 4)
    lattice.meta["evidence"] = summary
    return lattice
