"""The fitted pylon's frame where the traced members leave it out: legs and arms, the rest from the points.

The members traced in the points (:mod:`towerskel.core.clean.trace`) are
member-true where the scan samples members along their length; where it
sees a leg in a few points (an airborne scan's steep members, a face turned
away from the flight line) they leave it out.  The structure fit
(:mod:`.fit`) has the pylon's frame -- four legs with their knee, the arms --
wherever its faces are.  The *framed* lattice is the traced members plus
the stretches of the fit's legs and arms that no traced member follows:

* every ``FILL_STEP`` along a frame member, a position is *followed* when a
  traced member within ``follow`` of it runs within ``FOLLOW_ANGLE`` of its
  direction;
* each run of positions not followed, at least ``min_run`` long, becomes a
  member along the frame member, grown by ``grow`` at both ends so that it
  meets the traced members at its ends;
* where the points within the evidence tolerance of that stretch cover
  ``MEASURED_SHARE`` of it, the member is refitted on them (a leg through its
  own points, not the face model's corner) and is *measured*; otherwise it
  keeps the fit's line and is *inferred*, origin ``template`` (placed by the
  fitted faces, :mod:`towerskel.core.evidence`).

The members are then built into one lattice as the traced ones are
(:func:`towerskel.core.clean.clean.lattice_from_members`): joints, pruning,
classes.  Once its parts are joined, :func:`braces_shown` adds the braces its
points show between its joints (:func:`towerskel.core.sparse.backed.find_braces`).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..clean.members import Members
from ..lattice import Lattice
from .support import sample_segments

#: frame members are tested every this many metres
FILL_STEP = 0.1
#: a traced member follows a frame member when it runs within this angle of it (degrees)
FOLLOW_ANGLE = 20.0
#: the classes of the fit whose stretches the traced members leave out are filled in
FILL_CLASSES = ("arm",)
#: consecutive leg members of the fit turning by less than this are one straight leg segment (degrees), and a
#: segment is at least LEG_SEGMENT long (m; a knee spread over a short piece is one bend)
LEG_BEND, LEG_SEGMENT = 3.0, 2.0
#: a leg segment is refitted on its points when at least this many lie near it, over this share of it
LEG_FIT_POINTS, LEG_FIT_SPAN = 6, 0.4


def _followed(A, B, members: Members, follow: float):
    """For positions every FILL_STEP along the frame members A[k] -> B[k]: (positions, owner, followed)."""
    pos, owner = sample_segments(A, B, FILL_STEP)
    if not len(members):
        return pos, owner, np.zeros(len(pos), dtype=bool)
    a = members.centre + members.tmin[:, None] * members.dir
    b = members.centre + members.tmax[:, None] * members.dir
    tp, town = sample_segments(a, b, follow / 2.0)
    d = B - A
    fd = d / np.maximum(np.linalg.norm(d, axis=1), 1e-12)[:, None]
    pairs = cKDTree(pos).query_ball_tree(cKDTree(tp), follow)
    cos_max = np.cos(np.radians(FOLLOW_ANGLE))
    followed = np.zeros(len(pos), dtype=bool)
    for i, hits in enumerate(pairs):
        if hits:
            m = town[np.asarray(hits)]
            followed[i] = bool((np.abs(members.dir[m] @ fd[owner[i]]) >= cos_max).any())
    return pos, owner, followed


def _runs(flags: np.ndarray):
    """(start, stop) index pairs of the runs of True in ``flags``."""
    f = np.r_[False, flags, False].astype(np.int8)
    d = np.diff(f)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def frame_fill(fit: Lattice, members: Members, pts: np.ndarray, follow: float, tol: float, min_run: float,
               grow: float, measured_share: float = 0.7) -> tuple[Members, list[str]]:
    """Members for the stretches of the fit's frame that no traced member follows, and their origins
    (``measured`` or ``template``); ``fit`` in the points' local frame."""
    cls = np.asarray(fit.edge_class, dtype=object)
    frame = np.flatnonzero(np.isin(cls, FILL_CLASSES))
    rows, origin = [], []
    if not len(frame):
        return _members(rows), origin
    A, B = fit.nodes[fit.edges[frame, 0]], fit.nodes[fit.edges[frame, 1]]
    pos, owner, followed = _followed(A, B, members, follow)
    tree = cKDTree(pts) if len(pts) else None
    for k in range(len(frame)):
        sel = np.flatnonzero(owner == k)
        if len(sel) < 2:
            continue
        d = B[k] - A[k]
        L = float(np.linalg.norm(d))
        u = d / max(L, 1e-12)
        for i0, i1 in _runs(~followed[sel]):
            t0 = float((pos[sel[i0]] - A[k]) @ u)
            t1 = float((pos[sel[i1 - 1]] - A[k]) @ u)
            if t1 - t0 < min_run:
                continue
            t0, t1 = max(t0 - grow, 0.0), min(t1 + grow, L)
            c, dd = A[k] + 0.5 * (t0 + t1) * u, u
            half = 0.5 * (t1 - t0)
            near = np.zeros(0, dtype=np.int64)
            if tree is not None:
                test = c + np.outer(np.arange(-half, half + 1e-9, FILL_STEP), u)
                dist, idx = tree.query(test, distance_upper_bound=tol)
                cover = float(np.isfinite(dist).mean())
                near = np.unique(idx[np.isfinite(dist)])
            else:
                cover = 0.0
            measured = cover >= measured_share and len(near) >= 4
            if measured:  # through its own points, in the fit's direction within FOLLOW_ANGLE
                p = pts[near]
                cn = p.mean(axis=0)
                _, _, vt = np.linalg.svd(p - cn, full_matrices=False)
                dn = vt[0] if vt[0] @ u >= 0 else -vt[0]
                if dn @ u >= np.cos(np.radians(FOLLOW_ANGLE)):
                    s = (np.array([c - half * u, c + half * u]) - cn) @ dn
                    c, dd, half = cn + 0.5 * (s[0] + s[1]) * dn, dn, 0.5 * float(s[1] - s[0])
            rel = pts[near] - c if len(near) else np.zeros((0, 3))
            t = rel @ dd
            across = (rel * rel).sum(axis=1) - t * t
            rows.append((c, dd, -half, half, float(len(near)),
                         float(np.mean(t * t)) if len(near) else half * half / 3.0,
                         float(np.mean(np.maximum(across, 0.0))) if len(near) else tol * tol))
            origin.append("measured" if measured else "template")
    return _members(rows), origin


def _members(rows) -> Members:
    if rows:
        C, D, T0, T1, N, AV, CV = (np.array(col) for col in zip(*rows))
    else:
        C = D = np.zeros((0, 3))
        T0 = T1 = N = AV = CV = np.zeros(0)
    return Members(piece_member=np.zeros(0, dtype=np.int64), centre=C.reshape(-1, 3), dir=D.reshape(-1, 3),
                   tmin=T0, tmax=T1, support=N, along_var=AV, across_var=CV)


def concat(a: Members, b: Members) -> Members:
    """The members of ``a`` then those of ``b``."""
    def cat(x, y):
        return np.concatenate([x, y]) if x is not None and y is not None else None

    return Members(piece_member=np.zeros(0, dtype=np.int64), centre=np.vstack([a.centre, b.centre]),
                   dir=np.vstack([a.dir, b.dir]), tmin=cat(a.tmin, b.tmin), tmax=cat(a.tmax, b.tmax),
                   support=cat(a.support, b.support), along_var=cat(a.along_var, b.along_var),
                   across_var=cat(a.across_var, b.across_var))


def leg_segments(fit: Lattice) -> list[list[tuple[np.ndarray, np.ndarray]]]:
    """The fit's legs, each as its straight segments (start, end) from the foot up: its chain of ``leg``
    members, split where it bends by more than LEG_BEND (the knee, the top of the lower body)."""
    cls = np.asarray(fit.edge_class, dtype=object)
    legs = np.flatnonzero(cls == "leg")
    if not len(legs):
        return []
    e = fit.edges[legs]
    z = fit.nodes[:, 2]
    up = {}  # each leg node's edge up the leg
    for a, b in e.tolist():
        lo, hi = (a, b) if z[a] <= z[b] else (b, a)
        up.setdefault(lo, hi)
    has_below = {hi for hi in up.values()}
    out = []
    cos_b = np.cos(np.radians(LEG_BEND))
    for foot in sorted(set(up) - has_below, key=lambda n: z[n]):
        chain = [foot]
        while chain[-1] in up and len(chain) <= len(legs):
            chain.append(up[chain[-1]])
        pts = fit.nodes[chain]
        start, leg = 0, []
        for i in range(1, len(chain) - 1):
            d0 = pts[i] - pts[start]
            d1 = pts[i + 1] - pts[i]
            if d0 @ d1 < cos_b * np.linalg.norm(d0) * np.linalg.norm(d1) and np.linalg.norm(d0) >= LEG_SEGMENT:
                leg.append((pts[start], pts[i]))
                start = i
        if leg and np.linalg.norm(pts[-1] - pts[start]) < LEG_SEGMENT:  # a short last piece joins the one below
            leg[-1] = (leg[-1][0], pts[-1])
        else:
            leg.append((pts[start], pts[-1]))
        out.append(leg)
    return out


def robust_line(p: np.ndarray, c: np.ndarray, u: np.ndarray, scale: float, iterations: int = 6):
    """The line through the points ``p`` by iteratively reweighted least squares (Tukey's biweight of the
    distance to the line, cut-off ``scale``), started from c + t u and kept within FOLLOW_ANGLE / 2 of u:
    (a point on it, its direction), or None when the points do not hold such a line."""
    m, v = c, u
    for _ in range(iterations):
        rel = p - m
        t = rel @ v
        r = np.sqrt(np.maximum((rel * rel).sum(axis=1) - t * t, 0.0))
        w = np.clip(1.0 - (r / scale) ** 2, 0.0, None) ** 2
        if w.sum() < 3:
            return None
        m = (w[:, None] * p).sum(axis=0) / w.sum()
        q = (p - m) * np.sqrt(w)[:, None]
        _, _, vt = np.linalg.svd(q, full_matrices=False)
        v = vt[0] if vt[0] @ u >= 0 else -vt[0]
        if v @ u < np.cos(np.radians(FOLLOW_ANGLE / 2)):
            return None
    return m, v


def _refit(a, b, pts, tree, follow):
    """(point, direction) of the leg segment a-b refitted through its points (:func:`robust_line`), or its own."""
    d = b - a
    L = float(np.linalg.norm(d))
    u = d / max(L, 1e-12)
    c = 0.5 * (a + b)
    if tree is None or L < 1e-6:
        return c, u
    found = tree.query_ball_point(a + np.outer(np.arange(0, L + FILL_STEP, FILL_STEP), u), follow)
    idx = np.unique(np.concatenate([np.asarray(i, dtype=np.int64) for i in found]))
    if len(idx) < LEG_FIT_POINTS:
        return c, u
    rel = pts[idx] - c
    t = rel @ u
    r2 = (rel * rel).sum(axis=1) - t * t
    sel = (np.abs(t) <= 0.5 * L) & (r2 <= follow * follow)
    if sel.sum() < LEG_FIT_POINTS or np.ptp(t[sel]) < LEG_FIT_SPAN * L:
        return c, u
    fitted = robust_line(pts[idx[sel]], c, u, follow)
    return fitted if fitted is not None else (c, u)


def _meet(c0, d0, c1, d1, fallback):
    """Where two consecutive leg lines come closest (the midpoint), else ``fallback`` when near parallel."""
    b = d0 @ d1
    den = 1.0 - b * b
    if den < 1e-8:
        return fallback
    w = c0 - c1
    s = (b * (d1 @ w) - d0 @ w) / den
    t = ((d1 @ w) - b * (d0 @ w)) / den
    return 0.5 * (c0 + s * d0 + c1 + t * d1)


#: an unseen leg segment is no corner when, at more than half of the heights along it, at least INSIDE_POINTS
#: points stand more than INSIDE_M beyond it, outward from the legs' centre (m), within INSIDE_SLICE of the height
INSIDE_M, INSIDE_POINTS, INSIDE_SLICE = 1.0, 3, 0.5


def inside_the_points(c: np.ndarray, d: np.ndarray, half: float, pts: np.ndarray, centre: np.ndarray) -> bool:
    """Whether the leg segment c +- half d runs inside the structure the points show: a corner has next to no
    point beyond it (outward from the legs' plan ``centre``) but at the arms' heights; a leg the fitted faces
    draw up through a cat-head's window or a wine-glass's V has the head's columns beyond it all along."""
    if not len(pts):
        return False
    hs = np.arange(-half + INSIDE_SLICE, half - INSIDE_SLICE + 1e-9, 2 * INSIDE_SLICE)
    if not len(hs):
        return False
    beyond = 0
    for h in hs:
        q = c + h * d
        out = q[:2] - centre[:2]
        n = np.linalg.norm(out)
        if n < 1e-6:
            continue
        out /= n
        sl = np.abs(pts[:, 2] - q[2]) <= INSIDE_SLICE
        far = ((pts[sl, :2] - q[:2]) @ out) > INSIDE_M
        beyond += int(far.sum() >= INSIDE_POINTS)
    return beyond > 0.5 * len(hs)


def leg_members(legs, pts: np.ndarray, tree, follow: float, tol: float, measured_share: float = 0.7,
                shown: np.ndarray | None = None):
    """A member per leg segment (``legs``: :func:`leg_segments`): refitted through its own points
    (:func:`robust_line`, when at least LEG_FIT_POINTS lie within ``follow`` of it over LEG_FIT_SPAN of its
    length: a leg through the corner where its points are, not the faces' corner), else along the fit;
    consecutive segments of a leg end at one point (their lines' closest approach), so a leg stays one
    chain; ``measured`` when points within ``tol`` cover ``measured_share`` of a segment, else inferred
    (``template``) -- or left out when it runs inside the structure the points show
    (:func:`inside_the_points`): a leg is drawn where the scan did not see it, never through empty space."""
    rows, origin = [], []
    ptree = tree
    ends = [p for leg in legs for seg in leg for p in seg]
    centre = np.mean(ends, axis=0) if ends else np.zeros(3)  # the legs' plan centre
    for leg in legs:
        lines = [_refit(a, b, pts, ptree, follow) for a, b in leg]
        ends = [leg[0][0]] + [_meet(*lines[i], *lines[i + 1], leg[i][1]) for i in range(len(leg) - 1)] + [leg[-1][1]]
        for i, (c, u) in enumerate(lines):
            s0 = (np.array([ends[i], ends[i + 1]]) - c) @ u
            p0, p1 = c + s0[0] * u, c + s0[1] * u
            if i > 0:
                p0 = ends[i]  # the shared knee itself, so the two members meet there
            if i < len(lines) - 1:
                p1 = ends[i + 1]
            d = p1 - p0
            L = float(np.linalg.norm(d))
            if L < 1e-6:
                continue
            dn, cn, half = d / L, 0.5 * (p0 + p1), 0.5 * L
            cover, near = 0.0, np.zeros(0, dtype=np.int64)
            if ptree is not None:
                test = cn + np.outer(np.arange(-half, half + 1e-9, FILL_STEP), dn)
                dist, idx = ptree.query(test, distance_upper_bound=tol)
                cover = float(np.isfinite(dist).mean())
                near = np.unique(idx[np.isfinite(dist)])
            if cover < measured_share and inside_the_points(cn, dn, half, pts if shown is None else shown, centre):
                continue  # no corner: the points stand beyond it (a cat-head's window, a wine-glass's V)
            rel = pts[near] - cn
            t = rel @ dn
            across = (rel * rel).sum(axis=1) - t * t
            rows.append((cn, dn, -half, half, float(len(near)), float(np.mean(t * t)) if len(near) else half * half / 3,
                         float(np.mean(np.maximum(across, 0.0))) if len(near) else tol * tol))
            origin.append("measured" if cover >= measured_share else "template")
    return _members(rows), origin


def along_legs(members: Members, legs: Members, follow: float) -> np.ndarray:
    """True for the members lying along a leg member: within FOLLOW_ANGLE of it, both ends within ``follow``
    of its line and within its extent (grown by ``follow``): the leg's own points traced again."""
    out = np.zeros(len(members), dtype=bool)
    if not len(members) or not len(legs):
        return out
    cos_f = np.cos(np.radians(FOLLOW_ANGLE))
    ends = [members.centre + t[:, None] * members.dir for t in (members.tmin, members.tmax)]
    for k in range(len(legs)):
        c, d = legs.centre[k], legs.dir[k]
        ok = np.abs(members.dir @ d) >= cos_f
        for e in ends:
            r = e - c
            t = r @ d
            dist = np.sqrt(np.maximum((r * r).sum(axis=1) - t * t, 0.0))
            ok &= (dist <= follow) & (t >= legs.tmin[k] - follow) & (t <= legs.tmax[k] + follow)
        out |= ok
    return out


def fit_braces(fit: Lattice, pts: np.ndarray, tol: float, members: Members, follow: float,
               measured_share: float = 0.7) -> Members:
    """The fit's braces (no leg, no arm) that the points support along ``measured_share`` of their length and
    that no traced member follows (:func:`_followed` over half their length): what the fit found in the
    points and the tracing missed (an airborne scan's horizontals, seen in a few points each)."""
    from ..evidence import member_evidence

    cls = np.asarray(fit.edge_class, dtype=object)
    cand = np.flatnonzero(~np.isin(cls, ("leg",) + FILL_CLASSES))
    if not len(cand) or not len(pts):
        return _members([])
    ev = member_evidence(fit, pts, tol)
    cand = cand[ev.support[cand] >= measured_share]
    if not len(cand):
        return _members([])
    A, B = fit.nodes[fit.edges[cand, 0]], fit.nodes[fit.edges[cand, 1]]
    _, owner, followed = _followed(A, B, members, follow)
    share = np.bincount(owner, weights=followed, minlength=len(cand)) / np.maximum(np.bincount(owner, minlength=len(cand)), 1)
    rows = []
    for k in np.flatnonzero(share < 0.5):
        a, b = A[k], B[k]
        L = float(np.linalg.norm(b - a))
        rows.append((0.5 * (a + b), (b - a) / max(L, 1e-12), -0.5 * L, 0.5 * L, float(ev.support_points[cand[k]]),
                     L * L / 12.0, tol * tol / 4.0))
    return _members(rows)


def framed_lattice(trace, fit: Lattice, pts: np.ndarray, offset, tol: float, clean_params,
                   structure: Lattice | None = None) -> Lattice:
    """The traced members (:class:`~towerskel.core.clean.trace.Trace`) with the fit's frame: its legs whole
    (each segment refitted through its points where they show it), its arms where the traced members leave them
    out and its braces that the points support and no traced member follows; built into one lattice
    (``meta["stage"] = "framed"``; ``edge_attrs["origin"]`` says which members the points show);
    ``clean_params``: resolved, as the traced lattice's; ``structure``: the traced lattice without its wire
    members (:mod:`.wire_members`), whose members say where the structure stands beyond an unseen leg
    (:func:`inside_the_points`; None: every point does)."""
    from ..clean.clean import NOT_LEG, lattice_from_members

    cp = clean_params
    follow = max(2.0 * trace.tol, cp.merge_offset)
    tree = cKDTree(pts) if len(pts) else None
    shown = pts
    if structure is not None and structure.n_edges:
        shown = sample_segments(structure.nodes[structure.edges[:, 0]], structure.nodes[structure.edges[:, 1]],
                                INSIDE_SLICE / 2)[0]
    legs, leg_origin = leg_members(leg_segments(fit), pts, tree, follow, tol, shown=shown)
    traced = trace.members
    dup = along_legs(traced, legs, follow)
    kept = _subset(traced, ~dup)
    fill, fill_origin = frame_fill(fit, kept, pts, follow=follow, tol=tol,
                                   min_run=max(cp.min_member_length, trace.params.gap), grow=cp.joint_radius)
    braces = fit_braces(fit, pts, tol, concat(kept, fill), follow, measured_share=0.0)  # the fit kept them on its points
    members = concat(concat(concat(legs, kept), fill), braces)
    origin = leg_origin + ["measured"] * len(kept) + fill_origin + ["measured"] * len(braces)
    keep = (members.tmax - members.tmin) >= cp.min_member_length
    report = {"traced_members": len(traced), "traced_along_legs": int(dup.sum()), "leg_segments": len(legs),
              "leg_segments_inferred": int(sum(o != "measured" for o in leg_origin)),
              "frame_members_added": len(fill), "frame_members_inferred": int(sum(o != "measured" for o in fill_origin)),
              "fit_braces_added": len(braces)}
    classes = ["leg"] * len(legs) + [NOT_LEG] * (len(kept) + len(fill) + len(braces))  # the fit's legs are the legs
    lat = lattice_from_members(members, keep, cp, pts, offset, meta={"stage": "framed", "framed": report},
                               member_origin=origin, member_class=classes)
    lat = weld(lat, WELD)
    lat, report["leg_gaps_closed"] = close_leg_gaps(lat, max(cp.max_gap, 2.0 * cp.joint_radius))
    return lat


def braces_shown(lat: Lattice, pts: np.ndarray, line_tol: float, spacing: float,
                 sampled_along: bool = False) -> Lattice:
    """The framed lattice with the braces its points show between its joints (:func:`.backed.find_braces`, as on
    the traced lattice: X crossings split at a joint); ``pts`` its local points, ``line_tol`` the trace's
    tolerance.  On a scan that samples its members along their length and shows more than the fitted pylon
    (``sampled_along``: :func:`.inferred.samples_along`, a UAV scan), first, as on the traced lattice
    (:func:`towerskel.core.sparse.member_true`), its joints are moved to where its members' points put them
    (:func:`.joints_fit.fit_joints`) and the braces traced in the points no member explains are carried to it
    (:func:`.free_lines.trace_free_braces`: a cross-arm's web diagonals and the waist's K-bracing, whose chords
    and legs the fitted frame draws without a joint for them, or a few decimetres off their points), the joints
    fitted again at the end.  Else its joints are not moved: its legs and arms are lines refitted through their
    own points already, and on an airborne scan's few points a joint pulled towards its braces' points takes
    the leg off its own (recall 0.008-0.04 lower on 7 of 23 generated airborne scans' framed lattices).
    ``meta["braces_shown"]`` says what was found."""
    from .backed import find_braces

    if lat is None or lat.n_edges == 0 or not (line_tol > 0 and spacing > 0):
        return lat
    report = {"tolerance_m": round(float(line_tol), 4)}
    if sampled_along:
        from .free_lines import trace_free_braces
        from .joints_fit import fit_joints

        lat, report["joints_moved"] = fit_joints(lat, pts, line_tol)
        lat, report["free_braces"] = trace_free_braces(lat, pts, line_tol, spacing)
    lat, report["braces_found"] = find_braces(lat, pts, line_tol, spacing)
    if sampled_along:
        lat, report["joints_moved_again"] = fit_joints(lat, pts, line_tol)
    lat.meta["braces_shown"] = report
    return lat


def close_leg_gaps(lat: Lattice, max_gap: float) -> tuple[Lattice, int]:
    """``lat`` with a ``leg`` member (origin ``bridge``) across each gap between the top of a leg member and the
    bottom of the next one up the same leg (no other leg member above it, at most ``max_gap`` apart, the gap
    within FOLLOW_ANGLE of both): the joints may split a leg where two of its segments run almost straight on."""
    cls = np.asarray(lat.edge_class, dtype=object)
    legs = np.flatnonzero(cls == "leg")
    if len(legs) < 2:
        return lat, 0
    z = lat.nodes[:, 2]
    e = lat.edges[legs]
    lo = np.where(z[e[:, 0]] <= z[e[:, 1]], e[:, 0], e[:, 1])
    hi = np.where(z[e[:, 0]] <= z[e[:, 1]], e[:, 1], e[:, 0])
    u = lat.nodes[hi] - lat.nodes[lo]
    u /= np.maximum(np.linalg.norm(u, axis=1), 1e-12)[:, None]
    tops = [k for k in range(len(legs)) if not np.any(lo == hi[k])]
    bottoms = [k for k in range(len(legs)) if not np.any(hi == lo[k])]
    cos_f = np.cos(np.radians(FOLLOW_ANGLE))
    new, used = [], set()
    for k in tops:
        best = None
        for j in bottoms:
            if j == k or j in used:
                continue
            g = lat.nodes[lo[j]] - lat.nodes[hi[k]]
            L = float(np.linalg.norm(g))
            if L < 1e-9 or L > max_gap or g[2] <= 0:
                continue
            g /= L
            if g @ u[k] >= cos_f and g @ u[j] >= cos_f and (best is None or L < best[0]):
                best = (L, j)
        if best is not None:
            used.add(best[1])
            new.append((int(hi[k]), int(lo[best[1]])))
    if not new:
        return lat, 0
    attrs = {n: np.concatenate([v, np.array(["bridge"] * len(new), dtype=object) if n == "origin"
                                else np.zeros(len(new), dtype=v.dtype)]) for n, v in lat.edge_attrs.items()}
    out = Lattice(nodes=lat.nodes, edges=np.vstack([lat.edges, np.array(new)]), offset=lat.offset,
                  node_points=lat.node_points, node_kind=lat.node_kind, edge_class=list(lat.edge_class) + ["leg"] * len(new),
                  meta=lat.meta, edge_attrs=attrs)
    return out, len(new)


#: nodes closer than this are one (m): consecutive leg segments end at one point, which the joints may
#: not have found when the two run nearly straight on
WELD = 0.01


def weld(lat: Lattice, radius: float) -> Lattice:
    """``lat`` with the nodes closer than ``radius`` merged into one (the first of each group); edges that
    become self-loops, or repeat another edge between the same two nodes, are dropped."""
    from ..components import component_labels

    if lat.n_nodes < 2:
        return lat
    pairs = cKDTree(lat.nodes).query_pairs(radius, output_type="ndarray")
    if not len(pairs):
        return lat
    lab = component_labels(lat.n_nodes, pairs)
    first = np.full(lab.max() + 1, -1)
    for i in range(lat.n_nodes - 1, -1, -1):
        first[lab[i]] = i
    to = first[lab]
    edges = to[lat.edges]
    keep = edges[:, 0] != edges[:, 1]
    key = np.sort(edges, axis=1)
    _, first_of = np.unique(key, axis=0, return_index=True)
    once = np.zeros(len(edges), dtype=bool)
    once[first_of] = True
    keep &= once  # two members welded onto the same two nodes are one
    out = Lattice(nodes=lat.nodes, edges=edges, offset=lat.offset, node_points=lat.node_points,
                  node_kind=lat.node_kind, edge_paths=[lat.nodes[e] for e in edges], edge_voxels=lat.edge_voxels,
                  edge_class=lat.edge_class, meta=lat.meta, edge_attrs=lat.edge_attrs)
    out = out.select_edges(keep)
    from ..lattice import NODE_END, NODE_JOINT

    out.node_kind = np.where(out.degree() >= 2, NODE_JOINT, NODE_END).astype(np.int8)
    return out


def _subset(m: Members, mask: np.ndarray) -> Members:
    def sub(x):
        return None if x is None else x[mask]

    return Members(piece_member=np.zeros(0, dtype=np.int64), centre=m.centre[mask], dir=m.dir[mask],
                   tmin=m.tmin[mask], tmax=m.tmax[mask], support=m.support[mask], along_var=sub(m.along_var),
                   across_var=sub(m.across_var))
