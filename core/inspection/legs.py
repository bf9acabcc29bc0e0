"""The tower's legs and levels, read from a classified lattice.

* **Legs**: the lattice's ``leg`` members joined end to end form tracks
  (cut where more than two leg members meet: legs that join at a pylon's
  peak are apart); a
  track spanning at least a quarter of the tallest one is (part of) a leg;
  tracks at the same azimuth around the tower's centre (a leg broken by a
  gap) are one leg; a group standing near the axis (a pole classed leg) is
  none.  Then every shorter track -- a leg's foot below a break, a stretch
  between two gaps -- joins the leg whose line it lies on (its nodes nearer
  that leg's line, in plan at their height, than :data:`ASSIGN_SHARE` of the
  distance to the next leg's line); what lies on no leg's line is left out.
  Three legs one of which makes a right angle with the other two (in plan,
  at least :data:`CORNER_MIN_DEG`) stand on a four-legged tower whose fourth
  leg the lattice lost: its line is completed as the parallelogram of the
  other three (with the leftover leg tracks on it) and listed in
  ``completed`` -- a guess for the points to confirm, never a measurement.
  Legs are ordered by increasing azimuth (counter-clockwise seen from
  above), so leg ``i`` and leg ``i + 1`` span a face.
* **Panel points**: the nodes of a leg where a diagonal, horizontal or plan
  member meets it, and the leg's two ends.
* **Levels**: heights at which every leg, or every leg but one, has a panel
  point (within :data:`LEVEL_TOLERANCE_M` along the tower's axis), from the
  foot up.  A leg without a panel point at a level is given the point of its
  own line at that height (between its nodes, or extended along its end
  line up to :data:`EXTEND_SHARE` of its span: ``level_kind`` says which); a
  leg broken at 1.7 m thus keeps the base at the ground instead of moving it
  to the break.  The lowest level is the base every plumb offset and twist is
  measured from; whether a leg is really there is for the points to say
  (:mod:`.panels`, :mod:`.plumb`).  Of two levels closer than
  :data:`MIN_GAP_SHARE` of the median gap (a node a little off its level
  makes a short panel that measures nothing well) the one with fewer legs'
  own nodes is dropped.

Fewer than three legs give no levels: :attr:`TowerLegs.reason` says why.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..components import component_labels
from ..lattice import Lattice

#: panel points of different legs closer than this along the tower's axis are one level (m)
LEVEL_TOLERANCE_M = 0.35
#: tracks at azimuths closer than this are one leg broken by a gap (degrees)
LEG_MERGE_DEG = 20.0
#: a track shorter than this share of the tallest one does not found a leg (it may join one, see ASSIGN_SHARE)
LEG_SPAN_SHARE = 0.25
#: of more than three leg groups, one spanning less than this share of the longest group's height (a mount's
#: pipe or an arm classed leg beside the top of a four-legged tower) is no leg: a tower's legs run its height
LEG_FULL_SHARE = 0.5
#: a short track joins the leg whose line is nearest when that is under this share of the next leg's distance
#: and under ASSIGN_MAX_M
ASSIGN_SHARE = 0.3
ASSIGN_MAX_M = 0.5
#: a leg group whose median distance from the axis is under this share of the legs' median is not a leg
AXIS_SHARE = 0.35
#: a leg's line is extended beyond its end nodes (to a level the other legs have) by at most this share of its span
EXTEND_SHARE = 0.25
#: the end line of a leg: fitted over its nodes within this length of its end (m; at least two nodes)
END_LINE_M = 3.0
#: three legs one of which is a corner of at least this angle (in plan, between the other two) stand on a
#: four-legged tower (a square's or rectangle's corner is 90 degrees; a triangle's are 60)
CORNER_MIN_DEG = 75.0
#: levels closer than this share of the median gap between levels are one (a node off the level, a short panel)
MIN_GAP_SHARE = 0.3
#: members whose meeting with a leg makes a panel point
BRACE_CLASSES = ("diagonal", "horizontal", "plan")

NODE, ON_LEG, EXTENDED = "node", "on leg", "extended"


@dataclass
class TowerLegs:
    """The legs and levels of one lattice (local coordinates)."""

    legs: list = field(default_factory=list)  # per leg: node ids sorted by height
    leg_edges: list = field(default_factory=list)  # per leg: its leg edge ids
    levels: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=np.int64))  # (L, n_legs) node ids, -1: none
    level_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))  # (L, n_legs, 3) local
    level_kind: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=object))  # NODE / ON_LEG / EXTENDED
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))  # base centre -> top centre, unit
    lines: list = field(default_factory=list)  # per leg: its line (plan position against height)
    completed: list = field(default_factory=list)  # legs the lattice lacks, completed from the others' lines
    joined: int = 0  # short tracks that joined a leg
    left_out: int = 0  # leg tracks on no leg's line
    reason: str = ""  # why there are no levels ("" when there are)

    @property
    def n_legs(self) -> int:
        return len(self.legs)

    @property
    def ok(self) -> bool:
        return not self.reason

    def span(self, nodes: np.ndarray) -> tuple[float, float]:
        """The lowest and highest z (local) of the legs' nodes (``nodes``: the lattice's)."""
        if not self.legs:
            return (float("nan"), float("nan"))
        z = nodes[np.concatenate(self.legs), 2]
        return float(z.min()), float(z.max())


class _LegLine:
    """A leg's plan position against height: through its nodes, extended along its end lines."""

    def __init__(self, xyz: np.ndarray):
        o = np.argsort(xyz[:, 2], kind="stable")
        p = xyz[o]
        z, inv = np.unique(np.round(p[:, 2], 6), return_inverse=True)
        xy = np.stack([np.bincount(inv, weights=p[:, k]) / np.bincount(inv) for k in (0, 1)], axis=1)
        self.z, self.xy = z, xy
        self.lo, self.hi = self._end(0), self._end(-1)

    def _end(self, which: int):
        z, xy = self.z, self.xy
        if len(z) < 2:
            return np.zeros(2)
        near = np.abs(z - z[which]) <= END_LINE_M
        if near.sum() < 2:
            near = np.zeros(len(z), dtype=bool)
            near[[0, 1] if which == 0 else [-2, -1]] = True
        zz, pp = z[near], xy[near]
        dz = zz - zz.mean()
        den = float((dz * dz).sum())
        return (dz[:, None] * (pp - pp.mean(axis=0))).sum(axis=0) / den if den > 0 else np.zeros(2)

    def at(self, z) -> np.ndarray:
        z = np.asarray(z, dtype=np.float64)
        out = np.stack([np.interp(z, self.z, self.xy[:, k]) for k in (0, 1)], axis=-1)
        below, above = z < self.z[0], z > self.z[-1]
        out[below] = self.xy[0] + (z[below] - self.z[0])[:, None] * self.lo
        out[above] = self.xy[-1] + (z[above] - self.z[-1])[:, None] * self.hi
        return out


def find_legs(lattice: Lattice) -> TowerLegs:
    """The legs and levels of ``lattice`` (see the module doc)."""
    cls = np.asarray(lattice.edge_class, dtype=object)
    leg_e = np.flatnonzero(cls == "leg") if len(cls) else np.zeros(0, dtype=np.int64)
    if len(leg_e) == 0:
        return TowerLegs(reason="the lattice has no leg members (is it a classified clean lattice?)")
    nodes, edges = lattice.nodes, lattice.edges
    lab = _chain_labels(lattice.n_nodes, edges[leg_e])
    tracks: dict[int, list] = {}
    for k, c in zip(leg_e, lab):
        tracks.setdefault(int(c), []).append(int(k))
    ids = sorted(tracks)
    pts = {c: nodes[np.unique(edges[tracks[c]].ravel())] for c in ids}
    span = {c: float(np.ptp(pts[c][:, 2])) for c in ids}
    top = max(span.values())
    long = [c for c in ids if span[c] >= LEG_SPAN_SHARE * top and span[c] > 0]
    if len(long) < 3:
        return TowerLegs(reason=f"{len(long)} leg track{'s' if len(long) != 1 else ''} found: at least 3 legs are "
                                "needed to find the tower's centre")
    zmed = {c: float(np.median(pts[c][:, 2])) for c in ids}
    med = {c: np.median(pts[c][:, :2], axis=0) for c in ids}
    first = np.mean([med[c] for c in long], axis=0)
    centre = lambda z: np.broadcast_to(first, (np.size(z), 2))  # noqa: E731 -- refined once the legs are known
    radius = lambda c: float(np.median([np.linalg.norm(med[t] - first) for t in long]))  # noqa: E731
    legs_tracks: list[list[int]] = []
    for _ in range(3):  # group, then again about the centre line of the legs found
        far = [c for c in ids if span[c] > 0
               and np.linalg.norm(med[c] - centre(zmed[c])[0]) >= AXIS_SHARE * radius(c)]  # not a pole classed leg
        groups = _azimuth_groups(far, med, zmed, centre)
        found = []
        for g in groups:
            if _union_span([(pts[c][:, 2].min(), pts[c][:, 2].max()) for c in g]) < LEG_SPAN_SHARE * top:
                continue
            # a pole classed leg stands near the axis at every height: each track's distance against the legs'
            # radius at its own height (a pylon's legs converge: the short pieces of a leg near its peak, grouped
            # with its long track, stand 0.5 m from the axis where the legs' radius is 0.6 m, not 2 m)
            r = np.median([np.linalg.norm(med[c] - centre(zmed[c])[0]) / max(radius(c), 1e-9) for c in g])
            if r < AXIS_SHARE:
                continue
            found.append(g)
        if len(found) > 3:
            spans = [_union_span([(pts[c][:, 2].min(), pts[c][:, 2].max()) for c in g]) for g in found]
            full = [g for g, s in zip(found, spans) if s >= LEG_FULL_SHARE * max(spans)]
            found = full if len(full) >= 3 else found
        if len(found) < 3:
            break
        legs_tracks = found
        lines = [_LegLine(np.vstack([pts[c] for c in g])) for g in found]
        centre = _centre_line(lines)
        radius = _radius_fn(lines, centre, zmed)
    if len(legs_tracks) < 3:
        return TowerLegs(reason=f"the leg tracks stand at {len(legs_tracks) or len(long)} azimuth(s) around the "
                                "tower: at least 3 legs are needed")
    lines = [_LegLine(np.vstack([pts[c] for c in g])) for g in legs_tracks]
    taken = {c for g in legs_tracks for c in g}
    joined = left = 0
    for c in ids:
        if c in taken:
            continue
        p = pts[c]
        d = np.array([np.mean(np.linalg.norm(ln.at(p[:, 2]) - p[:, :2], axis=1)) for ln in lines])
        o = np.argsort(d)
        if d[o[0]] < min(ASSIGN_SHARE * d[o[1]], ASSIGN_MAX_M):
            legs_tracks[o[0]].append(c)
            joined += 1
        else:
            left += 1
    if joined:  # each leg's line through all its pieces (a foot below a break included)
        lines = [_LegLine(np.vstack([pts[c] for c in g])) for g in legs_tracks]
    completed = _complete_square(lines, legs_tracks, pts, ids, taken)
    if completed is not None:
        lines, legs_tracks, n_joined = completed
        joined += n_joined
        left -= n_joined
    # counter-clockwise from -x/-y, about the centre line at mid-height
    zc = 0.5 * (min(ln.z[0] for ln in lines) + max(ln.z[-1] for ln in lines))
    cz = _centre_line(lines)(zc)[0]
    az = [np.arctan2(*(ln.at(np.array([zc]))[0] - cz)[::-1]) for ln in lines]
    legs, leg_edges, leg_lines, done = [], [], [], []
    for j, i in enumerate(np.argsort(az)):
        ks = sorted(k for c in legs_tracks[i] for k in tracks[c])
        nid = np.unique(edges[ks].ravel()) if ks else np.zeros(0, dtype=np.int64)
        legs.append(nid[np.argsort(nodes[nid, 2], kind="stable")])
        leg_edges.append(np.array(ks, dtype=np.int64))
        leg_lines.append(lines[i])
        if completed is not None and i == len(lines) - 1:
            done.append(j)
    out = TowerLegs(legs=legs, leg_edges=leg_edges, lines=leg_lines, completed=done, joined=joined, left_out=left)
    _find_levels(lattice, out, cls)
    return out


def _complete_square(lines: list, legs_tracks: list, pts: dict, ids: list, taken: set):
    """Three legs found on a four-legged tower (one azimuth gap about twice the others): the fourth leg's line
    completed as the parallelogram of the other three (``a + b - c`` at every height), with the leftover leg
    tracks that lie on it.  Returns (lines, tracks per leg, tracks joined) with the new leg last, or None."""
    if len(lines) != 3:
        return None
    zs = np.unique(np.concatenate([ln.z for ln in lines]))
    z0, z1 = max(ln.z[0] for ln in lines), min(ln.z[-1] for ln in lines)
    if z1 <= z0:
        return None
    zc = np.array([0.5 * (z0 + z1)])
    q = np.array([ln.at(zc)[0] for ln in lines])
    ang = []
    for i in range(3):  # the triangle's angle at each leg
        u, v = q[(i + 1) % 3] - q[i], q[(i + 2) % 3] - q[i]
        ang.append(np.degrees(np.arccos(np.clip(u @ v / max(np.linalg.norm(u) * np.linalg.norm(v), 1e-12), -1, 1))))
    b = int(np.argmax(ang))
    if ang[b] < CORNER_MIN_DEG:
        return None  # three legs at 60 degrees each: a triangular tower
    a, c = (b + 1) % 3, (b + 2) % 3  # the missing leg is opposite the corner b: a + c - b
    zz = zs[(zs >= z0) & (zs <= z1)]
    if len(zz) < 2:
        zz = np.array([z0, z1])
    p = lines[a].at(zz) + lines[c].at(zz) - lines[b].at(zz)
    guess = _LegLine(np.column_stack([p, zz]))
    mine, own = [], []
    for t in ids:
        if t in taken or t in {x for g_ in legs_tracks for x in g_}:
            continue
        q = pts[t]
        if np.mean(np.linalg.norm(guess.at(q[:, 2]) - q[:, :2], axis=1)) < ASSIGN_MAX_M:
            mine.append(t)
            own.append(q)
    if own:  # its own nodes where it has them, the completion elsewhere
        cover = np.zeros(len(zz), dtype=bool)
        for q in own:
            cover |= (zz >= q[:, 2].min()) & (zz <= q[:, 2].max())
        line = _LegLine(np.vstack([np.column_stack([p[~cover], zz[~cover]])] + own))
    else:
        line = guess
    return lines + [line], legs_tracks + [mine], len(mine)


def _chain_labels(n_nodes: int, leg_edges: np.ndarray) -> np.ndarray:
    """A track label per leg edge: leg edges joined end to end through nodes where exactly two of them meet
    (legs meeting at a pylon's peak, or a branch classed leg, are cut apart there)."""
    m = len(leg_edges)
    if m == 0:
        return np.zeros(0, dtype=np.int64)
    deg = np.bincount(leg_edges.ravel(), minlength=n_nodes)
    ends = np.concatenate([leg_edges[:, 0], leg_edges[:, 1]])
    which = np.concatenate([np.arange(m), np.arange(m)])
    keep = deg[ends] == 2
    ends, which = ends[keep], which[keep]
    o = np.argsort(ends, kind="stable")
    ends, which = ends[o], which[o]
    pairs = np.stack([which[0::2], which[1::2]], axis=1) if len(which) else np.zeros((0, 2), dtype=np.int64)
    return component_labels(m, pairs)


def _centre_line(lines: list) -> callable:
    """The tower's centre line: at each height the mean of the legs' lines (z -> (n, 2))."""
    def centre(z):
        z = np.atleast_1d(np.asarray(z, dtype=np.float64))
        return np.mean([ln.at(z) for ln in lines], axis=0)
    return centre


def _radius_fn(lines: list, centre, zmed: dict):
    """The legs' mean distance from the centre line at the height of track ``c``."""
    def radius(c):
        z = np.array([zmed[c]])
        return float(np.mean([np.linalg.norm(ln.at(z)[0] - centre(z)[0]) for ln in lines]))
    return radius


def _union_span(intervals) -> float:
    """The total length of the union of the intervals ``(lo, hi)``."""
    total, cur_lo, cur_hi = 0.0, None, None
    for lo, hi in sorted(intervals):
        if cur_hi is None or lo > cur_hi:
            if cur_hi is not None:
                total += cur_hi - cur_lo
            cur_lo, cur_hi = lo, hi
        else:
            cur_hi = max(cur_hi, hi)
    return total + (cur_hi - cur_lo if cur_hi is not None else 0.0)


def _azimuth_groups(ids: list, med: dict, zmed: dict, centre) -> list[list[int]]:
    """The tracks ``ids`` grouped by their azimuth about the centre line at their own height (one group per
    leg): sorted by azimuth, neighbours closer than :data:`LEG_MERGE_DEG` are one group."""
    if not ids:
        return []
    rel = np.array([med[c] - centre(zmed[c])[0] for c in ids])
    az = np.degrees(np.arctan2(rel[:, 1], rel[:, 0]))
    order = np.argsort(az)
    groups = [[int(order[0])]]
    for i in order[1:]:
        (groups[-1].append(int(i)) if az[i] - az[groups[-1][-1]] < LEG_MERGE_DEG else groups.append([int(i)]))
    if len(groups) > 1 and az[groups[0][0]] + 360.0 - az[groups[-1][-1]] < LEG_MERGE_DEG:
        groups[0] = groups.pop() + groups[0]
    return [[ids[i] for i in g] for g in groups]


def _panel_points(lattice: Lattice, legs: TowerLegs, cls) -> list[np.ndarray]:
    """Per leg: its nodes where a brace meets it, and its two ends (sorted by height)."""
    brace = np.isin(cls, BRACE_CLASSES)
    touched = np.zeros(lattice.n_nodes, dtype=bool)
    touched[lattice.edges[brace].ravel()] = True
    out = []
    for nid in legs.legs:
        keep = touched[nid]
        if len(nid):
            keep[[0, -1]] = True
        out.append(nid[keep])
    return out


def _cluster_levels(h_per_leg: list[np.ndarray], ids_per_leg: list[np.ndarray], need: int):
    """Per level where at least ``need`` legs have a panel point: (node id per leg, -1 where none; its height)."""
    n = len(h_per_leg)
    h = np.concatenate(h_per_leg)
    leg = np.concatenate([np.full(len(x), i) for i, x in enumerate(h_per_leg)])
    nid = np.concatenate(ids_per_leg)
    o = np.argsort(h, kind="stable")
    h, leg, nid = h[o], leg[o], nid[o]
    rows, heights = [], []
    start = 0
    for i in range(1, len(h) + 1):
        if i == len(h) or h[i] - h[start] > LEVEL_TOLERANCE_M:
            sl = slice(start, i)
            if len(np.unique(leg[sl])) >= need:
                mid = float(np.median(h[sl]))
                row = []
                for j in range(n):
                    m = np.flatnonzero(leg[sl] == j)
                    row.append(int(nid[sl][m[np.argmin(np.abs(h[sl][m] - mid))]]) if len(m) else -1)
                rows.append(row)
                heights.append(mid)
            start = i
    return np.array(rows, dtype=np.int64).reshape(-1, n), np.array(heights)


def _spaced(z: np.ndarray, nodes_at: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Which of the levels at heights ``z`` (kept where ``keep``) to keep so that no two are closer than
    :data:`MIN_GAP_SHARE` of the median gap (at least twice :data:`LEVEL_TOLERANCE_M`): of a close pair the
    one with fewer legs' own nodes goes (the upper on a tie; never the lowest or the highest level)."""
    ok = keep.copy()
    while True:
        idx = np.flatnonzero(ok)
        if len(idx) < 3:
            return ok
        gaps = np.diff(z[idx])
        small = max(2 * LEVEL_TOLERANCE_M, MIN_GAP_SHARE * float(np.median(gaps)))
        i = int(np.argmin(gaps))
        if gaps[i] >= small:
            return ok
        a, b = idx[i], idx[i + 1]
        if a == idx[0]:
            drop = b
        elif b == idx[-1]:
            drop = a
        else:
            drop = a if nodes_at[a] < nodes_at[b] else b
        ok[drop] = False


def _find_levels(lattice: Lattice, legs: TowerLegs, cls) -> None:
    """Fill ``legs.levels``, ``level_points``, ``level_kind`` and ``axis`` (heights along the axis, two passes)."""
    pp = _panel_points(lattice, legs, cls)
    nodes = lattice.nodes
    n = legs.n_legs
    need = max(2, n - 1) if n > 3 else n - 1
    lines = legs.lines
    axis = np.array([0.0, 0.0, 1.0])
    rows, heights = np.zeros((0, n), dtype=np.int64), np.zeros(0)
    for _ in range(2):
        rows, heights = _cluster_levels([nodes[p] @ axis for p in pp], pp, need)
        if len(rows) < 2:
            break
        c = np.array([nodes[r[r >= 0]].mean(axis=0) for r in rows])
        d = c[-1] - c[0]
        axis = d / np.linalg.norm(d)
    pts = np.zeros((len(rows), n, 3))
    kind = np.full((len(rows), n), NODE, dtype=object)
    keep = np.ones(len(rows), dtype=bool)
    for li, r in enumerate(rows):
        for j in range(n):
            if r[j] >= 0:
                pts[li, j] = nodes[r[j]]
                continue
            ln = lines[j]
            z = float(np.mean(nodes[r[r >= 0], 2]))  # the level's height (the other legs' points): the leg's line there
            pts[li, j, :2], pts[li, j, 2] = ln.at(np.array([z]))[0], z
            span = max(ln.z[-1] - ln.z[0], 1e-9)
            beyond = max(ln.z[0] - z, z - ln.z[-1], 0.0)
            kind[li, j] = ON_LEG if beyond == 0 else EXTENDED
            if beyond > EXTEND_SHARE * span:
                keep[li] = False
    keep &= _spaced(pts[:, :, 2].mean(axis=1), (kind == NODE).sum(axis=1), keep)
    legs.levels = rows[keep]
    legs.level_points = pts[keep]
    legs.level_kind = kind[keep]
    legs.axis = axis
    if len(legs.levels) < 2:
        legs.reason = (f"the legs share {len(legs.levels)} panel height{'s' if len(legs.levels) != 1 else ''}: at "
                       "least the base and one more level are needed")
