"""Legs filled in from the cloud where the skeleton lost them.

A leg wider than about three voxels (a box section, a wide angle: 16-21 cm
at r = 5 cm) does not thin to one line: the voxels of a hollow box are a
tube, those of a wide angle a bent plate, and their skeleton is a net of
short zig-zag pieces and small loops around the leg's surface (0.1-0.6 m
long, 10-60 degrees off the leg), several centimetres off its axis.  Such
pieces are dropped as junction fragments (shorter than
``min_member_length``), so the lattice lost whole panels of those legs
while the cloud shows them plainly, and with them the joints where the
braces meet them.

The legs are still found (:mod:`.legs`) from the stretches whose skeleton
was good, and the :class:`.legs.Legs` line tells where each leg goes across
the stretches between them.  :func:`fill_leg_gaps` looks at the cloud
there: along each stretch of a leg's height (between its lowest and highest
leg edges, and out to the other legs' foot and top) that no leg edge covers,
the cloud points within ``face_tolerance`` of the straight line between the
leg's nodes bounding it get a robust line fit; when the line runs along the
leg (within ``gap_angle`` of that straight line, passing within
``face_tolerance`` of both ends) and its points cover most of the stretch
(``leg_fill_coverage`` of it, in steps of ``leg_fill_step``), it becomes a
member of that leg, joined to the leg's members at both ends.  The lattice
is then built again with those members: the braces meeting the leg there
find their joints on it, and the short members lying along it (pieces of
its own skeleton, within ``face_tolerance`` of it and ``leg_angle`` of its
direction) are dropped.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .frame import TowerFrame, plan_basis
from .geometry import fit_lines_grouped, line_moments, unit
from .legs import Legs
from .members import Members

#: fewer inlier points than this give no line worth a member
_MIN_POINTS = 8


def _covered(intervals):
    """Union of height intervals ((k, 2)), sorted: list of [low, high]."""
    out = []
    for lo, hi in sorted(map(tuple, intervals)):
        if out and lo <= out[-1][1]:
            out[-1][1] = max(out[-1][1], hi)
        else:
            out.append([lo, hi])
    return out


def _to_xyz(a, h, plan):
    e1, e2 = plan_basis(a)
    return h * a + plan[0] * e1 + plan[1] * e2


def leg_gaps(nodes, edges, emem, classes, fr: TowerFrame, legs: Legs, p):
    """The stretches of each leg's height that no leg edge of it covers, at least ``min_member_length``
    long: ``(leg, x0, x1, member below, member above)``, x0 / x1 the 3-D ends (the nodes of the leg
    edges bounding the stretch; beyond the leg's lowest / highest edge, its line out to where two
    other legs reach, member -1: one leg strung up into the antennas on the top says nothing)."""
    cls = np.asarray(classes, dtype=object)
    leg_e = np.flatnonzero(cls == "leg")
    tol = p.face_tolerance
    h, P = fr.h, fr.P
    ha, hb = h[edges[leg_e, 0]], h[edges[leg_e, 1]]
    mine_of = [leg_e[(np.linalg.norm(P[edges[leg_e, 0]] - legs.at(i, ha), axis=1) <= tol)
                     & (np.linalg.norm(P[edges[leg_e, 1]] - legs.at(i, hb), axis=1) <= tol)] for i in range(legs.n)]
    ext = np.array([[h[edges[m]].min(), h[edges[m]].max()] if len(m) else [np.nan, np.nan] for m in mine_of])
    out = []
    for i, mine in enumerate(mine_of):
        others = np.delete(ext, i, axis=0)
        others = others[np.isfinite(others[:, 0])]
        if not len(mine) or len(others) < 2:
            continue
        h_range = (float(np.sort(others[:, 0])[1]), float(np.sort(others[:, 1])[-2]))
        lo_n = np.where(h[edges[mine, 0]] <= h[edges[mine, 1]], edges[mine, 0], edges[mine, 1])
        hi_n = np.where(h[edges[mine, 0]] <= h[edges[mine, 1]], edges[mine, 1], edges[mine, 0])
        spans = _covered(np.column_stack([h[lo_n], h[hi_n]]))
        # (height, node, member) of each covered run's ends
        bounds = []
        for lo, hi in spans:
            k_lo = int(np.flatnonzero(h[lo_n] == lo)[0])
            k_hi = int(np.flatnonzero(h[hi_n] == hi)[0])
            bounds.append(((lo, lo_n[k_lo], emem[mine[k_lo]]), (hi, hi_n[k_hi], emem[mine[k_hi]])))
        ends = [(None, bounds[0][0])] + [(bounds[k][1], bounds[k + 1][0]) for k in range(len(bounds) - 1)] \
            + [(bounds[-1][1], None)]
        for below, above in ends:
            h0 = below[0] if below else h_range[0]
            h1 = above[0] if above else h_range[1]
            if h1 - h0 < p.min_member_length:
                continue
            x0 = nodes[below[1]] if below else _to_xyz(fr.a, h0, legs.at(i, np.array([h0]))[0])
            x1 = nodes[above[1]] if above else _to_xyz(fr.a, h1, legs.at(i, np.array([h1]))[0])
            out.append((i, x0, x1, int(below[2]) if below else -1, int(above[2]) if above else -1))
    return out


def _fit_gap(xyz, fr: TowerFrame, x0, x1, p):
    """The leg's line across one stretch from the cloud, or None: (centre, direction, t0, t1,
    inliers, their weights' points)."""
    chord = x1 - x0
    L = float(np.linalg.norm(chord))
    if L <= 1e-9 or not len(xyz):
        return None
    u = chord / L
    r = xyz - x0
    t = r @ u
    sel = (t >= 0.0) & (t <= L)
    dist = np.linalg.norm(r[sel] - t[sel, None] * u, axis=1)
    pts = xyz[sel][dist <= p.face_tolerance]
    if len(pts) < _MIN_POINTS:
        return None
    lab = np.zeros(len(pts), dtype=np.int64)
    c, d, cnt, _, w = fit_lines_grouped(pts, lab, 1, p.fit_iterations, p.trim_factor, floor=0.5 * p.resolution,
                                        return_weights=True)
    c, d = c[0], d[0]
    if not (cnt[0] >= _MIN_POINTS and np.all(np.isfinite(d))):
        return None
    d = unit(d if d @ u >= 0 else -d)
    if float(d @ u) < np.cos(np.radians(p.gap_angle)):
        return None
    for x in (x0, x1):
        rx = x - c
        if np.sqrt(max(rx @ rx - (rx @ d) ** 2, 0.0)) > p.face_tolerance:
            return None
    t0, t1 = float((x0 - c) @ d), float((x1 - c) @ d)
    inl = pts[w > 0]
    ti = (inl - c) @ d
    step = p.leg_fill_step
    nb = max(int(np.ceil((t1 - t0) / step)), 1)
    k = np.floor((ti - t0) / (t1 - t0) * nb).astype(np.int64)
    k = k[(k >= 0) & (k < nb)]
    if len(np.unique(k)) < p.leg_fill_coverage * nb:
        return None
    return c, d, t0, t1, inl


def _append(members: Members, fits, resolution) -> Members:
    """``members`` with one member per fit appended."""
    c = np.array([f[0] for f in fits]); d = np.array([f[1] for f in fits])
    t0 = np.array([f[2] for f in fits]); t1 = np.array([f[3] for f in fits])
    pts = np.vstack([f[4] for f in fits])
    lab = np.repeat(np.arange(len(fits)), [len(f[4]) for f in fits])
    along, across = line_moments(pts, lab, len(fits), c, d)
    floor = (0.1 * resolution) ** 2  # as for every member (:func:`.members._fallback_moments`)
    cat = np.concatenate
    return replace(members, centre=np.vstack([members.centre, c]), dir=np.vstack([members.dir, d]),
                   tmin=cat([members.tmin, t0]), tmax=cat([members.tmax, t1]),
                   support=cat([members.support, np.array([float(len(f[4])) for f in fits])]),
                   along_var=None if members.along_var is None else cat([members.along_var, np.maximum(along, floor)]),
                   across_var=None if members.across_var is None else cat([members.across_var, np.maximum(across, floor)]))


def _along_new(members: Members, keep, new, p):
    """Kept members lying along a new leg member: within ``leg_angle`` of it, both ends within
    ``face_tolerance`` of its line and within its extent (plus ``joint_radius``)."""
    old = np.flatnonzero(keep)
    old = old[~np.isin(old, new)]
    drop = np.zeros(len(members), dtype=bool)
    if not len(old):
        return drop
    cos_l = np.cos(np.radians(p.leg_angle))
    a = members.centre[old] + members.tmin[old, None] * members.dir[old]
    b = members.centre[old] + members.tmax[old, None] * members.dir[old]
    for n in new:
        c, d = members.centre[n], members.dir[n]
        ok = np.abs(members.dir[old] @ d) >= cos_l
        for e in (a, b):
            r = e - c
            t = r @ d
            ok &= (np.sqrt(np.maximum((r * r).sum(axis=1) - t * t, 0.0)) <= p.face_tolerance) \
                & (t >= members.tmin[n] - p.joint_radius) & (t <= members.tmax[n] + p.joint_radius)
        drop[old[ok]] = True
    return drop


def _near_stretch(xyz, fr: TowerFrame, legs: Legs, i, x0, x1, p):
    """The points of ``xyz`` any line :func:`_fit_stretch` may try across this stretch can take: inside the box
    of its ends and of the leg's line at every height a split can reach, grown by ``face_tolerance`` (each
    line's points lie within that of it, and it within the box of its ends).  Cropped once per stretch, not
    once per try: on a whole airborne tile each try went through all 774 k points."""
    h0, h1 = float(x0 @ fr.a), float(x1 @ fr.a)
    depth = 0
    while depth < 16 and (h1 - h0) / 2 ** depth >= 2.0 * p.min_member_length:
        depth += 1
    hh = np.linspace(h0, h1, 2 ** depth + 1)
    plan = legs.at(i, hh)
    e1, e2 = plan_basis(fr.a)
    ends = np.vstack([x0, x1, hh[:, None] * fr.a + plan[:, :1] * e1 + plan[:, 1:2] * e2])
    lo, hi = ends.min(axis=0) - p.face_tolerance - 1e-9, ends.max(axis=0) + p.face_tolerance + 1e-9
    return xyz[np.all((xyz >= lo) & (xyz <= hi), axis=1)]


def _fit_stretch(xyz, fr: TowerFrame, legs: Legs, i, x0, x1, p, cropped: bool = False):
    """The leg's members across one stretch: one line from ``x0`` to ``x1`` when the cloud shows it
    (:func:`_fit_gap`), else the two halves, split at the leg's line halfway up, each in turn (a
    long stretch may hold a bend of the leg where it tapers, or a hole in the cloud), down to
    halves of ``min_member_length``.  Returns ``[(fit, start, end)]`` from ``x0`` upwards."""
    if not cropped:
        xyz = _near_stretch(xyz, fr, legs, i, x0, x1, p)
    f = _fit_gap(xyz, fr, x0, x1, p)
    if f is not None:
        return [(f, x0, x1)]
    h0, h1 = float(x0 @ fr.a), float(x1 @ fr.a)
    if h1 - h0 < 2.0 * p.min_member_length:
        return []
    hm = 0.5 * (h0 + h1)
    xm = _to_xyz(fr.a, hm, legs.at(i, np.array([hm]))[0])
    return _fit_stretch(xyz, fr, legs, i, x0, xm, p, True) + _fit_stretch(xyz, fr, legs, i, xm, x1, p, True)


def fill_leg_gaps(members: Members, keep, nodes, edges, emem, classes, detail, xyz, p):
    """Members for the stretches of legs the lattice lost and the cloud shows (module docstring).

    ``detail``: what :func:`.classify.classify_members` found (its ``detail`` dict).  Returns
    (members with the new ones appended, their keep mask, splices: (new member, end point,
    neighbour member) for :func:`splice`), or None when nothing is filled in."""
    legs, fr = detail.get("legs"), detail.get("frame")
    if legs is None or xyz is None or not len(xyz):
        return None
    fits, joins = [], []
    for i, x0, x1, m0, m1 in leg_gaps(nodes, edges, emem, classes, fr, legs, p):
        # each piece joins what it continues: the leg member below x0, the piece ending where it
        # starts, the leg member above x1
        prev, last = m0, x0
        for f, a, b in _fit_stretch(xyz, fr, legs, i, x0, x1, p):
            n = len(members) + len(fits)
            fits.append(f)
            joins += [(n, a, prev)] if prev >= 0 and a is last else []
            prev, last = n, b
        joins += [(prev, x1, m1)] if m1 >= 0 and prev >= len(members) and last is x1 else []
    if not fits:
        return None
    out = _append(members, fits, p.resolution)
    new = np.arange(len(members), len(out))
    keep = np.concatenate([keep, np.ones(len(fits), dtype=bool)])
    keep &= ~_along_new(out, keep, new, p)
    keep[new] = True
    return out, keep, [(n, x, m) for n, x, m in joins if keep[m]]


def splice(pos, sets, splices, p):
    """Join each new leg member to the leg member it continues at the end point given: into the
    joint of one of them there (within ``joint_radius``), else at a new joint at that point (two
    nearly collinear lines meet nowhere else)."""
    pos = [x for x in pos]
    sets = [set(s) for s in sets]
    R = p.joint_radius
    for n, x, m in splices:
        if any(n in s and m in s for s in sets):
            continue
        near = [j for j in range(len(pos)) if np.linalg.norm(pos[j] - x) <= R and (m in sets[j] or n in sets[j])]
        if near:
            j = min(near, key=lambda j: float(np.linalg.norm(pos[j] - x)))
            sets[j].update((n, m))
        else:
            pos.append(np.asarray(x, dtype=np.float64))
            sets.append({n, m})
    return np.array(pos).reshape(-1, 3), sets
