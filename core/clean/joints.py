"""Joints where members meet (the least-squares intersection of their lines, each
weighted by how well it is known there; two members crossing each other at the midpoint
of their closest approach) and the output lattice of straight members between joints."""

from __future__ import annotations

import numpy as np
from ..spatial import cKDTree

from .chains import components
from .geometry import close_segment_pairs, intersect_lines, point_line_distance
from .members import Members
from .params import SPARSE_RESOLUTION


def line_tol(params) -> float:
    """How far a member's line may pass from its joint (m): the lateral merge tolerance."""
    return params.merge_offset


#: passes of the weighted intersection (each re-weights the lines at the last estimate)
WEIGHT_PASSES = 2
#: the least standard deviation of a member line's position, as a share of the resolution: how far
#: a member's axis may stand off its fitted straight line whatever its points (a bow, a joint's
#: eccentricity, a bend fitted as one line), so no line outweighs the others by its points alone
LINE_FLOOR_SHARE = 0.1
#: members crossing each other (see :func:`crossing_tol`) meet where their lines pass within this
#: many line tolerances at most, whatever their spread: a member fitted on a blob has a wide spread,
#: not a wide section
CROSSING_TOL_CAP = 2.0


def crossings_by_width(params) -> bool:
    """Whether members crossing each other meet within their widths and at the midpoint of their lines
    (:func:`crossing_tol`, :func:`crossing_lines`): on a dense cloud, where a voxel stands for part of a
    member's width (``resolution`` up to :data:`.params.SPARSE_RESOLUTION`); on a sparse one the line
    tolerance already spans the holes between the points, far more than a member's width."""
    return params.resolution <= SPARSE_RESOLUTION


def crossing_tol(members: Members, i: np.ndarray, j: np.ndarray, params) -> np.ndarray:
    """How far apart the lines of members ``i`` and ``j`` (arrays) may pass where they cross each other.

    Crossing members are bolted where their sections touch: the two diagonals of an X panel,
    angles bolted back to back, have axes 3-10 cm apart out of the face plane (a quarter of
    each one's width plus the packing between their flanges), more than the line tolerance
    (2 voxels) where the angles are wide for the voxel.  Their lines may pass within half the
    sum of their widths, a width being twice the RMS distance of a member's points from its
    line (0.91 x the width of an angle, 1 x a tube's), the narrower one's taken for both (a
    member fitted on a blob, or on the wide box of points a leg stretch is filled in from,
    has a wide spread, not a wide section); never less than the line tolerance nor more
    than :data:`CROSSING_TOL_CAP` times it.
    """
    base = line_tol(params)
    if members.across_var is None:
        return np.full(len(i), base)
    w = 2.0 * np.sqrt(np.nan_to_num(np.minimum(members.across_var[i], members.across_var[j])))
    return np.clip(w, base, CROSSING_TOL_CAP * base)


def runs_through(members: Members, ms, x: np.ndarray, margin: float) -> np.ndarray:
    """Whether each member of ``ms`` runs on through the point of its line nearest ``x``, by at
    least ``margin`` on both sides (the members that cross there; the others end there)."""
    ms = np.asarray(ms)
    t = ((np.asarray(x) - members.centre[ms]) * members.dir[ms]).sum(axis=1)
    return (t >= members.tmin[ms] + margin) & (t <= members.tmax[ms] - margin)


def crossing_lines(members: Members, ms, x: np.ndarray, params, floor: float = 0.0):
    """The lines of the members of ``ms`` that cross each other at ``x``, or None.

    A crossing line is a member running on through ``x`` (:func:`runs_through`, by
    ``min_member_length`` on both sides: a member, not a fragment of the joint's
    skeleton), or a diagonal cut at the crossing -- by its design, or by the skeleton,
    whose junctions where wide members cross lie off the crossing, so that each half ends
    short of it, fitted on part of its points and bent towards the junction: two members
    ending there from opposite sides, within twice ``merge_angle`` of each other, one of them
    within ``merge_angle`` of the chord between their centroids and the other's centroid within
    ``merge_offset`` of its line (a half fitted on a bent stretch is off in direction, not in its
    centroid; a member crossing at a shallow angle is off in both), are one straight line, the
    chord (known at ``x`` from both centroids: far better than either half extrapolated to
    it).  None when fewer than two such lines cross at more than twice ``merge_angle``.

    Returns ``(groups, centres, dirs, variances)``: the positions in ``ms`` of each line's
    members, a point and direction of each line and the variance of its position at ``x``.
    """
    ms = np.asarray(ms)
    c, d = members.centre[ms], members.dir[ms]
    th = runs_through(members, ms, x, params.min_member_length)
    groups = [(int(k),) for k in np.flatnonzero(th)]
    cos_m = np.cos(np.radians(params.merge_angle))
    cos_2m = np.cos(np.radians(2.0 * params.merge_angle))
    ends = np.flatnonzero(~th)
    cands = []
    for ia, a in enumerate(ends):
        for b in ends[ia + 1:]:
            if abs(float(d[a] @ d[b])) < cos_2m or float((c[a] - x) @ d[a]) * float((c[b] - x) @ d[a]) >= 0:
                continue
            u = c[b] - c[a]
            u = u / max(float(np.linalg.norm(u)), 1e-12)
            fa, fb = abs(float(u @ d[a])), abs(float(u @ d[b]))
            good, other = (a, b) if fa >= fb else (b, a)
            if max(fa, fb) >= cos_m and \
                    point_line_distance(c[other], c[good], d[good]) <= params.merge_offset:
                cands.append((-max(fa, fb), -min(fa, fb), int(a), int(b)))
    used = set()
    for _, _, a, b in sorted(cands):
        if a not in used and b not in used:
            used.update((a, b))
            groups.append((a, b))
    if len(groups) < 2:
        return None
    var_c = members.line_variance(ms, c)  # each line's variance at its own centroid
    if var_c is None:
        return None
    var_c = var_c + floor * floor
    var_x = members.line_variance(ms, x) + floor * floor
    centres, dirs, var = [], [], []
    for g in groups:
        if len(g) == 1:
            centres.append(c[g[0]]); dirs.append(d[g[0]]); var.append(var_x[g[0]])
            continue
        a, b = g
        u = c[b] - c[a]
        L = max(float(np.linalg.norm(u)), 1e-12)
        f = float((x - c[a]) @ u) / (L * L)
        centres.append(c[a]); dirs.append(u / L); var.append((1 - f) ** 2 * var_c[a] + f * f * var_c[b])
    dirs = np.array(dirs)
    if not (np.abs(dirs @ dirs.T) < cos_2m).any():
        return None
    return groups, np.array(centres), dirs, np.array(var)


def joint_point(members: Members, ms, prior, floor: float = 0.0, params=None) -> np.ndarray:
    """Where the member lines ``ms`` meet: their least-squares intersection, each line weighted
    by the inverse variance of its position at the joint (:meth:`.Members.line_variance`,
    plus ``floor`` squared: no line is known better than that).

    An equal-weight intersection lets a poorly known line pull the joint as hard as a
    well-known one: a short member (the bent end of a diagonal's skeleton at an X crossing,
    fitted on points of both diagonals) or a fragment extended far beyond its points
    (over a gap) passes several centimetres off the joint.  Weighted, such a line counts
    for what it knows.  The weights are those at the equal-weight intersection, then at
    the weighted one.

    With ``params`` (the resolved clean parameters), where members cross each other
    (:func:`crossing_lines`: members running on through the joint, diagonals cut there as
    one line through both halves) the crossing lines share one weight, the geometric mean
    of theirs: crossing members meet at the midpoint of their lines' closest approach, not
    on the better-known one (two diagonals bolted back to back pass each other 3-10 cm
    apart; the joint is between them); the other members keep their own weights.  A
    crossing point farther than ``joint_radius`` from the weighted intersection is not
    taken (lines taken for a crossing that are not one); the weighted one is.
    """
    c, d = members.centre[ms], members.dir[ms]
    x = intersect_lines(c, d, prior)
    weighted = x
    for _ in range(WEIGHT_PASSES):
        var = members.line_variance(ms, x)
        if var is None:
            break
        var = var + floor * floor
        weighted = intersect_lines(c, d, prior, line_weights=1.0 / var)
        cross = crossing_lines(members, ms, x, params, floor) if params is not None else None
        if cross is None:
            x = weighted
            continue
        groups, gc, gd, gv = cross
        rest = np.setdiff1d(np.arange(len(ms)), [k for g in groups for k in g])
        gv = np.full(len(gv), np.exp(np.mean(np.log(gv))))
        x = intersect_lines(np.vstack([gc, c[rest]]), np.vstack([gd, d[rest]]), prior,
                            line_weights=1.0 / np.r_[gv, var[rest]])
    if params is not None and float(np.linalg.norm(x - weighted)) > params.joint_radius:
        return weighted  # the crossing's lines are not what they seemed: the weighted intersection
    return x


def _solve_joint(members: Members, mset, prior, params):
    """Which member lines of ``mset`` meet at one joint, and where (:func:`joint_point`).

    Which: the lines within the line tolerance of their equal-weight intersection, the
    farthest dropped while one is beyond it (the members a joint joins do not depend on
    the weights: a short member whose line is poor still ends there).  Where: the
    weighted intersection of those lines.
    """
    radius = line_tol(params)
    ms = sorted(mset)
    while len(ms) >= 2:
        x = intersect_lines(members.centre[ms], members.dir[ms], prior)
        d = point_line_distance(x, members.centre[ms], members.dir[ms])
        k = int(np.argmax(d))
        if d[k] <= radius:
            return joint_point(members, ms, prior, LINE_FLOOR_SHARE * params.resolution,
                               params if crossings_by_width(params) else None), set(ms)
        del ms[k]
    return None, set(ms)


def _merge_close(members, pos, sets, R, params):
    roots = components(len(pos), cKDTree(pos).query_pairs(R, output_type="ndarray"))
    out_pos, out_sets = [], []
    for r in np.unique(roots):
        idx = np.flatnonzero(roots == r)
        if len(idx) == 1:
            out_pos.append(pos[idx[0]]); out_sets.append(sets[idx[0]])
            continue
        ms = set().union(*[sets[i] for i in idx])
        x, keep = _solve_joint(members, ms, pos[idx].mean(axis=0), params)
        if x is None:
            x, keep = pos[idx].mean(axis=0), ms
        out_pos.append(x); out_sets.append(keep)
    return np.array(out_pos).reshape(-1, 3), out_sets


def _ends(members: Members, idx: np.ndarray, extend: float = 0.0):
    """The two ends of members ``idx``, each segment grown by ``extend`` beyond both ends."""
    c, d = members.centre[idx], members.dir[idx]
    return c + (members.tmin[idx] - extend)[:, None] * d, c + (members.tmax[idx] + extend)[:, None] * d


def drop_duplicates(members: Members, keep: np.ndarray, params) -> np.ndarray:
    """Members that lie along a longer member (a second skeleton branch of the same bar).

    The shorter of two members at less than twice ``merge_angle`` is a duplicate when both its
    ends lie within ``merge_offset`` + resolution of the longer one's line, no farther than
    ``joint_radius`` beyond its ends.  Such a pair comes within that distance (an end of the
    short one is that close to the long one grown by ``joint_radius``): the pairs to test come
    from :func:`close_segment_pairs`, never from all pairs of members.
    """
    keep = keep.copy()
    idx = np.flatnonzero(keep)
    if len(idx) < 2:
        return keep
    c, d = members.centre[idx], members.dir[idx]
    lo, hi = members.tmin[idx], members.tmax[idx]
    L = hi - lo
    a = c + lo[:, None] * d
    b = c + hi[:, None] * d
    tol = params.merge_offset + params.resolution
    iu, ju = close_segment_pairs(*_ends(members, idx, params.joint_radius), tol, what="members")
    par = np.abs((d[iu] * d[ju]).sum(axis=1)) > np.cos(np.radians(2 * params.merge_angle))
    iu, ju = iu[par], ju[par]
    # long = the longer of the pair, short = the other
    swap = L[iu] < L[ju]
    lg = np.where(swap, ju, iu)
    sh = np.where(swap, iu, ju)
    out = np.zeros(len(idx), dtype=bool)
    for end in (a, b):
        r = end[sh] - c[lg]
        t = (r * d[lg]).sum(axis=1)
        dist = np.sqrt(np.maximum((r * r).sum(axis=1) - t * t, 0))
        ok = (dist <= tol) & (t >= lo[lg] - params.joint_radius) & (t <= hi[lg] + params.joint_radius)
        if end is a:
            inside = ok
        else:
            inside &= ok
    out[sh[inside]] = True
    keep[idx[out]] = False
    return keep


def absorb_fragments(members: Members, keep: np.ndarray, params) -> int:
    """Extend kept members over the short fragments that continue them across a gap.

    A dropped fragment (shorter than ``min_member_length``) whose two ends lie
    within ``merge_offset`` of a kept member's line, at less than ``gap_angle``
    to it and no farther than ``max_gap`` beyond its end, is a piece of that
    member seen through a thin stretch of cloud: the member's extent grows to
    cover it.  Returns the number of fragments absorbed.

    Such a fragment comes within ``merge_offset`` of the kept member grown by
    ``max(max_gap, joint_radius)`` at both ends (its nearer end projects
    between ``tmin - joint_radius`` and ``tmax + max_gap``, or the mirror of it):
    the (fragment, member) pairs to test come from :func:`close_segment_pairs`.
    """
    frag = np.flatnonzero(~keep & ((members.tmax - members.tmin) >= 2 * params.resolution) & (members.support >= 10))
    kept = np.flatnonzero(keep)
    if len(frag) == 0 or len(kept) == 0:
        return 0
    tol = params.merge_offset
    R = params.joint_radius
    fi, ki = close_segment_pairs(*_ends(members, frag), tol, *_ends(members, kept, max(params.max_gap, R)),
                                 what="fragments and members")
    if len(fi) == 0:
        return 0
    fd = members.dir[frag[fi]]
    c, d = members.centre[kept[ki]], members.dir[kept[ki]]
    cos_g = np.cos(np.radians(params.gap_angle))
    ok = np.abs((fd * d).sum(axis=1)) > cos_g
    ts = []
    for tf in (members.tmin, members.tmax):
        e = members.centre[frag[fi]] + tf[frag[fi], None] * fd
        r = e - c
        t = (r * d).sum(axis=1)
        dist = np.sqrt(np.maximum((r * r).sum(axis=1) - t * t, 0))
        ok &= dist <= tol
        ts.append(t)
    lo_t, hi_t = np.minimum(ts[0], ts[1]), np.maximum(ts[0], ts[1])
    mlo, mhi = members.tmin[kept[ki]], members.tmax[kept[ki]]
    # wholly beyond one end of the member, its nearer end within max_gap of it
    above = (lo_t >= mhi - R) & (lo_t <= mhi + params.max_gap)
    below = (hi_t <= mlo + R) & (hi_t >= mlo - params.max_gap)
    ok &= above | below
    gap = np.where(above, lo_t - mhi, mlo - hi_t)
    sel = np.flatnonzero(ok)
    if len(sel) == 0:
        return 0
    # one member per fragment: the nearest end (the lowest member on a tie)
    sel = sel[np.lexsort((ki[sel], gap[sel], fi[sel]))]
    sel = sel[np.r_[True, fi[sel][1:] != fi[sel][:-1]]]
    m = kept[ki[sel]]
    np.minimum.at(members.tmin, m, lo_t[sel])
    np.maximum.at(members.tmax, m, hi_t[sel])
    return len(sel)


def pair_candidates(members: Members, keep: np.ndarray, params):
    """Pairs of member lines that come within the joint tolerance near both members.

    Returns (i, j, point) arrays: member indices and the midpoint of their
    closest approach, for pairs at more than 2 degrees to each other whose
    closest points lie on both members (extended by ``max_gap`` at the ends),
    in the order of the member pairs (i < j, by i then j).  On a dense cloud
    (:func:`crossings_by_width`) pairs at more than twice ``merge_angle`` (members
    crossing each other, not one member's two branches) count within
    :func:`crossing_tol`: where their sections touch, though their lines pass
    farther apart than the line tolerance (the diagonals of an X bolted back to
    back; each may run on through the crossing or end at it, a half of a
    diagonal the skeleton cut there).

    Both closest points lie on the members grown by that extension and are
    within :data:`CROSSING_TOL_CAP` line tolerances of each other, so every such
    pair is among those :func:`close_segment_pairs` returns for the grown
    members: a KD-tree over points along them, never all pairs of members.
    """
    idx = np.flatnonzero(keep)
    if len(idx) < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3))
    c, d = members.centre[idx], members.dir[idx]
    lo, hi = members.tmin[idx], members.tmax[idx]
    G = params.max_gap if params.bridge_gaps else params.joint_radius
    by_width = crossings_by_width(params) and members.across_var is not None
    reach = CROSSING_TOL_CAP * line_tol(params) if by_width else line_tol(params)
    iu, ju = close_segment_pairs(*_ends(members, idx, G), reach, what="members")
    # the bounding spheres of the extended segments overlap (the old pre-filter of all pairs, kept:
    # it decides for a merge_offset above twice the joint radius)
    mid = c + (0.5 * (lo + hi))[:, None] * d
    rad = 0.5 * (hi - lo) + params.max_gap + params.joint_radius
    close = np.linalg.norm(mid[iu] - mid[ju], axis=1) <= rad[iu] + rad[ju]
    iu, ju = iu[close], ju[close]
    b = (d[iu] * d[ju]).sum(axis=1)
    den = 1.0 - b * b
    ok = den > np.sin(np.radians(2.0)) ** 2
    iu, ju, b, den = iu[ok], ju[ok], b[ok], den[ok]
    w = c[iu] - c[ju]
    dd = (d[iu] * w).sum(axis=1)
    e = (d[ju] * w).sum(axis=1)
    t1 = (b * e - dd) / den
    t2 = (e - b * dd) / den
    p1 = c[iu] + t1[:, None] * d[iu]
    p2 = c[ju] + t2[:, None] * d[ju]
    gap = np.linalg.norm(p1 - p2, axis=1)
    on1 = (t1 >= lo[iu] - G) & (t1 <= hi[iu] + G)
    on2 = (t2 >= lo[ju] - G) & (t2 <= hi[ju] + G)
    sel = (gap <= line_tol(params)) & on1 & on2
    cross = ~sel & (den > np.sin(np.radians(2.0 * params.merge_angle)) ** 2) & on1 & on2 & by_width
    if cross.any():
        k = np.flatnonzero(cross)
        cross[k] = gap[k] <= crossing_tol(members, idx[iu[k]], idx[ju[k]], params)
        sel |= cross
    return idx[iu[sel]], idx[ju[sel]], 0.5 * (p1[sel] + p2[sel])


def find_joints(members: Members, keep: np.ndarray, params):
    """Joints where the kept members' lines meet: (positions (J,3), member sets)."""
    I, Jm, pts = pair_candidates(members, keep, params)
    R = params.joint_radius
    if len(pts) == 0:
        return np.zeros((0, 3)), []
    roots = components(len(pts), cKDTree(pts).query_pairs(R, output_type="ndarray"))
    order = np.argsort(roots, kind="stable")
    bounds = np.flatnonzero(np.diff(roots[order])) + 1
    pos, sets = [], []
    for sel in np.split(order, bounds):
        ms = set(I[sel].tolist()) | set(Jm[sel].tolist())
        prior = pts[sel].mean(axis=0)
        if params.place_joints:
            x, keep_ms = _solve_joint(members, ms, prior, params)
            if x is None:
                continue
        else:
            x, keep_ms = prior, ms
        pos.append(x); sets.append(keep_ms)
    pos = np.array(pos).reshape(-1, 3)
    if len(pos) > 1:
        pos, sets = _merge_close(members, pos, sets, R, params)
    return pos, sets


def trim_extensions(members: Members, pos: np.ndarray, sets: list, params):
    """A member reaches past its end to the first joint only, and not at all when a joint
    is already at its end; joints left with fewer than two members disappear."""
    R = params.joint_radius
    on_member = [[] for _ in range(len(members))]
    for j, s in enumerate(sets):
        for m in s:
            on_member[m].append((float((pos[j] - members.centre[m]) @ members.dir[m]), j))
    sets = [set(s) for s in sets]
    changed = set()
    for m, lst in enumerate(on_member):
        if not lst:
            continue
        lo, hi = members.tmin[m], members.tmax[m]
        for sgn, end in ((1.0, hi), (-1.0, lo)):
            beyond = sorted((sgn * (t - end), j) for t, j in lst if sgn * (t - end) > R)
            at_end = any(abs(t - end) <= R for t, _ in lst)
            drop = beyond if at_end else beyond[1:]
            for _, j in drop:
                sets[j].discard(m)
                changed.add(j)
    out_pos, out_sets = [], []
    for j, s in enumerate(sets):
        if len(s) < 2:
            continue
        x = pos[j]
        if j in changed and params.place_joints:
            x2, keep = _solve_joint(members, s, pos[j], params)
            if x2 is None:
                continue
            x, s = x2, keep
        out_pos.append(x); out_sets.append(s)
    return np.array(out_pos).reshape(-1, 3), out_sets


def build_edges(members: Members, keep: np.ndarray, pos: np.ndarray, sets: list, params):
    """Nodes and straight edges: every kept member runs from joint to joint along its line.

    A member's stretch beyond its last joint stays (with an end node) when it
    is longer than the spur length (or than the joint radius with spur removal off).
    Returns (nodes (N,3), is_joint (N,), edges (K,2), edge_member (K,)).
    """
    nodes = [p for p in pos]
    is_joint = [True] * len(nodes)
    on_member = [[] for _ in range(len(members))]
    for j, s in enumerate(sets):
        for m in s:
            on_member[m].append((float((pos[j] - members.centre[m]) @ members.dir[m]), j))
    edges, emem, seen = [], [], set()
    overhang = params.spur_length if params.remove_spurs else params.joint_radius
    for m in np.flatnonzero(keep):
        lst = sorted(on_member[m])
        tmin, tmax = members.tmin[m], members.tmax[m]
        seq = [j for _, j in lst]
        if not lst:
            seq = [len(nodes), len(nodes) + 1]
            nodes += [members.point(m, tmin), members.point(m, tmax)]
            is_joint += [False, False]
        else:
            if lst[0][0] - tmin > overhang:
                nodes.append(members.point(m, tmin)); is_joint.append(False)
                seq.insert(0, len(nodes) - 1)
            if tmax - lst[-1][0] > overhang:
                nodes.append(members.point(m, tmax)); is_joint.append(False)
                seq.append(len(nodes) - 1)
        for a, b in zip(seq[:-1], seq[1:]):
            if a == b:
                continue
            key = (min(a, b), max(a, b))
            if key in seen:
                continue
            seen.add(key)
            edges.append((a, b)); emem.append(int(m))
    return (np.array(nodes).reshape(-1, 3), np.array(is_joint, dtype=bool),
            np.array(edges, dtype=np.int64).reshape(-1, 2), np.array(emem, dtype=np.int64))


def dissolve_straight(nodes, edges, emem, angle, max_offset):
    """Join the two edges at a node of degree 2 that continue within ``angle`` degrees
    and pass within ``max_offset`` of the node."""
    edges = [tuple(e) for e in edges]
    emem = list(emem)
    alive = [True] * len(edges)
    inc = {}
    for k, (a, b) in enumerate(edges):
        inc.setdefault(a, []).append(k)
        inc.setdefault(b, []).append(k)
    cos_a = np.cos(np.radians(angle))
    joined = 0
    for n in list(inc):
        ks = [k for k in inc[n] if alive[k]]
        if len(ks) != 2:
            continue
        k1, k2 = ks
        o1 = edges[k1][0] if edges[k1][1] == n else edges[k1][1]
        o2 = edges[k2][0] if edges[k2][1] == n else edges[k2][1]
        if o1 == o2:
            continue
        u, v = nodes[n] - nodes[o1], nodes[o2] - nodes[n]
        nu, nv = np.linalg.norm(u), np.linalg.norm(v)
        if nu == 0 or nv == 0 or float(u @ v) / (nu * nv) < cos_a:
            continue
        w = nodes[o2] - nodes[o1]
        off = np.linalg.norm(np.cross(nodes[n] - nodes[o1], w)) / max(np.linalg.norm(w), 1e-12)
        if off > max_offset:
            continue
        alive[k1] = alive[k2] = False
        edges.append((o1, o2))
        emem.append(emem[k1] if nu >= nv else emem[k2])
        alive.append(True)
        k = len(edges) - 1
        inc[o1] = [x for x in inc[o1] if x != k1] + [k]
        inc[o2] = [x for x in inc[o2] if x != k2] + [k]
        inc[n] = []
        joined += 1
    E = np.array([e for e, ok in zip(edges, alive) if ok], dtype=np.int64).reshape(-1, 2)
    M = np.array([m for m, ok in zip(emem, alive) if ok], dtype=np.int64)
    return E, M, joined


def prune(nodes, edges, emem, spur_length, min_component_length, remove_spurs=True):
    """Remove dangling edges shorter than ``spur_length`` and small components; renumber."""
    alive = np.ones(len(edges), dtype=bool)
    L = np.linalg.norm(nodes[edges[:, 1]] - nodes[edges[:, 0]], axis=1) if len(edges) else np.zeros(0)
    removed = 0
    if remove_spurs:
        changed = True
        while changed:
            changed = False
            deg = np.bincount(edges[alive].ravel(), minlength=len(nodes))
            dangling = alive & (L < spur_length) & ((deg[edges[:, 0]] == 1) ^ (deg[edges[:, 1]] == 1))
            if dangling.any():
                alive &= ~dangling
                removed += int(dangling.sum())
                changed = True
        roots = components(len(nodes), edges[alive])
        comp = np.bincount(roots[edges[alive, 0]], weights=L[alive], minlength=len(nodes)) if alive.any() else np.zeros(len(nodes))
        small = alive & (comp[roots[edges[:, 0]]] < min_component_length) if len(edges) else alive
        removed += int(small.sum())
        alive &= ~small
    edges, emem = edges[alive], emem[alive]
    used = np.unique(edges.ravel())
    remap = -np.ones(len(nodes), dtype=np.int64)
    remap[used] = np.arange(len(used))
    return used, remap[edges] if len(edges) else edges, emem, removed


#: a joint every member of which reaches from beyond its end holds fewer points than this share of those
#: about its members' own ends: it is in the air (:func:`drop_joints_in_air`)
AIR_JOINT_SHARE = 0.2


def _points_near(xyz: np.ndarray, x: np.ndarray, radius: float) -> int:
    """How many of ``xyz`` lie within ``radius`` of ``x`` (a slab on z first: a few per lattice)."""
    near = np.flatnonzero(np.abs(xyz[:, 2] - x[2]) <= radius)
    return int((np.linalg.norm(xyz[near] - x, axis=1) <= radius).sum())


class _PointsNear:
    """:func:`_points_near` for many query points whose heights are known up front: on the first count one
    pass over the points keeps those in the queries' slabs (z within ``radius`` of a query's, and some more),
    sorted by z, so a count looks at its own slab only, and in it at the points within ``radius`` in x --
    the same counts (each point's test is its own), where a pass over a million fit points per count cost
    6-7 ms (a site's 35 counts with its ground in the lowest slabs: 0.3-0.5 s)."""

    def __init__(self, xyz: np.ndarray, heights, radius: float):
        self._all, self.heights, self.radius = xyz, np.asarray(heights, dtype=np.float64), radius
        self.xyz = None

    def _slabs(self) -> None:
        h, r = self.heights, self.radius
        z0 = float(h.min()) - 2.0 * r
        n = int((float(h.max()) - z0) / r) + 4  # bins of ``radius``; bin n: outside every slab
        slab = np.zeros(n + 1, dtype=bool)
        for b in ((h - z0) / r).astype(np.int64):  # a bin more on each side: the rounding at the faces
            slab[max(b - 2, 0):min(b + 3, n)] = True
        t = self._all[:, 2] - z0
        t *= 1.0 / r
        np.clip(t, -1.0, float(n), out=t)  # -1 and n: bin n (indexes -1 and n are the same bin)
        near = self._all.take(np.flatnonzero(slab[t.astype(np.intp)]), axis=0)
        self.xyz = near.take(np.argsort(near[:, 2], kind="stable"), axis=0)
        self.z = np.ascontiguousarray(self.xyz[:, 2])

    def count(self, x: np.ndarray) -> int:
        if self.xyz is None:
            self._slabs()
        pad = self.radius * (1.0 + 1e-9) + 1e-9 * max(abs(float(x[2])), abs(float(x[0])), 1.0)  # a hair more
        i, j = np.searchsorted(self.z, [x[2] - pad, x[2] + pad])
        block = self.xyz[i:j]
        return _points_near(block.take(np.flatnonzero(np.abs(block[:, 0] - x[0]) <= pad), axis=0), x, self.radius)


def drop_joints_in_air(members: Members, pos: np.ndarray, sets: list, xyz: np.ndarray, params):
    """Drop the joints the points say are not there: every member reaches the joint from more than
    ``joint_radius`` beyond its end (none has its points there), and the cloud within ``point_radius``
    of it holds under :data:`AIR_JOINT_SHARE` of the points within that of its members' own ends (the
    median).  Such a joint is where lines extended across open space meet -- arms on three faces of
    a tower top whose lines cross in the middle of the tower, no member there.  Its members then end
    at their own points (:func:`build_edges`).  A joint is kept when one of its members has no other
    joint and is shorter than ``min_component_length``: left alone it would be pruned as a small part
    (a narrow mast's short arm).  Without fit points nothing is dropped."""
    if len(pos) == 0 or xyz is None or len(xyz) == 0:
        return pos, sets
    R, rad = params.joint_radius, params.point_radius
    keep = np.ones(len(pos), dtype=bool)
    n_joints = np.zeros(len(members), dtype=np.int64)  # joints on each member
    for s in sets:
        n_joints[list(s)] += 1
    # the joints every member of which reaches from beyond its end, all joints' members at once (an empty
    # set: no member to judge, kept)
    sizes = np.fromiter((len(s) for s in sets), dtype=np.int64, count=len(sets))
    ms_all = np.fromiter((m for s in sets for m in s), dtype=np.int64, count=int(sizes.sum()))
    t = ((pos[np.repeat(np.arange(len(sets)), sizes)] - members.centre[ms_all]) * members.dir[ms_all]).sum(axis=1)
    past_hi = t - members.tmax[ms_all]
    beyond = np.maximum(past_hi, members.tmin[ms_all] - t) > R
    starts = np.cumsum(sizes) - sizes
    far = np.zeros(len(sets), dtype=bool)
    has = sizes > 0
    far[has] = np.logical_and.reduceat(beyond, starts[has]) if has.any() else far[has]
    reached = []  # (joint, its members, their ends)
    for j in np.flatnonzero(far).tolist():
        ms, ph = ms_all[starts[j]:starts[j] + sizes[j]], past_hi[starts[j]:starts[j] + sizes[j]]
        reached.append((j, ms, [members.point(m, members.tmax[m] if p > 0 else members.tmin[m])
                                for m, p in zip(ms, ph)]))
    if not reached:
        return pos, sets
    near = _PointsNear(xyz, [x[2] for j, _, ends in reached for x in [pos[j], *ends]], rad)
    for j, ms, ends in reached:  # in the joints' order: a joint dropped leaves its members' others alone
        alone = ms[n_joints[ms] < 2]
        if ((members.tmax[alone] - members.tmin[alone]) < params.min_component_length).any():
            continue  # a member left with no joint would be pruned as a small part (:func:`prune`)
        reference = float(np.median([near.count(e) for e in ends]))
        if near.count(pos[j]) < AIR_JOINT_SHARE * reference:
            keep[j] = False
            n_joints[ms] -= 1
    if keep.all():
        return pos, sets
    return pos[keep], [s for s, k in zip(sets, keep) if k]
