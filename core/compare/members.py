"""Members of two surveys: one model of the tower's members with stable ids, and what changed.

The model
---------
The earlier survey's leg, diagonal, horizontal and plan members are the
model's members, with their ids: the ids an earlier comparison wrote into
its lattice (``edge_attrs["member_id"]``; members found in several pieces
share one id and are one chord here), else new ones (:func:`assign_ids`:
``L``, ``D``, ``H``, ``P`` for the class, numbered by height, then azimuth
around the tower).  Each member of the later lattice (aligned) goes to the
model member it lies along (:func:`match_members`: direction within
:data:`MATCH_ANGLE_DEG`, both ends within the match distance of the model
member's line, and overlapping it along most of its length; the nearest
wins): several later pieces of one member share its id.  A later member
that lies along none is a new model member, with a new id.

What changed (:func:`decide`)
-----------------------------
Both clouds are measured against every model member
(:mod:`.evidence`).  A member is *present* in a survey when its points back
:data:`towerskel.core.evidence.MEASURED_SHARE` of its middle, *absent* when
they back under :data:`ABSENT_SHARE` of it:

* **missing**: present in the earlier cloud, absent in the later one (the
  points decide: a later lattice that draws a member there, bridging across
  what its cloud does not show, is noted);
* **added**: a later member present in the later cloud and absent in the
  earlier one;
* a missing member and an added one of the same class, nearly parallel and
  near each other are one member **displaced** beyond the points' reach;
* **bent**: the change of the bow (later minus earlier, as a vector across
  the member) beyond its level of detection ``k f sigma`` and at least the
  straightness tolerance ``L / min_bow_ratio``; the change and ``sigma`` are
  fitted on the two surveys' slice-by-slice differences over the whole chord
  (:func:`.evidence.change_fit`: what both surveys' points of the member hold
  alike cancels, so a dense leg and a sparse diagonal each get the error of
  what differs between the two surveys), else -- too few slices both show --
  the difference of the two surveys' bows;
* **displaced**: the change of the member's line (the straight line
  between its centreline's ends: a bow does not move it) at either end of
  its measured stretch beyond ``k f sigma``, ``sigma`` holding both fits'
  errors and the alignment's error there.

``k = sqrt(2 ln(n / alpha))``: the level at which ``n`` members, each
tested with a 2-D Gaussian error, give a false change with probability
``alpha`` (:data:`FAMILY_ALPHA`) in all (a Rayleigh tail ``exp(-k^2 / 2)``
per member).  ``f >= 1`` scales the errors so that the members' changes
scatter as their errors say: the robust spread (1.4826 x the median
absolute value) of all members' changes in units of their errors -- what
the fits' errors leave out (a different blur, different blobs) shows there,
and most members of a tower do not change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..lattice import Lattice
from .evidence import Chords, Evidence, backed_coverage, change_fit, member_spacing, middle_points

STRUCTURAL = ("leg", "diagonal", "horizontal", "plan")
ID_PREFIX = {"leg": "L", "diagonal": "D", "horizontal": "H", "plan": "P"}
#: a later member lies along a model member within this angle (degrees) ...
MATCH_ANGLE_DEG = 15.0
#: ... overlapping it along this share of the shorter of the two
MATCH_OVERLAP = 0.5
#: a member is absent from a survey whose points back under this share of its middle
ABSENT_SHARE = 0.25
#: the false-change probability of a whole comparison (all members together), for the detection level
FAMILY_ALPHA = 0.01
#: a missing and an added member are one displaced member within this angle (degrees) and this share of
#: their length between their mid-points
DISPLACED_ANGLE_DEG = 20.0
DISPLACED_SHARE = 0.5
#: change kinds of members, in report order
MEMBER_CHANGES = ("missing", "added", "displaced", "bent")


def present_share() -> float:
    from ..evidence import MEASURED_SHARE

    return float(MEASURED_SHARE)


def fewer_points(n_from: np.ndarray, n_to: np.ndarray, ratio: float, n_tests: int,
                 alpha: float = FAMILY_ALPHA) -> np.ndarray:
    """(K,) True where a member's middle holds significantly fewer points in one survey (``n_to``) than in the
    other (``n_from``), for scans of ``ratio`` (to / from) as many points near the members: the conditional test of
    two Poisson counts (given their sum ``n``, ``n_to`` is binomial with ``p = ratio / (1 + ratio)``), at the
    family level ``alpha / n_tests`` (``n_tests`` members tested together).  A sparse scan's member of a few
    points cannot be found gone: its points are as few in the other survey by chance."""
    n_from = np.nan_to_num(np.asarray(n_from, dtype=np.float64))
    n_to = np.nan_to_num(np.asarray(n_to, dtype=np.float64))
    if not np.isfinite(ratio) or ratio <= 0:
        ratio = 1.0
    n = np.round(n_from + n_to)
    return binomial_cdf(np.round(n_to), n, ratio / (1.0 + ratio)) < alpha / max(int(n_tests), 1)


def binomial_cdf(k: np.ndarray, n: np.ndarray, p: float) -> np.ndarray:
    """``scipy.stats.binom.cdf(k, n, p)`` for whole counts ``0 <= k`` and ``n``, ``0 < p < 1``: the same
    function of scipy.special (its ``_binom_cdf``, what ``binom`` calls below ``n``; 1 from ``n`` on), without
    importing scipy.stats (about 0.35 s of CPU, its distributions' docstrings parsed)."""
    import scipy.special._ufuncs as ufuncs

    k = np.asarray(k, dtype=np.float64)
    n = np.broadcast_to(np.asarray(n, dtype=np.float64), k.shape)
    out = np.ones(k.shape)
    below = k < n
    out[below] = np.clip(ufuncs._binom_cdf(np.floor(k[below]), n[below], p), 0.0, 1.0)
    return out


def detection_k(n: int, alpha: float = FAMILY_ALPHA) -> float:
    """The detection level in standard errors for ``n`` members tested together (module doc)."""
    return float(math.sqrt(2.0 * math.log(max(n, 1) / alpha)))


def structural_edges(lattice: Lattice) -> np.ndarray:
    cls = np.asarray(lattice.edge_class, dtype=object)
    return np.flatnonzero(np.isin(cls, STRUCTURAL)) if lattice.n_edges else np.zeros(0, dtype=np.int64)


def _axis_centre(nodes: np.ndarray) -> np.ndarray:
    return nodes.mean(axis=0) if len(nodes) else np.zeros(3)


def assign_ids(lattice: Lattice, edges: np.ndarray, start: dict | None = None) -> list[str]:
    """New ids for ``edges`` of ``lattice``: class letter and a 4-digit number, by mid-point height (lowest
    first) then azimuth about the structure's centre (clockwise from +y); ``start``: the last number used
    per letter."""
    start = dict(start or {})
    if len(edges) == 0:
        return []
    mid = 0.5 * (lattice.nodes[lattice.edges[edges, 0]] + lattice.nodes[lattice.edges[edges, 1]])
    c = _axis_centre(lattice.nodes[np.unique(lattice.edges[structural_edges(lattice)].ravel())]
                     if lattice.n_edges else lattice.nodes)
    az = np.degrees(np.arctan2(mid[:, 0] - c[0], mid[:, 1] - c[1])) % 360.0
    cls = [lattice.edge_class[k] for k in edges]
    order = sorted(range(len(edges)), key=lambda i: (STRUCTURAL.index(cls[i]) if cls[i] in STRUCTURAL else 9,
                                                      round(float(mid[i, 2]), 2), round(float(az[i]), 1)))
    out = [""] * len(edges)
    for i in order:
        p = ID_PREFIX.get(cls[i], "M")
        start[p] = start.get(p, 0) + 1
        out[i] = f"{p}{start[p]:04d}"
    return out


def last_numbers(ids) -> dict:
    out: dict = {}
    for s in ids:
        if s and s[0].isalpha() and s[1:].isdigit():
            out[s[0]] = max(out.get(s[0], 0), int(s[1:]))
    return out


def _merge_chord(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The chord through end points of pieces of one member: their principal line, from the lowest to the
    highest projection."""
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c, full_matrices=False)
    u = vt[0]
    t = (points - c) @ u
    return c + t.min() * u, c + t.max() * u


@dataclass
class Model:
    """The members measured in both surveys (earlier frame)."""

    chords: Chords
    cls: list
    ids: list
    a_edges: list  # per member: the earlier lattice's edges (empty for a member only the later one has)
    b_edges: list = field(default_factory=list)  # per member: the later lattice's edges lying along it
    from_later: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    def __len__(self) -> int:
        return len(self.cls)


def earlier_model(lattice: Lattice, ids: list | None) -> Model:
    """The model from the earlier lattice: one member per structural edge, or per id when it has ids."""
    st = structural_edges(lattice)
    if ids is None:
        new = assign_ids(lattice, st)
        groups = [[int(k)] for k in st]
        gid = new
    else:
        by: dict = {}
        order: list = []
        missing = [int(k) for k in st if not ids[k]]
        for k in st:
            if ids[k]:
                if ids[k] not in by:
                    by[ids[k]] = []
                    order.append(ids[k])
                by[ids[k]].append(int(k))
        extra = assign_ids(lattice, np.array(missing, dtype=np.int64), last_numbers(order))
        groups = [by[i] for i in order] + [[k] for k in missing]
        gid = order + extra
    a, b, cls = [], [], []
    for g in groups:
        if len(g) == 1:
            p, q = lattice.nodes[lattice.edges[g[0]]]
        else:
            p, q = _merge_chord(lattice.nodes[lattice.edges[g].ravel()])
        a.append(p)
        b.append(q)
        cls.append(lattice.edge_class[g[0]])
    return Model(Chords(np.array(a).reshape(-1, 3), np.array(b).reshape(-1, 3)), cls, list(gid), groups,
                 [[] for _ in groups], np.zeros(len(groups), dtype=bool))


def match_members(model: Model, lat_b: Lattice, nodes_b: np.ndarray, gate: float) -> np.ndarray:
    """For each structural edge of the later lattice (nodes ``nodes_b`` in the earlier frame): the model
    member it lies along, or -1 (see the module doc). Fills ``model.b_edges``."""
    st = structural_edges(lat_b)
    out = np.full(lat_b.n_edges, -1, dtype=np.int64)
    ch = model.chords
    if len(st) == 0 or len(ch) == 0:
        return out
    p, q = nodes_b[lat_b.edges[st, 0]], nodes_b[lat_b.edges[st, 1]]
    ub = q - p
    Lb = np.linalg.norm(ub, axis=1)
    ub = ub / np.maximum(Lb, 1e-12)[:, None]
    cos_lim = math.cos(math.radians(MATCH_ANGLE_DEG))
    cls_b = np.array([lat_b.edge_class[k] for k in st], dtype=object)
    cls_m = np.array(model.cls, dtype=object)
    best = np.full(len(st), -1, dtype=np.int64)
    best_cost = np.full(len(st), np.inf)
    for j in range(len(ch)):  # members x later edges, vectorized over the later edges
        ok = np.abs(ub @ ch.u[j]) >= cos_lim
        rp, rq = p - ch.a[j], q - ch.a[j]
        tp, tq = rp @ ch.u[j] / ch.length[j], rq @ ch.u[j] / ch.length[j]
        dp = np.linalg.norm(rp - np.outer(tp * ch.length[j], ch.u[j]), axis=1)
        dq = np.linalg.norm(rq - np.outer(tq * ch.length[j], ch.u[j]), axis=1)
        lo, hi = np.minimum(tp, tq), np.maximum(tp, tq)
        overlap = (np.minimum(hi, 1.0) - np.maximum(lo, 0.0)) * ch.length[j]
        ok &= (dp <= gate) & (dq <= gate) & (overlap >= MATCH_OVERLAP * np.minimum(Lb, ch.length[j]))
        ok &= (cls_b == cls_m[j]) | np.isin(cls_b, STRUCTURAL)
        cost = 0.5 * (dp + dq) + 0.01 * (cls_b != cls_m[j])
        better = ok & (cost < best_cost)
        best[better], best_cost[better] = j, cost[better]
    for i, j in enumerate(best):
        if j >= 0:
            model.b_edges[j].append(int(st[i]))
    out[st] = best
    return out


def add_later_members(model: Model, lat_b: Lattice, nodes_b: np.ndarray, matched: np.ndarray) -> list[int]:
    """The later lattice's structural edges along no model member become model members (new ids); returns
    their model indices."""
    st = structural_edges(lat_b)
    new = [int(k) for k in st if matched[k] < 0]
    if not new:
        return []
    tmp = Lattice(nodes_b, lat_b.edges, edge_class=lat_b.edge_class)
    ids = assign_ids(tmp, np.array(new, dtype=np.int64), last_numbers(model.ids))
    a = np.vstack([model.chords.a, nodes_b[lat_b.edges[new, 0]]])
    b = np.vstack([model.chords.b, nodes_b[lat_b.edges[new, 1]]])
    first = len(model)
    model.chords = Chords(a, b)
    model.cls += [lat_b.edge_class[k] for k in new]
    model.ids += ids
    model.a_edges += [[] for _ in new]
    model.b_edges += [[k] for k in new]
    model.from_later = np.r_[model.from_later, np.ones(len(new), dtype=bool)]
    return list(range(first, first + len(new)))


def _across_var(cov: np.ndarray, ch: Chords) -> np.ndarray:
    """(K,) mean variance across each chord of 3 x 3 covariances ``cov`` (K, 3, 3)."""
    v1 = np.einsum("ki,kij,kj->k", ch.e1, cov, ch.e1)
    v2 = np.einsum("ki,kij,kj->k", ch.e2, cov, ch.e2)
    return 0.5 * (v1 + v2)


def _calibration(z: np.ndarray) -> float:
    """``f`` of the module doc from changes in units of their errors (n, 2)."""
    z = z[np.all(np.isfinite(z), axis=1)]
    if len(z) < 10:
        return 1.0
    return float(max(1.0, 1.4826 * np.median(np.abs(z))))


@dataclass
class MemberChanges:
    """Per model member: its state, measurements, and the change found (``""``: none)."""

    rows: list
    k: float
    calibration: dict
    present_share: float
    absent_share: float


def decide(model: Model, ea: Evidence, eb: Evidence, align, min_bow_ratio: float = 1000.0,
           min_displacement: float = 0.0, alpha: float = FAMILY_ALPHA, offset=np.zeros(3)) -> MemberChanges:
    """What changed for every model member (see the module doc); ``align``: the
    :class:`~.align.Alignment` (its error at the members' ends); ``offset``: the earlier frame's offset
    (for the global coordinates of the rows)."""
    ch = model.chords
    K = len(ch)
    pres, absent = present_share(), ABSENT_SHARE
    # both surveys' middles backed in the sparser scan's spacing (a sparse UAV scan's 0.1 m slice holds a point or
    # two of a member: slice by slice its middle would look neither there nor gone)
    spacing = float(np.nanmax([member_spacing(ea, ch.length), member_spacing(eb, ch.length), 0.0]))
    ea = replace(ea, coverage=backed_coverage(ea, ch.length, spacing))
    eb = replace(eb, coverage=backed_coverage(eb, ch.length, spacing))
    pa, pb = ea.coverage >= pres, eb.coverage >= pres
    # gone (or new) also takes a middle with significantly fewer points than the other survey's, for the two
    # scans' densities near the members (their middles' points in all)
    na, nb = middle_points(ea), middle_points(eb)
    ratio = float(np.nansum(nb) / max(np.nansum(na), 1.0))
    aa = (ea.coverage < absent) & fewer_points(nb, na, 1.0 / ratio, int((model.from_later & pb).sum()), alpha)
    ab = (eb.coverage < absent) & fewer_points(na, nb, ratio, int((~model.from_later & pa).sum()), alpha)
    both = ea.fitted & eb.fitted & pa & pb
    n_tests = int(both.sum())
    k = detection_k(n_tests, alpha)
    bow_a, sbow_a = ea.bow()
    bow_b, sbow_b = eb.bow()
    # the bow's change fitted on the two surveys' slice-by-slice differences (evidence.change_fit); where too
    # few slices hold points in both, the difference of the two bows
    dbow, sbow = change_fit(ea, eb).bow()
    alone = ~np.isfinite(sbow)
    dbow[alone] = (bow_b - bow_a)[alone]
    sbow[alone] = np.sqrt(sbow_a ** 2 + sbow_b ** 2)[alone]
    ends = []
    for w in (0, 1):  # the centreline at either end of the measured stretch
        va, sa = ea.stretch_end(w)
        vb, sb = eb.stretch_end(w)
        t = ea.t_ends[:, w]
        p = ch.a + t[:, None] * (ch.b - ch.a)
        sal = _across_var(align.sigma_at(p), ch)
        ends.append((vb - va, np.sqrt(sa ** 2 + sb ** 2 + sal)))
    with np.errstate(invalid="ignore", divide="ignore"):
        f_bow = _calibration((dbow / sbow[:, None])[both])
        f_end = _calibration(np.vstack([(d / s[:, None])[both] for d, s in ends]))
    rows = []
    for j in range(K):
        L = float(ch.length[j])
        row = {"id": model.ids[j], "class": model.cls[j], "length_m": L,
               "from": (ch.a[j] + offset).tolist(), "to": (ch.b[j] + offset).tolist(),
               "earlier_members": len(model.a_edges[j]), "later_members": len(model.b_edges[j]),
               "coverage_earlier": float(ea.coverage[j]), "coverage_later": float(eb.coverage[j]),
               "points_earlier": int(ea.points[j]), "points_later": int(eb.points[j]),
               "state": "", "change": "", "value_m": None, "sigma_m": None, "threshold_m": None, "note": ""}
        if both[j]:
            bv = ch.to_xyz(dbow[j], j)[0]
            row.update({"bow_earlier_m": float(np.hypot(*bow_a[j])), "bow_earlier_sigma_m": float(sbow_a[j]),
                        "bow_later_m": float(np.hypot(*bow_b[j])), "bow_later_sigma_m": float(sbow_b[j]),
                        "bow_change_m": float(np.hypot(*dbow[j])), "bow_change_sigma_m": float(f_bow * sbow[j]),
                        "bow_change_vector": bv.tolist(),
                        "bow_threshold_m": float(max(k * f_bow * sbow[j], L / min_bow_ratio))})
            e = [(float(np.hypot(*d[j])), float(f_end * s[j])) for d, s in ends]
            worst = int(np.argmax([v / max(s, 1e-12) for v, s in e]))
            dvec = ch.to_xyz(ends[worst][0][j], j)[0]
            row.update({"displacement_m": e[worst][0], "displacement_sigma_m": e[worst][1],
                        "displacement_end": "from" if worst == 0 else "to", "displacement_vector": dvec.tolist(),
                        "displacement_threshold_m": float(max(k * e[worst][1], min_displacement))})
            row["state"] = "measured"
            bent = row["bow_change_m"] > row["bow_threshold_m"]
            moved = row["displacement_m"] > row["displacement_threshold_m"]
            if moved:
                row.update({"change": "displaced", "value_m": row["displacement_m"],
                            "sigma_m": row["displacement_sigma_m"], "threshold_m": row["displacement_threshold_m"]})
            if bent and (not moved or row["bow_change_m"] / row["bow_threshold_m"]
                         >= row["displacement_m"] / row["displacement_threshold_m"]):
                row.update({"change": "bent", "value_m": row["bow_change_m"], "sigma_m": row["bow_change_sigma_m"],
                            "threshold_m": row["bow_threshold_m"]})
                if moved:
                    row["note"] = (f"also displaced {100 * row['displacement_m']:.1f} cm at its "
                                   f"'{row['displacement_end']}' end")
            elif moved and bent:
                row["note"] = f"also bent: bow changed {100 * row['bow_change_m']:.1f} cm"
        elif not model.from_later[j] and pa[j] and ab[j]:
            row.update({"state": "measured", "change": "missing",
                        "note": f"its points back {100 * eb.coverage[j]:.0f} % of its middle in the later survey "
                                f"({100 * ea.coverage[j]:.0f} % in the earlier)"
                                + ("; the later lattice draws a member there that its points do not back"
                                   if model.b_edges[j] else "")})
        elif model.from_later[j] and pb[j] and aa[j]:
            row.update({"state": "measured", "change": "added",
                        "note": f"its points back {100 * ea.coverage[j]:.0f} % of its middle in the earlier survey "
                                f"({100 * eb.coverage[j]:.0f} % in the later)"})
        elif pa[j] and pb[j]:
            row["state"] = "measured"
            row["note"] = ("too few points for a centreline" if not (ea.fitted[j] and eb.fitted[j]) else "")
            if model.from_later[j]:
                row["note"] = "the earlier lattice lacks it, but its points are there in both surveys"
            elif not model.b_edges[j]:
                row["note"] = "the later lattice lacks it, but its points are there in both surveys"
        else:
            row["state"] = "not measured"
            row["note"] = (f"its points back {100 * ea.coverage[j]:.0f} % (earlier) and {100 * eb.coverage[j]:.0f} % "
                           f"(later) of its middle: neither clearly there nor clearly gone")
        rows.append(row)
    _pair_displaced(rows, model, ea, eb, align)
    return MemberChanges(rows=rows, k=k, calibration={"bow": f_bow, "displacement": f_end},
                         present_share=pres, absent_share=absent)


def _pair_displaced(rows: list, model: Model, ea: Evidence, eb: Evidence, align) -> None:
    """A missing and an added member of one class, nearly parallel and near each other: one member displaced
    beyond the points' reach.  The added row is marked ``merged`` and its later members take the missing one's id."""
    ch = model.chords
    miss = [j for j, r in enumerate(rows) if r["change"] == "missing"]
    add = [j for j, r in enumerate(rows) if r["change"] == "added"]
    if not miss or not add:
        return
    cos_lim = math.cos(math.radians(DISPLACED_ANGLE_DEG))
    mid = 0.5 * (ch.a + ch.b)
    used = set()
    for i in miss:
        best, bd = None, np.inf
        for j in add:
            if j in used or rows[j]["class"] != rows[i]["class"] or abs(ch.u[i] @ ch.u[j]) < cos_lim:
                continue
            d = float(np.linalg.norm(mid[j] - mid[i]))
            if d <= DISPLACED_SHARE * min(ch.length[i], ch.length[j]) and d < bd:
                best, bd = j, d
        if best is None:
            continue
        j = best
        used.add(j)
        # each member's centreline at mid-member, measured on its own chord in its own survey
        ma = mid[i] + ch.to_xyz(ea.mid()[0][i], i)[0]
        mb = mid[j] + ch.to_xyz(eb.mid()[0][j], j)[0]
        d = mb - ma
        d -= (d @ ch.u[i]) * ch.u[i]
        sig = float(np.sqrt(ea.mid()[1][i] ** 2 + eb.mid()[1][j] ** 2 + np.trace(align.sigma_at(ma[None])[0]) / 3))
        rows[i].update({"change": "displaced", "value_m": float(np.linalg.norm(d)), "sigma_m": sig,
                        "threshold_m": None, "displacement_m": float(np.linalg.norm(d)), "displacement_sigma_m": sig,
                        "displacement_vector": d.tolist(), "later_members": len(model.b_edges[j]),
                        "note": f"moved beyond its points' reach ({100 * np.linalg.norm(d):.0f} cm): gone from where "
                                "it was in the later survey, and there where it is now"})
        rows[j].update({"change": "", "state": "merged", "merged_into": rows[i]["id"]})
        model.b_edges[i] = list(model.b_edges[j])
        model.b_edges[j] = []
