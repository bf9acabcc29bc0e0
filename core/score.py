"""Score a lattice against a ground truth (e.g. a synthetic tower's members and joints).

Both lattices are compared in global coordinates (each one's offset is added
back; the offsets may differ).  Lattice beams are taken along their followed
paths (``edge_paths``; straight for a cleaned lattice), truth members are
straight.  Lengths are measured by sampling every segment at ``step``
(default 1 cm); a sample's distance to the other lattice is the exact
point-to-segment distance to the nearest segment (candidates from a k-d tree
on densely sampled segment points).

Truth members of class ``leg``, ``diagonal``, ``horizontal`` or ``plan`` are
*structural*; class ``other`` (pole, arms, antennas, ladder) are *ancillary*:
lattice length near them counts as correct for precision, but recall and the
per-member figures ask only for structural members (a truth without any
classes counts every member as structural).  True joints are nodes where
three or more structural members meet.

Metrics, for a tolerance ``tol`` (metres):

``recall``
    share of structural truth length within ``tol`` of the lattice.
``precision``
    share of lattice length within ``tol`` of any truth member (structural or ancillary).
``members_covered``
    share of structural truth members with at least 80 % of their length within ``tol``.
``joints_found``, ``joint_rmse``, ``joint_mean``, ``joint_max``
    share of true joints with a lattice node within ``tol``; RMSE / mean / max
    of the distance to the nearest lattice node over the joints found.
``pieces_per_member``
    a lattice edge is a piece of the truth member that holds the largest part
    of its length within ``tol``, if that part is more than half the edge's
    length; the figure is the mean number of pieces over the structural
    members that have at least one (``members_with_pieces`` is their share).
``class_accuracy``
    share of the covered structural truth length (samples within ``tol``)
    whose matching lattice edge carries the member's class; the matching
    edge is the nearest piece of that member within ``tol`` (see pieces),
    else the nearest lattice edge; ``None`` when the
    lattice carries no classes.  ``class_confusion[truth][lattice]`` gives
    the covered length (m) per pair, ancillary (``other``) and a generated
    pylon's cross-arms and beams (``arm``) included.
``arm_class_accuracy``
    share of the covered length of the truth's ``arm`` members (a pylon's
    cross-arms and beams: ancillary for recall) whose matching lattice edge
    is of class ``arm``; ``None`` without arm members or classes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .errors import ParameterError
from .lattice import Lattice

STRUCTURAL = ("leg", "diagonal", "horizontal", "plan")
#: the order of the classes in the confusion (a truth's other classes after them)
CLASS_ORDER = STRUCTURAL + ("arm", "other")
DEFAULT_TOLERANCE = 0.05
COVERED_SHARE = 0.8


# ------------------------------------------------------------------ geometry
def _segments(lat: Lattice, shift: np.ndarray, use_paths: bool):
    """(A, B, edge) arrays of all straight segments of the lattice, shifted into the common frame."""
    if lat.n_edges == 0:
        z = np.zeros((0, 3))
        return z, z, np.zeros(0, dtype=np.int64)
    if use_paths:
        lens = np.array([len(p) for p in lat.edge_paths])
        pts = np.concatenate(lat.edge_paths, axis=0)
        ends = np.cumsum(lens)
        keep = np.ones(len(pts), dtype=bool)
        keep[ends - 1] = False  # a segment starts at every point but a path's last
        ia = np.flatnonzero(keep)
        A, B = pts[ia], pts[ia + 1]
        edge = np.repeat(np.arange(lat.n_edges), lens - 1)
    else:
        A, B = lat.nodes[lat.edges[:, 0]], lat.nodes[lat.edges[:, 1]]
        edge = np.arange(lat.n_edges)
    nz = np.any(A != B, axis=1)
    return A[nz] + shift, B[nz] + shift, edge[nz]


def _sample(A: np.ndarray, B: np.ndarray, step: float, midpoints: bool):
    """Points along segments every ``step`` at most: (points, segment index, length weight)."""
    L = np.sqrt(((B - A) ** 2).sum(axis=1))
    if midpoints:
        n = np.maximum(np.ceil(L / step).astype(np.int64), 1)
        seg = np.repeat(np.arange(len(A)), n)
        first = np.cumsum(n) - n
        j = np.arange(len(seg)) - np.repeat(first, n)
        t = (j + 0.5) / n[seg]
        w = (L / n)[seg]
    else:
        n = np.maximum(np.ceil(L / step).astype(np.int64), 1) + 1
        seg = np.repeat(np.arange(len(A)), n)
        first = np.cumsum(n) - n
        j = np.arange(len(seg)) - np.repeat(first, n)
        t = j / (n[seg] - 1)
        w = (L / (n - 1))[seg]
    pts = A[seg] + t[:, None] * (B[seg] - A[seg])
    return pts, seg, w


class _SegmentIndex:
    """Nearest segment (exact distance) for many query points."""

    def __init__(self, A: np.ndarray, B: np.ndarray, step: float, k: int = 8):
        self.A, self.B = A, B
        self.n = len(A)
        if self.n:
            pts, self.owner, _ = _sample(A, B, step, midpoints=False)
            self.tree = cKDTree(pts)
            self.k = min(k, len(pts))
        self.step = step

    def query(self, P: np.ndarray, max_dist: float, chunk: int = 50_000, candidates: bool = False):
        """(distance, segment) per point; inf / -1 beyond ``max_dist`` (+ the sampling step).

        With ``candidates`` also the (n, k) candidate segments and their exact
        distances (inf where absent), nearest first.
        """
        dist = np.full(len(P), np.inf)
        seg = np.full(len(P), -1, dtype=np.int64)
        k = self.k if self.n else 1
        cseg = np.full((len(P), k), -1, dtype=np.int64) if candidates else None
        cdist = np.full((len(P), k), np.inf) if candidates else None
        if self.n == 0 or len(P) == 0:
            return (dist, seg, cseg, cdist) if candidates else (dist, seg)
        bound = max_dist + self.step
        for s in range(0, len(P), chunk):
            q = P[s:s + chunk]
            _, idx = self.tree.query(q, k=self.k, distance_upper_bound=bound)
            idx = idx.reshape(len(q), -1)
            valid = idx < len(self.owner)
            cand = np.where(valid, self.owner[np.minimum(idx, len(self.owner) - 1)], 0)
            a, b = self.A[cand], self.B[cand]
            ab = b - a
            den = (ab * ab).sum(axis=2)
            t = np.clip(((q[:, None, :] - a) * ab).sum(axis=2) / np.where(den > 0, den, 1.0), 0.0, 1.0)
            d = np.sqrt(((q[:, None, :] - (a + t[..., None] * ab)) ** 2).sum(axis=2))
            d = np.where(valid, d, np.inf)
            order = np.argsort(d, axis=1, kind="stable")
            d = np.take_along_axis(d, order, axis=1)
            cand = np.take_along_axis(cand, order, axis=1)
            dist[s:s + chunk] = d[:, 0]
            seg[s:s + chunk] = np.where(np.isfinite(d[:, 0]), cand[:, 0], -1)
            if candidates:
                cseg[s:s + chunk] = np.where(np.isfinite(d), cand, -1)
                cdist[s:s + chunk] = d
        return (dist, seg, cseg, cdist) if candidates else (dist, seg)


# ------------------------------------------------------------------ scoring
def _joint_indices(truth: Lattice, structural_edge: np.ndarray) -> np.ndarray:
    deg = np.bincount(truth.edges[structural_edge].ravel(), minlength=truth.n_nodes)
    return np.flatnonzero(deg >= 3)


def _tolerances(tolerance, tolerances, step) -> list[float]:
    """``tolerance`` then ``tolerances`` as floats, all checked positive, and the step checked."""
    tols = [float(tolerance)] + [float(t) for t in (tolerances or [])]
    if any(not math.isfinite(t) or t <= 0 for t in tols):
        raise ParameterError(f"tolerances must be positive metres, got {tols}")
    if not step > 0:
        raise ParameterError(f"sampling step must be positive, got {step}")
    return tols


#: bytes per sample point the matching holds at its peak (coordinates, owners, weights, tree, distances)
BYTES_PER_SAMPLE = 200


def _check_sampling_budget(truth: Lattice, lattice: Lattice, step: float, use_paths: bool) -> None:
    """Refuse a sampling step that would need more memory than the machine has, before sampling."""
    from .voxels import _fmt_bytes, memory_limit_bytes

    length = 0.0
    for lat, paths in ((truth, False), (lattice, use_paths)):
        if lat.n_edges:
            length += float(lat.path_lengths().sum()) if paths else float(
                np.linalg.norm(lat.nodes[lat.edges[:, 1]] - lat.nodes[lat.edges[:, 0]], axis=1).sum())
    samples = 3.0 * length / step + 2 * (truth.n_edges + lattice.n_edges)  # samples + index points per lattice
    need, limit = samples * BYTES_PER_SAMPLE, memory_limit_bytes()
    if need > limit:
        finer = 3.0 * length * BYTES_PER_SAMPLE / limit
        raise ParameterError(f"a sampling step of {step:g} m over {length:,.0f} m of members would need about "
                             f"{_fmt_bytes(need)} (limit {_fmt_bytes(limit)}); use a step of at least {finer:.2g} m")


def _structural_members(truth: Lattice):
    """(class of every truth member, which members are structural); an unclassified truth is all structural."""
    tcls = np.array(truth.edge_class if truth.n_edges else [], dtype=object)
    structural_edge = np.isin(tcls, STRUCTURAL)
    if truth.n_edges and not any(truth.edge_class):
        structural_edge[:] = True  # an unclassified truth: every member is structural
    if not structural_edge.any():
        raise ParameterError("the truth lattice has no structural members (classes leg, diagonal, horizontal, plan)")
    return tcls, structural_edge


@dataclass
class _Matching:
    """Both lattices sampled along their segments, each sample matched to the other lattice (up to the
    largest tolerance); everything the metrics at one tolerance need."""

    n_truth: int  # truth members
    n_lattice: int  # lattice edges
    tcls: np.ndarray  # class of each truth member
    lcls: np.ndarray  # class of each lattice edge
    structural_edge: np.ndarray  # which truth members are structural
    t_len: np.ndarray  # length of each truth member
    # truth samples
    t_w: np.ndarray  # length weight
    t_member: np.ndarray  # the truth member sampled
    t_struct: np.ndarray  # on a structural member
    d_t: np.ndarray  # distance to the lattice
    cedge_t: np.ndarray  # (n, k) candidate lattice edges, nearest first (-1: none)
    cdist_t: np.ndarray  # (n, k) their distances
    # lattice samples
    l_w: np.ndarray  # length weight
    l_edge: np.ndarray  # the lattice edge sampled
    l_edge_len: np.ndarray  # sampled length of each lattice edge
    d_l: np.ndarray  # distance to the truth
    near_tmember_l: np.ndarray  # nearest truth member (-1: none within reach)
    # joints
    joints: np.ndarray  # truth nodes that are true joints
    d_j: np.ndarray  # distance of each to the nearest lattice node
    has_classes: bool  # both lattices carry classes


def _match(truth: Lattice, lattice: Lattice, tcls, structural_edge, step: float, max_tol: float,
           use_paths: bool) -> _Matching:
    """Sample both lattices every ``step`` and match the samples and the true joints to the other lattice."""
    shift = lattice.offset - truth.offset  # lattice local -> truth local
    # truth members (straight) and lattice segments (followed paths)
    tA, tB, tedge = _segments(truth, np.zeros(3), use_paths=False)
    lA, lB, ledge = _segments(lattice, shift, use_paths=use_paths)
    t_pts, t_seg, t_w = _sample(tA, tB, step, midpoints=True)
    t_member = tedge[t_seg]
    l_index = _SegmentIndex(lA, lB, step, k=24)
    d_t, nseg_t, cseg_t, cdist_t = l_index.query(t_pts, max_tol, candidates=True)
    cedge_t = np.where(cseg_t >= 0, ledge[np.maximum(cseg_t, 0)] if len(ledge) else -1, -1)

    l_pts, l_seg, l_w = _sample(lA, lB, step, midpoints=True)
    l_edge = ledge[l_seg] if len(l_seg) else np.zeros(0, dtype=np.int64)
    t_index = _SegmentIndex(tA, tB, step)
    d_l, nseg_l = t_index.query(l_pts, max_tol)
    near_tmember_l = np.where(nseg_l >= 0, tedge[np.maximum(nseg_l, 0)], -1)

    joints = _joint_indices(truth, structural_edge)
    if lattice.n_nodes and len(joints):
        d_j, _ = cKDTree(lattice.nodes + shift).query(truth.nodes[joints])
    else:
        d_j = np.full(len(joints), np.inf)

    return _Matching(
        n_truth=truth.n_edges, n_lattice=lattice.n_edges, tcls=tcls,
        lcls=np.array(lattice.edge_class if lattice.n_edges else [], dtype=object),
        structural_edge=structural_edge,
        t_len=np.bincount(tedge, weights=np.sqrt(((tB - tA) ** 2).sum(axis=1)), minlength=truth.n_edges),
        t_w=t_w, t_member=t_member, t_struct=structural_edge[t_member], d_t=d_t, cedge_t=cedge_t, cdist_t=cdist_t,
        l_w=l_w, l_edge=l_edge, l_edge_len=np.bincount(l_edge, weights=l_w, minlength=lattice.n_edges),
        d_l=d_l, near_tmember_l=near_tmember_l, joints=joints, d_j=d_j,
        has_classes=bool(lattice.n_edges) and any(lattice.edge_class) and any(truth.edge_class),
    )


def _coverage(m: _Matching, cov: np.ndarray) -> dict:
    """Recall (overall, per class, ancillary) from the covered truth samples ``cov``, and the members covered."""
    out = {}
    t_w, t_struct = m.t_w, m.t_struct
    out["recall"] = float(t_w[t_struct & cov].sum() / t_w[t_struct].sum())
    by_cls = {}
    for c in STRUCTURAL + ("other",):
        sel = m.tcls[m.t_member] == c
        if sel.any():
            by_cls[c] = float(t_w[sel & cov].sum() / t_w[sel].sum())
    out["recall_by_class"] = by_cls
    anc = ~t_struct
    out["ancillary_recall"] = float(t_w[anc & cov].sum() / t_w[anc].sum()) if anc.any() else None
    return out


def _members_covered(m: _Matching, cov: np.ndarray) -> float:
    """Share of structural truth members with at least COVERED_SHARE of their length covered."""
    covered_len = np.bincount(m.t_member, weights=m.t_w * cov, minlength=m.n_truth)
    share = covered_len / np.maximum(m.t_len, 1e-12)
    return float(np.mean(share[m.structural_edge] >= COVERED_SHARE))


def _joint_metrics(m: _Matching, tol: float) -> dict:
    """Share of true joints with a lattice node within ``tol``; RMSE / mean / max over those found."""
    d_j = m.d_j
    found = d_j <= tol
    return {
        "joints_found": float(found.mean()) if len(m.joints) else None,
        "joint_rmse": float(np.sqrt(np.mean(d_j[found] ** 2))) if found.any() else None,
        "joint_mean": float(np.mean(d_j[found])) if found.any() else None,
        "joint_max": float(np.max(d_j[found])) if found.any() else None,
    }


def _pieces(m: _Matching, tol: float):
    """(pieces of each truth member, truth member each lattice edge is a piece of, -1 for none) at ``tol``."""
    ok = (m.d_l <= tol) & (m.near_tmember_l >= 0)
    pieces = np.zeros(m.n_truth, dtype=np.int64)
    piece_of = np.full(max(m.n_lattice, 1), -1, dtype=np.int64)
    if ok.any():
        K = m.n_truth
        key = m.l_edge[ok] * K + m.near_tmember_l[ok]
        ukey, inv = np.unique(key, return_inverse=True)
        wsum = np.bincount(inv, weights=m.l_w[ok])
        le, tm = ukey // K, ukey % K
        order = np.lexsort((-wsum, le))
        first = np.r_[True, le[order][1:] != le[order][:-1]]
        best = order[first]
        assigned = wsum[best] > 0.5 * m.l_edge_len[le[best]]
        pieces = np.bincount(tm[best][assigned], minlength=K)
        piece_of[le[best][assigned]] = tm[best][assigned]
    return pieces, piece_of


def _class_metrics(m: _Matching, cov: np.ndarray, piece_of: np.ndarray, tol: float) -> dict:
    """Class accuracy over the covered structural length, and the confusion (covered metres per class pair)."""
    # the matching lattice edge of a covered truth sample: the nearest piece of the same
    # member within tol, else the nearest lattice edge
    cedge_t, t_member, t_w = m.cedge_t, m.t_member, m.t_w
    within = (m.cdist_t <= tol) & (cedge_t >= 0)
    same = within & (piece_of[np.maximum(cedge_t, 0)] == t_member[:, None])
    first_same = np.argmax(same, axis=1)
    rows = np.arange(len(t_member))
    match = np.where(same.any(axis=1), cedge_t[rows, first_same], np.where(within[:, 0], cedge_t[:, 0], -1))
    hit = cov & (match >= 0)
    lc = np.where(hit, m.lcls[np.maximum(match, 0)], "")
    tc = m.tcls[t_member]
    sh = hit & m.t_struct
    covered = t_w[sh].sum()
    conf: dict = {}
    for c in CLASS_ORDER + tuple(sorted(set(tc[hit].tolist()) - set(CLASS_ORDER))):
        sel = hit & (tc == c)
        if sel.any():
            labels, inv = np.unique(lc[sel], return_inverse=True)
            lengths = np.bincount(inv, weights=t_w[sel])
            conf[c] = {(str(lab) or "-"): round(float(x), 3) for lab, x in zip(labels, lengths)}
    arm = hit & (tc == "arm")
    arm_len = t_w[arm].sum()
    return {"class_accuracy": float(t_w[sh & (lc == tc)].sum() / covered) if covered > 0 else None,
            "arm_class_accuracy": float(t_w[arm & (lc == "arm")].sum() / arm_len) if arm_len > 0 else None,
            "class_confusion": conf}


def _metrics(m: _Matching, tol: float) -> dict:
    """Every metric at tolerance ``tol`` (see the module docstring)."""
    cov = m.d_t <= tol
    out = {"tolerance": tol}
    out.update(_coverage(m, cov))
    lw = m.l_w.sum()
    out["precision"] = float(m.l_w[m.d_l <= tol].sum() / lw) if lw > 0 else None
    out["members_covered"] = _members_covered(m, cov)
    out.update(_joint_metrics(m, tol))
    pieces, piece_of = _pieces(m, tol)
    sp = pieces[m.structural_edge]
    out["pieces_per_member"] = float(sp[sp > 0].mean()) if (sp > 0).any() else None
    out["members_with_pieces"] = float(np.mean(sp > 0))
    if m.has_classes:
        out.update(_class_metrics(m, cov, piece_of, tol))
    else:
        out["class_accuracy"] = out["arm_class_accuracy"] = None
    return out


def _counts(truth: Lattice, lattice: Lattice, m: _Matching, step: float, use_paths: bool) -> dict:
    """What was compared: members, joints and lengths of both lattices, and the sampling."""
    return {
        "truth_members": int(m.structural_edge.sum()),
        "truth_ancillary": int((~m.structural_edge).sum()),
        "truth_joints": int(len(m.joints)),
        "truth_length": float(m.t_w[m.t_struct].sum()),
        "truth_ancillary_length": float(m.t_w[~m.t_struct].sum()),
        "lattice_nodes": int(lattice.n_nodes),
        "lattice_edges": int(lattice.n_edges),
        "lattice_length": float(m.l_w.sum()),
        "lattice_classified": m.has_classes,
        "step": step,
        "use_paths": use_paths,
    }


def score_lattice(truth: Lattice, lattice: Lattice, tolerance: float = DEFAULT_TOLERANCE,
                  tolerances=None, step: float = 0.01, use_paths: bool = True) -> dict:
    """Compare ``lattice`` with ``truth``; see the module docstring for the metrics.

    Returns a JSON-able dict with the metrics at ``tolerance`` at the top
    level, counts (``truth_members``, ``truth_joints``, ``lattice_edges``,
    lengths, ...), and with ``tolerances`` a ``sweep`` list of metric dicts.
    """
    tols = _tolerances(tolerance, tolerances, step)
    _check_sampling_budget(truth, lattice, step, use_paths)
    tcls, structural_edge = _structural_members(truth)
    m = _match(truth, lattice, tcls, structural_edge, step, max(tols), use_paths)
    result = _metrics(m, tols[0])
    result.update(_counts(truth, lattice, m, step, use_paths))
    if tolerances:
        result["sweep"] = [_metrics(m, t) for t in sorted(set(float(t) for t in tolerances))]
    return result


# ------------------------------------------------------------------ table
_ROWS = (
    ("recall", "recall (truth length within tol)", "share"),
    ("precision", "precision (lattice length within tol)", "share"),
    ("members_covered", "members >= 80 % covered", "share"),
    ("joints_found", "true joints found", "share"),
    ("joint_rmse", "joint RMSE", "m"),
    ("joint_max", "joint max error", "m"),
    ("pieces_per_member", "lattice pieces per member", "x"),
    ("members_with_pieces", "members with a piece", "share"),
    ("class_accuracy", "class accuracy (covered length)", "share"),
    ("arm_class_accuracy", "arm class accuracy (covered arm length)", "share"),
    ("ancillary_recall", "ancillary items covered", "share"),
)


def _fmt(v, kind):
    if v is None:
        return "-"
    if kind == "share":
        return f"{100 * v:.1f} %"
    if kind == "m":
        return f"{100 * v:.2f} cm"
    return f"{v:.2f}"


def format_score(result: dict) -> str:
    """The score as a plain-text table (one column per tolerance when swept)."""
    cols = result.get("sweep") or [result]
    head = ["metric"] + [f"tol {100 * c['tolerance']:.0f} cm" if c["tolerance"] * 100 == round(c["tolerance"] * 100)
                         else f"tol {100 * c['tolerance']:.1f} cm" for c in cols]
    rows = [head]
    for key, label, kind in _ROWS:
        rows.append([label] + [_fmt(c.get(key), kind) for c in cols])
    width = [max(len(r[i]) for r in rows) for i in range(len(head))]
    lines = []
    for n, r in enumerate(rows):
        lines.append("  ".join([r[0].ljust(width[0])] + [r[i].rjust(width[i]) for i in range(1, len(r))]))
        if n == 0:
            lines.append("  ".join("-" * w for w in width))
    lines.append("")
    lines.append(f"truth: {result['truth_members']} members ({result['truth_length']:.1f} m), "
                 f"{result['truth_joints']} joints, {result['truth_ancillary']} ancillary items "
                 f"({result['truth_ancillary_length']:.1f} m)")
    lines.append(f"lattice: {result['lattice_nodes']} nodes, {result['lattice_edges']} edges "
                 f"({result['lattice_length']:.1f} m){'' if result['lattice_classified'] else ', unclassified'}")
    by = result.get("recall_by_class") or {}
    if by:
        lines.append(f"recall by class at {100 * result['tolerance']:.1f} cm: "
                     + ", ".join(f"{c} {100 * v:.1f} %" for c, v in by.items()))
    conf = result.get("class_confusion")
    if conf:
        got = sorted({c for row in conf.values() for c in row} | set(conf),
                     key=lambda c: CLASS_ORDER.index(c) if c in CLASS_ORDER else 99)
        lines.append("")
        lines.append(f"class confusion at {100 * result['tolerance']:.1f} cm (covered metres; rows: truth, columns: lattice)")
        w = max(10, *(len(c) for c in got))
        lines.append(" " * 12 + "".join(c.rjust(w + 2) for c in got))
        for t, row in conf.items():
            lines.append(t.ljust(12) + "".join((f"{row[c]:.1f}" if c in row else ".").rjust(w + 2) for c in got))
    return "\n".join(lines)
