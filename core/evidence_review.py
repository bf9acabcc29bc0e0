"""The two lists a modeller correcting a real tower needs: what the points show that the lattice lacks, and
what the lattice draws that the points do not show.

On a real scan there is no truth: the cloud is the yardstick (:mod:`towerskel.core.evidence`).  From the
points the evidence already measured, with its tolerance ``tol``:

Missed candidates (:func:`missed_candidates`)
---------------------------------------------
The points no member explains (none within ``tol`` of a member's axis, :func:`evidence._assign`) are
grouped: one representative per cell of ``tol / 2`` (bounded cost on millions of points), cells whose
representatives lie within :data:`LINK` x ``tol`` of each other join one group.  A group is a *missed
candidate* -- a member the points show and no member explains -- when

* it holds at least :data:`MIN_POINTS` (12) of the points examined,
* it is straight: the largest eigenvalue of its points' covariance is at least :data:`MIN_STRAIGHTNESS`
  (0.8) of their sum (a plate, a blob of vegetation or an appliance's box is not),
* its line is at least :data:`MIN_LENGTH` (1 m) long.

The line is fitted robustly: principal axis of the group, then again of the points within ``tol`` of
that first line (a few stray points neither tilt nor lengthen it); its ends are the extreme inlier
projections.  Each candidate says its points, length, straightness, the RMS offset of its inliers, its
ends (real-world coordinates), its direction (``vertical`` under 15 degrees from the vertical,
``horizontal`` over 75, else ``diagonal``), its middle's height above the points' lowest, and the
lattice's nearest node to each end (id, distance): the joints a member along it would meet.

The points the run has classified as no tower's are not examined here: a sparse cloud's evidence is
measured on the points its lattice was chosen on (without ground, wires and the parts apart from the
tower, :mod:`towerskel.core.sparse`), and ``--classes`` keeps only the LAS classes asked for.  With the
appliance inventory, a candidate along an appliance it found (half its line within ``tol`` of the item's
box, :func:`drop_appliance_candidates`) is no missed member: it is counted apart (``missed.appliances``).

Unbacked members (:func:`unbacked_members`)
-------------------------------------------
The members whose evidence ``support`` (the share of the tested length with a point within ``tol``) is
under :data:`UNBACKED_SHARE` (half): drawn where the points do not show them.  Each says its id (the
beam's index, as the lattice text file numbers it), class, origin, length, support, longest gap, ends and
middle height.

Both lists are sorted largest first and hold at most :data:`MAX_LISTED` entries; their summaries count
all.  :func:`review` makes both; :func:`towerskel.core.evidence.attach_evidence` writes it into
``meta["evidence"]`` as ``missed`` and ``unbacked``.
"""

from __future__ import annotations

import numpy as np

#: the fewest points (of those examined) a missed candidate holds
MIN_POINTS = 12
#: the shortest missed candidate (m)
MIN_LENGTH = 1.0
#: the least share of its points' spread along its line (largest covariance eigenvalue / their sum)
MIN_STRAIGHTNESS = 0.8
#: unexplained points this many tolerances apart (between their cells' representatives) join one group
LINK = 1.2
#: a member the points back along under this share of its tested length is unbacked
UNBACKED_SHARE = 0.5
#: the most entries each list holds (the largest; the summaries count all)
MAX_LISTED = 100
#: directions by the line's angle from the vertical (degrees)
VERTICAL_MAX, HORIZONTAL_MIN = 15.0, 75.0


def _groups(U: np.ndarray, tol: float) -> np.ndarray:
    """Each unexplained point's group label: cells of ``tol / 2``, one representative (the mean) per cell,
    representatives within ``LINK x tol`` joined (:func:`towerskel.core.components.component_labels`)."""
    from .components import component_labels
    from .spatial import cKDTree

    cell = tol / 2.0
    ijk = np.floor((U - U.min(axis=0)) / cell).astype(np.int64)
    dims = ijk.max(axis=0) + 1
    key = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]  # one integer per cell (a 1-D unique: fast)
    _, cell_of, cnt = np.unique(key, return_inverse=True, return_counts=True)
    cell_of = cell_of.reshape(-1)
    rep = np.stack([np.bincount(cell_of, weights=U[:, k]) for k in range(3)], axis=1) / cnt[:, None]
    pairs = cKDTree(rep).query_pairs(LINK * tol, output_type="ndarray")
    return component_labels(len(rep), pairs)[cell_of]


def _fit(P: np.ndarray, lab: np.ndarray, n_groups: int, weight: np.ndarray | None = None):
    """Per group (vectorized): (mean (C,3), axis (C,3), eigenvalues ascending (C,3), points (C,))."""
    from .clean.geometry import group_cov

    w = np.ones(len(P)) if weight is None else weight.astype(np.float64)
    n, mean, cov, _ = group_cov(P, lab, w, n_groups)
    vals, vecs = np.linalg.eigh(cov)
    return mean, vecs[:, :, 2], vals, n


def _direction(tilt: np.ndarray) -> np.ndarray:
    return np.where(tilt < VERTICAL_MAX, "vertical", np.where(tilt > HORIZONTAL_MIN, "horizontal", "diagonal"))


def missed_candidates(lattice, pts: np.ndarray, unexplained: np.ndarray, tol: float,
                      z_base: float | None = None) -> tuple[list[dict], dict]:
    """The missed candidates among ``pts[unexplained]`` (module doc), in ``lattice``'s local frame; the ends
    written in real-world coordinates.  (the candidates, largest first, at most :data:`MAX_LISTED`; the
    summary of all)."""
    tol = float(tol)
    summary = {"count": 0, "length_m": 0.0, "points": 0, "by_direction": {}, "min_points": MIN_POINTS,
               "min_length_m": MIN_LENGTH, "min_straightness": MIN_STRAIGHTNESS, "link_m": round(LINK * tol, 4),
               "listed": 0}
    U = pts[unexplained]
    if len(U) < MIN_POINTS:
        return [], summary
    lab = _groups(U, tol)
    size = np.bincount(lab)
    big = size[lab] >= MIN_POINTS
    if not big.any():
        return [], summary
    U, lab = U[big], np.unique(lab[big], return_inverse=True)[1].reshape(-1)
    C = int(lab.max()) + 1
    mean, axis, vals, n = _fit(U, lab, C)
    straight = vals[:, 2] / np.maximum(vals.sum(axis=1), 1e-18)
    # the robust line: the points within tol of the first one, fitted again
    D = U - mean[lab]
    along = np.einsum("ij,ij->i", D, axis[lab])
    perp = np.linalg.norm(D - along[:, None] * axis[lab], axis=1)
    inl = perp <= tol
    mean2, axis2, _, n_in = _fit(U, lab, C, weight=inl)
    ok_fit = n_in >= 3
    mean = np.where(ok_fit[:, None], mean2, mean)
    axis = np.where(ok_fit[:, None], axis2, axis)
    D = U - mean[lab]
    along = np.einsum("ij,ij->i", D, axis[lab])
    perp = np.linalg.norm(D - along[:, None] * axis[lab], axis=1)
    inl = perp <= tol
    lo = np.full(C, np.inf)
    hi = np.full(C, -np.inf)
    np.minimum.at(lo, lab[inl], along[inl])
    np.maximum.at(hi, lab[inl], along[inl])
    length = np.where(np.isfinite(lo), hi - lo, 0.0)
    n_in = np.bincount(lab[inl], minlength=C)
    rms = np.sqrt(np.bincount(lab[inl], weights=perp[inl] ** 2, minlength=C) / np.maximum(n_in, 1))
    keep = (n >= MIN_POINTS) & (straight >= MIN_STRAIGHTNESS) & (length >= MIN_LENGTH)
    if not keep.any():
        return [], summary
    idx = np.flatnonzero(keep)
    idx = idx[np.argsort(-length[idx], kind="stable")]
    a = mean[idx] + axis[idx] * lo[idx, None]
    b = mean[idx] + axis[idx] * hi[idx, None]
    tilt = np.degrees(np.arccos(np.clip(np.abs(axis[idx, 2]), 0.0, 1.0)))
    dirs = _direction(tilt)
    z0 = float(np.min(pts[:, 2])) if z_base is None else float(z_base)
    if lattice.n_nodes:
        from .spatial import cKDTree

        dn, nn = cKDTree(lattice.nodes).query(np.concatenate([a, b]))
        k = len(idx)
        near = np.stack([nn[:k], nn[k:]], axis=1)
        near_d = np.stack([dn[:k], dn[k:]], axis=1)
    else:
        near = np.full((len(idx), 2), -1)
        near_d = np.full((len(idx), 2), np.nan)
    off = np.asarray(lattice.offset, dtype=np.float64)
    by: dict = {}
    for d in dirs.tolist():
        by[d] = by.get(d, 0) + 1
    summary.update({"count": int(len(idx)), "length_m": round(float(length[idx].sum()), 3),
                    "points": int(n[idx].sum()), "by_direction": by, "listed": int(min(len(idx), MAX_LISTED))})
    out = []
    for r in range(min(len(idx), MAX_LISTED)):
        c = idx[r]
        out.append({"points": int(n[c]), "length_m": round(float(length[c]), 3),
                    "straightness": round(float(straight[c]), 3), "rms_offset_m": round(float(rms[c]), 4),
                    "direction": str(dirs[r]), "tilt_from_vertical_deg": round(float(tilt[r]), 1),
                    "height_m": round(float(mean[c, 2] - z0), 2),
                    "a": [round(float(v), 3) for v in a[r] + off], "b": [round(float(v), 3) for v in b[r] + off],
                    "nearest_nodes": [int(v) for v in near[r]],
                    "nearest_nodes_m": [round(float(v), 3) for v in near_d[r]]})
    return out, summary


def unbacked_members(lattice, support: np.ndarray, longest_gap: np.ndarray, lengths: np.ndarray,
                     origin: np.ndarray, z_base: float = 0.0) -> tuple[list[dict], dict]:
    """The members backed along under :data:`UNBACKED_SHARE` of their tested length (module doc): (the
    members, longest first, at most :data:`MAX_LISTED`; the summary of all)."""
    K = lattice.n_edges
    bad = np.asarray(support, dtype=np.float64) < UNBACKED_SHARE if K else np.zeros(0, dtype=bool)
    idx = np.flatnonzero(bad)
    idx = idx[np.argsort(-lengths[idx], kind="stable")]
    total = float(lengths.sum()) if K else 0.0
    by_class: dict = {}
    by_origin: dict = {}
    for k in idx.tolist():
        c = lattice.edge_class[k] or "unclassified"
        by_class[c] = by_class.get(c, 0) + 1
        o = str(origin[k])
        by_origin[o] = by_origin.get(o, 0) + 1
    summary = {"count": int(len(idx)), "length_m": round(float(lengths[idx].sum()), 3),
               "length_share": round(float(lengths[idx].sum()) / total, 4) if total else None,
               "share_under": UNBACKED_SHARE, "by_class": by_class, "by_origin": by_origin,
               "listed": int(min(len(idx), MAX_LISTED))}
    off = np.asarray(lattice.offset, dtype=np.float64)
    out = []
    for k in idx[:MAX_LISTED].tolist():
        i, j = lattice.edges[k]
        a, b = lattice.nodes[i], lattice.nodes[j]
        out.append({"id": int(k), "class": lattice.edge_class[k] or "unclassified", "origin": str(origin[k]),
                    "length_m": round(float(lengths[k]), 3), "support": round(float(support[k]), 3),
                    "longest_gap_m": round(float(longest_gap[k]), 3),
                    "height_m": round(float(0.5 * (a[2] + b[2]) - z_base), 2),
                    "a": [round(float(v), 3) for v in a + off], "b": [round(float(v), 3) for v in b + off]})
    return out, summary


def review(lattice, pts: np.ndarray, explained: np.ndarray, ev, origin: np.ndarray) -> dict:
    """Both lists and their summaries (module doc) from the evidence's points, which of them a member
    explains, the members' evidence ``ev`` (:class:`~towerskel.core.evidence.MemberEvidence`) and origins:
    ``{"missed": {...summary, "candidates": [...]}, "unbacked": {...summary, "members": [...]}}``."""
    z0 = float(np.min(pts[:, 2])) if len(pts) else 0.0
    cands, ms = missed_candidates(lattice, pts, ~explained, ev.tol, z_base=z0)
    mems, us = unbacked_members(lattice, ev.support, ev.longest_gap, ev.length, origin, z_base=z0)
    return {"missed": {**ms, "candidates": cands}, "unbacked": {**us, "members": mems}}


def review_text(ev: dict) -> str:
    """The sentence of the two lists for the run's quality (``""`` without them): how many of each, how long."""
    m, u = ev.get("missed"), ev.get("unbacked")
    if not m or not u:
        return ""
    tol = ev.get("tolerance_m") or 0.0
    parts = []
    if m["count"]:
        runs = "straight run" if m["count"] == 1 else "straight runs"
        parts.append(f"the points show {m['count']} {runs} of {m['min_points']}+ points, "
                     f"{m['length_m']:.1f} m in all, that no member explains (missed candidates: check them)")
    else:
        parts.append(f"no straight run of {m['min_points']}+ points over {m['min_length_m']:g} m lies "
                     f"beyond {tol:.2f} m of every member")
    if u["count"]:
        one = u["count"] == 1
        parts.append(f"{_unbacked_who(u)}, {u['length_m']:.1f} m, {'has' if one else 'have'} "
                     f"points within {tol:.2f} m along under {100 * u['share_under']:.0f} % of "
                     f"{'its' if one else 'their'} length (unbacked: check {'it' if one else 'them'})")
    return "; ".join(parts)


def _unbacked_who(u: dict) -> str:
    """Which members the unbacked are: "12 members", or of the inferred when every one of them is inferred (the
    evidence's own list, at its own share, holds them), with the measured ones named apart."""
    n = u["count"]
    measured = int((u.get("by_origin") or {}).get("measured", 0))
    noun = "member" if n == 1 else "members"
    if measured == 0:
        return f"{n} of the inferred members" if u.get("by_origin") else f"{n} {noun}"
    if measured == n:
        return f"{n} measured {noun}"
    return f"{n} {noun} ({measured} measured, {n - measured} inferred)"


def review_table(ev: dict, rows: int = 8) -> list[str]:
    """The largest missed candidates and unbacked members as text lines (empty without any)."""
    from .cli.console import format_table  # the project's one table layout

    lines = []
    m, u = ev.get("missed") or {}, ev.get("unbacked") or {}
    if m.get("candidates"):
        head = ["missed", "points", "length m", "direction", "height m", "from (x y z)", "to (x y z)", "near nodes"]
        body = [[k + 1, c["points"], f"{c['length_m']:.2f}", c["direction"], f"{c['height_m']:.1f}",
                 " ".join(f"{v:.2f}" for v in c["a"]), " ".join(f"{v:.2f}" for v in c["b"]),
                 " ".join(str(v) for v in c["nearest_nodes"])] for k, c in enumerate(m["candidates"][:rows])]
        lines.append(format_table(head, body))
    if u.get("members"):
        head = ["unbacked id", "class", "origin", "length m", "support", "height m"]
        body = [[r["id"], r["class"], r["origin"], f"{r['length_m']:.2f}", f"{r['support']:.2f}",
                 f"{r['height_m']:.1f}"] for r in u["members"][:rows]]
        lines.append(format_table(head, body))
    return lines


def _inside_boxes(q: np.ndarray, items, pad: float) -> np.ndarray:
    """True for the points ``q`` (n, 3, real-world) within ``pad`` of an appliance's outer box (its centre,
    long axis ``up``, ``boresight`` and sizes; an item without a boresight: a cylinder about ``up``)."""
    inside = np.zeros(len(q), dtype=bool)
    for r in items:
        c = np.asarray(r.centre, dtype=np.float64)
        up = np.asarray(r.up, dtype=np.float64)
        up = up / max(np.linalg.norm(up), 1e-12)
        d = q - c
        along = np.abs(d @ up) <= 0.5 * r.length_m + pad
        across = d - np.outer(d @ up, up)
        if r.boresight is None:
            ok = along & (np.linalg.norm(across, axis=1) <= 0.5 * max(r.width_m, r.depth_m) + pad)
        else:
            bore = np.asarray(r.boresight, dtype=np.float64)
            bore = bore - (bore @ up) * up
            bore = bore / max(np.linalg.norm(bore), 1e-12)
            side = np.cross(up, bore)
            ok = along & (np.abs(d @ bore) <= 0.5 * r.depth_m + pad) & (np.abs(d @ side) <= 0.5 * r.width_m + pad)
        inside |= ok
    return inside


def drop_appliance_candidates(lattice, section: dict) -> int:
    """Leave out of ``lattice.meta["evidence"]["missed"]`` the candidates along an appliance the inventory
    ``section`` found (half their line within the tolerance of its box: the points are the item's, not a
    member's), counting them in ``missed.appliances``; how many were left out."""
    ev = lattice.meta.get("evidence") or {}
    m = ev.get("missed")
    if not m or not m.get("candidates") or not (section or {}).get("items"):
        return 0
    from .inventory.report import records_of

    items = records_of(section)
    t = np.linspace(0.0, 1.0, 11)
    keep, gone = [], []
    for c in m["candidates"]:
        a, b = np.asarray(c["a"]), np.asarray(c["b"])
        q = a + t[:, None] * (b - a)
        (gone if _inside_boxes(q, items, float(ev.get("tolerance_m") or 0.0)).mean() >= 0.5 else keep).append(c)
    if not gone:
        return 0
    by = dict(m["by_direction"])
    for c in gone:
        by[c["direction"]] -= 1
    m.update({"count": m["count"] - len(gone), "length_m": round(m["length_m"] - sum(c["length_m"] for c in gone), 3),
              "points": m["points"] - sum(c["points"] for c in gone),
              "by_direction": {k: v for k, v in by.items() if v}, "listed": len(keep), "candidates": keep,
              "appliances": m.get("appliances", 0) + len(gone)})
    return len(gone)
