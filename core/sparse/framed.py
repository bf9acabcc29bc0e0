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
classes.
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
#: consecutive leg members of the fit turning by less than this are one straight leg segment (degrees)
LEG_BEND = 3.0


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


def leg_segments(fit: Lattice) -> list[tuple[np.ndarray, np.ndarray]]:
    """The fit's legs as straight segments (start, end): each leg's chain of ``leg`` members, split where it
    bends by more than LEG_BEND (the knee, the top of the lower body)."""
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
        start = 0
        for i in range(1, len(chain) - 1):
            d0 = pts[i] - pts[start]
            d1 = pts[i + 1] - pts[i]
            if d0 @ d1 < cos_b * np.linalg.norm(d0) * np.linalg.norm(d1):
                out.append((pts[start], pts[i]))
                start = i
        out.append((pts[start], pts[-1]))
    return out


def leg_members(segments, pts: np.ndarray, tree, follow: float, tol: float, measured_share: float = 0.7):
    """A member per leg segment, refitted through its own points where they cover ``measured_share`` of it
    (``measured``; a leg through the corner where its points are, not the faces' corner), else along the
    fit (``template``); and the points within ``follow`` of each segment (N,) mask."""
    rows, origin = [], []
    near_any = np.zeros(len(pts), dtype=bool)
    for a, b in segments:
        d = b - a
        L = float(np.linalg.norm(d))
        if L < 1e-6:
            continue
        u = d / L
        c = 0.5 * (a + b)
        idx = np.unique(np.concatenate([np.asarray(i, dtype=np.int64) for i in
                                        tree.query_ball_point(a + np.outer(np.arange(0, L + FILL_STEP, FILL_STEP), u),
                                                              follow)])) if tree is not None else np.zeros(0, int)
        rel = pts[idx] - c
        t = rel @ u
        r2 = (rel * rel).sum(axis=1) - t * t
        idx = idx[(np.abs(t) <= 0.5 * L) & (r2 <= follow * follow)]
        near_any[idx] = True
        half = 0.5 * L
        cn, dn = c, u
        measured = False
        if len(idx) >= 4:
            test = c + np.outer(np.arange(-half, half + 1e-9, FILL_STEP), u)
            dist, _ = cKDTree(pts[idx]).query(test, distance_upper_bound=tol)
            if float(np.isfinite(dist).mean()) >= measured_share:
                p = pts[idx]
                m = p.mean(axis=0)
                _, _, vt = np.linalg.svd(p - m, full_matrices=False)
                v = vt[0] if vt[0] @ u >= 0 else -vt[0]
                if v @ u >= np.cos(np.radians(FOLLOW_ANGLE / 2)):
                    s0 = (np.array([a, b]) - m) @ v
                    cn, dn, half = m + 0.5 * (s0[0] + s0[1]) * v, v, 0.5 * float(s0[1] - s0[0])
                    measured = True
        rel = pts[idx] - cn
        t = rel @ dn
        across = (rel * rel).sum(axis=1) - t * t
        rows.append((cn, dn, -half, half, float(len(idx)), float(np.mean(t * t)) if len(idx) else half * half / 3,
                     float(np.mean(np.maximum(across, 0.0))) if len(idx) else tol * tol))
        origin.append("measured" if measured else "template")
    return _members(rows), origin, near_any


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


def framed_lattice(trace, fit: Lattice, pts: np.ndarray, offset, tol: float, clean_params) -> Lattice:
    """The traced members (:class:`~towerskel.core.clean.trace.Trace`) with the fit's legs (whole, each segment
    refitted through its points where they show it) and its arms where the traced members leave them out,
    built into one lattice (``meta["stage"] = "framed"``; ``edge_attrs["origin"]`` says which members the
    points show); ``clean_params``: resolved, as the traced lattice's."""
    from ..clean.clean import lattice_from_members

    cp = clean_params
    follow = max(2.0 * trace.tol, cp.merge_offset)
    tree = cKDTree(pts) if len(pts) else None
    legs, leg_origin, _ = leg_members(leg_segments(fit), pts, tree, follow, tol)
    traced = trace.members
    dup = along_legs(traced, legs, follow)
    kept = _subset(traced, ~dup)
    fill, fill_origin = frame_fill(fit, kept, pts, follow=follow, tol=tol,
                                   min_run=max(cp.min_member_length, trace.params.gap), grow=cp.joint_radius)
    members = concat(concat(legs, kept), fill)
    origin = leg_origin + ["measured"] * len(kept) + fill_origin
    keep = (members.tmax - members.tmin) >= cp.min_member_length
    report = {"traced_members": len(traced), "traced_along_legs": int(dup.sum()), "leg_segments": len(legs),
              "leg_segments_inferred": int(sum(o != "measured" for o in leg_origin)),
              "frame_members_added": len(fill), "frame_members_inferred": int(sum(o != "measured" for o in fill_origin))}
    classes = ["leg"] * len(legs) + [""] * (len(kept) + len(fill))
    return lattice_from_members(members, keep, cp, pts, offset, meta={"stage": "framed", "framed": report},
                                member_origin=origin, member_class=classes)


def _subset(m: Members, mask: np.ndarray) -> Members:
    def sub(x):
        return None if x is None else x[mask]

    return Members(piece_member=np.zeros(0, dtype=np.int64), centre=m.centre[mask], dir=m.dir[mask],
                   tmin=m.tmin[mask], tmax=m.tmax[mask], support=m.support[mask], along_var=sub(m.along_var),
                   across_var=sub(m.across_var))
