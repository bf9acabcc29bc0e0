"""What a sparse pylon's lattice is judged by: legs, arms, distance to the points, wires, one piece, classes.

:func:`cloud_checks` needs only the lattice and the points:

* ``largest_part`` -- share of the lattice's length in its largest connected part;
* ``far_share`` -- share of its length farther than ``far`` (0.75 m) from every point;
* ``legs`` -- the height spans of the four longest walks up the ``leg`` members from a foot
  (:func:`leg_walks`: each a continuous leg), as shares of the body's height (the points' height
  span unless given);
* ``along_line_m`` -- lattice length beyond the body's depth along the line direction by more than
  a metre (a member along the conductors).

:func:`truth_checks` compares with a generated pylon's truth (:func:`towerskel.core.synthetic.pylons.build_pylon`):

* ``legs`` -- for each true leg, the height span of the longest connected chain of lattice ``leg``
  members within ``tol`` of it, as a share of the body's height;
* ``arms`` -- for each arm level and side, the share of the arm's reach (face to tip, along the arm)
  covered by lattice ``arm`` members within ``tol`` of its top chords (the true arm members at its
  height);
* ``wire_m`` -- lattice length within half a metre of a conductor or earth wire and more than
  ``tol`` from every pylon member;
* ``leg_class``, ``arm_class`` -- of the true legs' (arms') length that lattice members cover
  within ``tol``, the share that members of the class ``leg`` (``arm``) cover.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..components import component_labels
from ..lattice import Lattice
from .support import sample_segments

#: sampling step along members (m)
STEP = 0.1


def _samples(lat: Lattice, shift=None, mask=None):
    """Points every STEP along the (selected) edges and the edge of each, in ``lat``'s local frame + shift."""
    e = np.flatnonzero(np.ones(lat.n_edges, dtype=bool) if mask is None else mask)
    if not len(e):
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    pts, owner = sample_segments(lat.nodes[lat.edges[e, 0]], lat.nodes[lat.edges[e, 1]], STEP)
    return pts + (0 if shift is None else shift), e[owner]


def largest_part(lat: Lattice) -> float:
    if lat.n_edges == 0:
        return 0.0
    lab = component_labels(lat.n_nodes, lat.edges)[lat.edges[:, 0]]
    per = np.bincount(lab, weights=lat.edge_lengths())
    return float(per.max() / per.sum()) if per.sum() else 0.0


def _chain_span(lat: Lattice, edges: np.ndarray) -> float:
    """Height span of the longest (by height span) connected chain of the given edges."""
    if not len(edges):
        return 0.0
    sub = lat.edges[edges]
    nodes, inv = np.unique(sub.ravel(), return_inverse=True)
    lab = component_labels(len(nodes), inv.reshape(-1, 2))
    z = lat.nodes[nodes, 2]
    best = 0.0
    for c in np.unique(lab):
        zc = z[lab == c]
        best = max(best, float(zc.max() - zc.min()))
    return best


def leg_chains(lat: Lattice) -> list[list[int]]:
    """The walks up the ``leg`` members from each foot (a node ending one leg member, below all its
    neighbours), always to the highest neighbour above: one node chain per leg."""
    cls = np.asarray(lat.edge_class, dtype=object)
    e = lat.edges[cls == "leg"]
    if not len(e):
        return []
    z = lat.nodes[:, 2]
    up: dict[int, list[int]] = {}
    deg = np.bincount(e.ravel(), minlength=lat.n_nodes)
    for a, b in e:
        lo, hi = (a, b) if z[a] <= z[b] else (b, a)
        up.setdefault(int(lo), []).append(int(hi))
    feet = [n for n in np.flatnonzero(deg == 1) if n in up]
    chains = []
    for n in feet:
        chain, seen = [int(n)], {n}
        while n in up:
            n = max(up[n], key=lambda m: z[m])
            if n in seen:
                break
            seen.add(n)
            chain.append(int(n))
        chains.append(chain)
    return chains


def leg_walks(lat: Lattice) -> list[float]:
    """Height spans of the walks up the legs (:func:`leg_chains`): one per leg."""
    z = lat.nodes[:, 2]
    return [float(z[c[-1]] - z[c[0]]) for c in leg_chains(lat)]


#: a leg's points: within this distance of its axis (m); a leg is on its points in a height bin when their
#: median distance to the axis is within LEG_ON; bins of LEG_BIN metres
LEG_NEAR, LEG_ON, LEG_BIN = 0.6, 0.2, 0.5


def legs_on_points(lat: Lattice, points: np.ndarray, near: float = LEG_NEAR, on: float = LEG_ON,
                   bin_height: float = LEG_BIN) -> list[dict]:
    """For each leg (:func:`leg_chains`, longest four): ``seen`` -- the share of its height bins holding a point
    within ``near`` of its axis (the leg's points, and its braces' ends); ``on`` -- of those bins, the share
    where the nearest point is within ``on`` of the axis (the leg runs through its points, not beside them)."""
    out = []
    if not len(points):
        return out
    tree = cKDTree(points)
    chains = sorted(leg_chains(lat), key=lambda c: -(lat.nodes[c[-1], 2] - lat.nodes[c[0], 2]))[:4]
    for chain in chains:
        P = lat.nodes[chain]
        zs = np.arange(P[0, 2] + bin_height / 2, P[-1, 2], bin_height)
        if not len(zs):
            continue
        seen = good = 0
        for zc in zs:
            k = int(np.clip(np.searchsorted(P[:, 2], zc) - 1, 0, len(P) - 2))
            a, b = P[k], P[k + 1]
            f = (zc - a[2]) / max(b[2] - a[2], 1e-9)
            c = a + f * (b - a)
            u = (b - a) / max(np.linalg.norm(b - a), 1e-12)
            idx = tree.query_ball_point(c, near + bin_height)
            if not idx:
                continue
            rel = points[idx] - c
            t = rel @ u
            r = np.sqrt(np.maximum((rel * rel).sum(axis=1) - t * t, 0.0))
            sel = (np.abs(t) <= bin_height / 2) & (r <= near)
            if sel.any():
                seen += 1
                good += float(r[sel].min()) <= on
        out.append({"height_m": round(float(P[-1, 2] - P[0, 2]), 2), "seen": round(seen / len(zs), 3),
                    "on": round(good / max(seen, 1), 3)})
    return out


def cloud_checks(lat: Lattice, points: np.ndarray, far: float = 0.75, body_height: float | None = None,
                 line_direction=None) -> dict:
    """The checks that need no truth (see the module doc); ``points`` in the lattice's local frame."""
    out = {"members": lat.n_edges, "length_m": round(float(lat.edge_lengths().sum()), 2),
           "largest_part": round(largest_part(lat), 4)}
    pts, owner = _samples(lat)
    if len(pts) and len(points):
        d, _ = cKDTree(points).query(pts, distance_upper_bound=far)
        out["far_share"] = round(float((~np.isfinite(d)).mean()), 4)
    H = float(np.ptp(points[:, 2])) if body_height is None else float(body_height)
    cls = np.asarray(lat.edge_class, dtype=object)
    spans = sorted((round(sp / H, 4) if H > 0 else 0.0 for sp in leg_walks(lat)), reverse=True)[:4]
    out["legs"] = spans
    if line_direction is not None and lat.n_edges:
        ld = np.asarray(line_direction, dtype=np.float64)[:2]
        ld = ld / np.linalg.norm(ld)
        t = pts[:, :2] @ ld
        body = cls[owner] == "leg"
        if body.any():
            lo, hi = t[body].min(), t[body].max()
            beyond = (t < lo - 1.0) | (t > hi + 1.0)
            out["along_line_m"] = round(float(beyond.sum() * STEP), 2)
    return out


def _seg_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(len(p), len(a)) distances from points to segments."""
    ab = b - a
    t = np.clip(((p[:, None, :] - a[None]) * ab[None]).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12)[None], 0, 1)
    return np.linalg.norm(p[:, None, :] - (a[None] + t[..., None] * ab[None]), axis=-1)


def truth_checks(lat: Lattice, truth: Lattice, wires=None, tol: float = 0.75) -> dict:
    """The checks against a generated pylon's truth (see the module doc)."""
    shift = lat.offset - truth.offset  # lattice local -> truth local
    info = truth.meta["pylon"]
    H = float(info["body_height"] - info["foot"])
    cls = np.asarray(lat.edge_class, dtype=object)
    out = {}
    # legs: the true leg polylines (foot to top)
    legs_edges = np.flatnonzero(cls == "leg")
    leg_mid = 0.5 * (lat.nodes[lat.edges[legs_edges, 0]] + lat.nodes[lat.edges[legs_edges, 1]]) + shift
    spans = []
    for poly in info["legs"]:
        poly = np.asarray(poly)
        near = np.zeros(len(legs_edges), dtype=bool)
        if len(legs_edges):
            d = _seg_distance(leg_mid, poly[:-1], poly[1:]).min(axis=1)
            near = d <= tol
        spans.append(round(_chain_span(lat, legs_edges[near]) / H, 4))
    out["legs"] = spans
    # arms: the reach from the face to the tip along the arm covered by lattice arm members near its top
    # chords (the truth's arm members at the arm's height)
    pts, owner = _samples(lat, shift, cls == "arm")
    ux = np.asarray(info["arm_direction"])
    tcls = np.asarray(truth.edge_class, dtype=object)
    tz = truth.nodes[truth.edges, 2]
    arms = []
    for lev in info["arms"]:
        row = {"height": lev["height"], "sides": []}
        top = (tcls == "arm") & np.all(np.abs(tz - lev["height"]) < 0.05, axis=1)
        for side, tip in zip((1, -1), lev["tips"]):
            tip = np.asarray(tip)
            root = np.array([0.0, 0.0, lev["height"]]) + side * lev["root"] * ux
            reach = float(abs((tip - root) @ ux))
            mine = top & (side * (truth.nodes[truth.edges, :2].mean(axis=1) @ ux[:2]) > 0)
            if not len(pts) or not mine.any() or reach <= 0:
                row["sides"].append(0.0)
                continue
            a, b = truth.nodes[truth.edges[mine, 0]], truth.nodes[truth.edges[mine, 1]]
            d = np.min([_seg_distance(pts, a[k:k + 1], b[k:k + 1])[:, 0] for k in range(len(a))], axis=0)
            s = side * ((pts[d <= tol] - root) @ ux)
            s = s[(s >= 0) & (s <= reach)]
            covered = np.unique(np.floor(s / STEP)).size * STEP
            row["sides"].append(round(min(1.0, covered / reach), 4))
        arms.append(row)
    out["arms"] = arms
    # wires: lattice length along a conductor or earth wire, away from the pylon's members
    if wires:
        allpts, _ = _samples(lat, shift)
        tree_truth = cKDTree(sample_segments(truth.nodes[truth.edges[:, 0]], truth.nodes[truth.edges[:, 1]], STEP)[0])
        d_truth, _ = tree_truth.query(allpts)
        segs = [(np.asarray(w.points)[:-1], np.asarray(w.points)[1:]) for w in wires if w.kind != "insulator"]
        if segs and len(allpts):
            wp, _ = sample_segments(np.vstack([a for a, _ in segs]), np.vstack([b for _, b in segs]), STEP)
            d_wire, _ = cKDTree(wp).query(allpts)
            out["wire_m"] = round(float(((d_wire <= 0.5) & (d_truth > tol)).sum() * STEP), 2)
    # classes: of the true legs' (arms') length that lattice members cover within tol, the share covered by
    # members of that class
    allpts, owner_all = _samples(lat, shift)
    for name in ("leg", "arm"):
        sel = tcls == name
        out[f"{name}_class"] = None
        if not sel.any() or not len(allpts):
            continue
        tp, _ = sample_segments(truth.nodes[truth.edges[sel, 0]], truth.nodes[truth.edges[sel, 1]], STEP)
        d_any, _ = cKDTree(allpts).query(tp, distance_upper_bound=tol)
        own = cls[owner_all] == name
        d_own = cKDTree(allpts[own]).query(tp, distance_upper_bound=tol)[0] if own.any() else np.full(len(tp), np.inf)
        covered = np.isfinite(d_any)
        out[f"{name}_covered"] = round(float(covered.mean()), 4)
        out[f"{name}_class"] = round(float(np.isfinite(d_own[covered]).mean()), 4) if covered.any() else 0.0
    return out


def meets_targets(checks: dict, truth: dict | None = None) -> dict:
    """Each target of the issue, true or false: legs >= 0.8, arms >= 0.7, far <= 0.03, no wire member,
    largest part >= 0.95, leg and arm classes >= 0.9."""
    res = {"largest_part": checks.get("largest_part", 0) >= 0.95,
           "far": checks.get("far_share", 1.0) <= 0.03}
    if truth is None:
        res["legs"] = len(checks.get("legs", [])) == 4 and min(checks["legs"]) >= 0.8
        if "along_line_m" in checks:
            res["no_wire_member"] = checks["along_line_m"] <= 0.5
        return res
    res["legs"] = len(truth["legs"]) == 4 and min(truth["legs"]) >= 0.8
    res["arms"] = all(min(a["sides"]) >= 0.7 for a in truth["arms"])
    res["no_wire_member"] = truth.get("wire_m", 0.0) <= 0.5
    res["classes"] = (truth.get("leg_class") or 0) >= 0.9 and (truth.get("arm_class") or 0) >= 0.9
    return res
