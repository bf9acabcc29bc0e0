"""Members: pieces that continue straight (through a hub, through the junctions where
two members cross, or across a gap) joined into one line, with the bent stubs at the
chains' ends, then refitted on all their points."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ..spatial import cKDTree

from .chains import DisjointSet, components
from .geometry import fit_lines_grouped, line_moments, unit
from .pieces import Pieces


@dataclass
class Members:
    piece_member: np.ndarray  # (P,) member of each piece
    centre: np.ndarray  # (M, 3)
    dir: np.ndarray  # (M, 3) unit
    tmin: np.ndarray  # (M,) extent along the line
    tmax: np.ndarray
    support: np.ndarray  # (M,) inlier points
    merges: int = 0
    gaps_bridged: int = 0
    #: (M,) mean square of the inliers' positions along the line about ``centre`` (m^2); None: unknown
    along_var: np.ndarray | None = None
    #: (M,) mean squared distance of the inliers to the line (m^2); None: unknown
    across_var: np.ndarray | None = None

    def __len__(self):
        return len(self.centre)

    def point(self, m: int, t: float) -> np.ndarray:
        return self.centre[m] + t * self.dir[m]

    def line_variance(self, ms, x: np.ndarray) -> np.ndarray | None:
        """Variance (m^2) of the position of each member line ``ms`` across itself, at its point nearest ``x``.

        A line fitted on n points spread along it by ``along_var`` about their centroid, at
        ``across_var`` from it, is known at a distance s from the centroid to
        ``across_var / n x (1 + s^2 / along_var)``: best in the middle of its points, worse
        towards its ends and beyond them (a short member extended to a far joint).  None
        when the members carry no moments.
        """
        if self.along_var is None or self.across_var is None:
            return None
        ms = np.asarray(ms)
        s = ((np.asarray(x) - self.centre[ms]) * self.dir[ms]).sum(axis=1)
        return self.across_var[ms] / np.maximum(self.support[ms], 2.0) * (1.0 + s * s / self.along_var[ms])


def _line_through(pts, w):
    c = (pts * w[:, None]).sum(0) / w.sum()
    x = (pts - c) * np.sqrt(w)[:, None]
    _, _, vt = np.linalg.svd(x, full_matrices=False)
    d = vt[0]
    r = pts - c
    along = r @ d
    dev = np.sqrt(np.maximum((r * r).sum(1) - along ** 2, 0))
    return c, d, dev


#: degrees: the sharpest turn from a chain's straight part into its bent end at a junction
STUB_MAX_TURN = 45.0


def _stubs(pieces: Pieces, ends: dict, hub_degree: np.ndarray, cos_m: float, stub_length: float) -> list:
    """The bent ends of chains at junctions: ``(stub, its end at the junction, neighbour, neighbour's
    end at the split point, the neighbour's direction from there into it)``.

    Near a junction the thinned skeleton bends towards it (the junction is seldom on
    the member's axis: where two members cross, the skeleton of their overlap lies off
    both), so a chain split at bends often ends in a short piece that turns away from
    the member, fitted on points of every member at the junction.  A stub is a piece
    shorter than ``stub_length`` from a junction (three or more pieces) to a split
    point (two), whose neighbour there is longer and turns from it by more than the
    merge angle (else the two are simply merged) and less than :data:`STUB_MAX_TURN`
    (a sharper turn is a corner: another member).
    """
    cos_max = np.cos(np.radians(STUB_MAX_TURN))
    L = np.abs(pieces.tb - pieces.ta)
    hubs = (pieces.hub_a, pieces.hub_b)
    out = []
    for h in sorted(ends):
        lst = ends[h]
        if hub_degree[h] != 2 or len(lst) != 2:
            continue
        for (i, ei, ui), (j, ej, uj) in ((lst[0], lst[1]), (lst[1], lst[0])):
            far = int(hubs[1 - ei][i])
            c = -float(ui @ uj)
            if i != j and hub_degree[far] >= 3 and L[i] < stub_length and L[j] > L[i] and cos_max <= c <= cos_m:
                out.append((i, 1 - ei, j, ej, uj))
    return out


#: a junction cluster with more piece ends than this is a tangle (noise, a ladder), not two members crossing
CROSSING_MAX_ENDS = 12


def _crossing_pairs(pieces: Pieces, ends: dict, hub_degree: np.ndarray, used: set, cos_m: float,
                    bridge_length: float, member_of) -> list:
    """Pairs of piece ends that continue straight through the junctions where two members cross.

    Where two members cross at a small angle (the diagonals of a tall, narrow X
    panel) the skeleton of their overlap is not one junction but two, joined by a
    bridge along the bisector: each member's halves end at different junctions and
    meet no piece of their other half at one hub.  A cluster is the junctions joined
    by bridges (pieces shorter than ``bridge_length`` between two junctions of three
    or more pieces).  Its candidates are the ends at it not used yet, of pieces other
    than its bridges, at different junctions, facing each other within the merge
    angle; they are paired straightest first.  A cluster counts only when a pair
    crosses another pair, or a member already running through the cluster
    (``member_of`` gives a piece's member so far), at more than the merge angle: two
    members crossing, not one member through a joint spread over its length (a leg
    bent at a taper break stays two members).  Returns the pairs ``(piece, end,
    piece, end)`` of the clusters that count.
    """
    L = np.abs(pieces.tb - pieces.ta)
    link = (pieces.hub_a != pieces.hub_b) & (L < bridge_length) & (hub_degree[pieces.hub_a] >= 3) & \
        (hub_degree[pieces.hub_b] >= 3)
    if not link.any():
        return []
    roots = components(len(hub_degree), np.stack([pieces.hub_a[link], pieces.hub_b[link]], axis=1))
    size = np.bincount(roots, minlength=len(hub_degree))
    by_cluster = {}
    for h, lst in ends.items():
        if size[roots[h]] > 1:
            by_cluster.setdefault(int(roots[h]), []).extend((h, i, e, u) for i, e, u in lst if not link[i])
    out = []
    for key in sorted(by_cluster):
        lst = by_cluster[key]
        if len(lst) > CROSSING_MAX_ENDS:
            continue
        cands, through = [], []
        for x in range(len(lst)):
            for y in range(x + 1, len(lst)):
                (hi, i, ei, ui), (hj, j, ej, uj) = lst[x], lst[y]
                c = -float(ui @ uj)
                if i == j or c <= cos_m:
                    continue
                if member_of(i) == member_of(j):
                    through.append(ui)
                elif hi != hj and (i, ei) not in used and (j, ej) not in used:
                    cands.append((-c, i, ei, j, ej, ui))
        taken, pairs = set(), []
        for _, i, ei, j, ej, ui in sorted(cands, key=lambda t: t[:5]):
            if (i, ei) not in taken and (j, ej) not in taken:
                taken.update(((i, ei), (j, ej)))
                pairs.append((i, ei, j, ej, ui))
        dirs = [p[4] for p in pairs] + through
        if any(abs(float(p[4] @ q)) < cos_m for a, p in enumerate(pairs) for q in dirs[a + 1:]):
            out.extend(p[:4] for p in pairs)
    return out


def _bubble_pairs(pieces: Pieces, ends: dict, used: set, cos_m: float, bubble_length: float) -> list:
    """Pairs of piece ends that continue straight across a *bubble*: two or more pieces shorter
    than ``bubble_length`` joining the same two hubs, the skeleton of one member split around a
    hole in its blob (an occlusion, a blurred joint).  Each side of the bubble is a bent piece
    fitted on few points, so the member's parts on either side merge through neither; the ends
    at the two hubs (other than the bubble's, not used yet) facing each other within the merge
    angle are paired, straightest first.  Returns ``(piece, end, piece, end)``."""
    L = np.abs(pieces.tb - pieces.ta)
    a, b = np.minimum(pieces.hub_a, pieces.hub_b), np.maximum(pieces.hub_a, pieces.hub_b)
    short = (a != b) & (L < bubble_length)
    count = {}
    for k in np.flatnonzero(short):
        count.setdefault((int(a[k]), int(b[k])), []).append(int(k))
    out = []
    for (h1, h2), ks in sorted(count.items()):
        if len(ks) < 2:
            continue
        inner = set(ks)
        e1 = [(i, e, u) for i, e, u in ends.get(h1, []) if i not in inner and (i, e) not in used]
        e2 = [(i, e, u) for i, e, u in ends.get(h2, []) if i not in inner and (i, e) not in used]
        cands = sorted((float(ui @ uj), i, ei, j, ej) for i, ei, ui in e1 for j, ej, uj in e2
                       if i != j and -float(ui @ uj) > cos_m)
        taken = set()
        for _, i, ei, j, ej in cands:
            if (i, ei) not in taken and (j, ej) not in taken:
                taken.update(((i, ei), (j, ej)))
                out.append((i, ei, j, ej))
    return out


def merge_pieces(pieces: Pieces, hub_pos: np.ndarray, hub_degree: np.ndarray, params) -> Members:
    P = len(pieces)
    ds = DisjointSet(P)
    # each piece is represented by 5 points along its fitted segment, weighted by its length
    t = pieces.ta[:, None] + (pieces.tb - pieces.ta)[:, None] * np.linspace(0.0, 1.0, 5)[None]
    S = pieces.centre[:, None, :] + t[..., None] * pieces.dir[:, None, :]
    W = np.repeat((np.maximum(np.abs(pieces.tb - pieces.ta), 1e-6) / 5)[:, None], 5, axis=1)
    group_pts = {i: (S[i], W[i]) for i in range(P)}
    cos_m = np.cos(np.radians(params.merge_angle))
    merges = gaps = 0

    def try_union(i, j):
        gi, gj = ds.find(i), ds.find(j)
        if gi == gj:
            return False
        pi, wi = group_pts[gi]
        pj, wj = group_pts[gj]
        pts, w = np.vstack([pi, pj]), np.concatenate([wi, wj])
        _, _, dev = _line_through(pts, w)
        if dev.max() > params.merge_offset:
            return False
        g = ds.union(gi, gj)
        group_pts[g] = (pts, w)
        return True

    # ends at each hub: (piece, which end, direction from the hub into the piece)
    ends = {}
    for i in range(P):
        ends.setdefault(int(pieces.hub_a[i]), []).append((i, 0, pieces.dir[i]))
        ends.setdefault(int(pieces.hub_b[i]), []).append((i, 1, -pieces.dir[i]))
    stub = np.zeros(P, dtype=bool)
    if params.merge_collinear:
        used = set()
        # a stub joins its neighbour's member: it carries the member to the junction, with the
        # neighbour's direction, but neither its line nor its points count for the member's line
        for i, ei, j, ej, u in _stubs(pieces, ends, hub_degree, cos_m,
                                      params.min_member_length + params.joint_radius):
            if stub[i] or stub[j] or ds.find(i) == ds.find(j):
                continue
            group_pts[ds.union(ds.find(i), ds.find(j))] = group_pts[j]
            stub[i] = True
            used.update(((i, 1 - ei), (j, ej)))
            h = int((pieces.hub_a, pieces.hub_b)[ei][i])
            ends[h] = [(k, e, u if (k, e) == (i, ei) else v) for k, e, v in ends[h]]
            merges += 1
        cands = []
        for h, lst in ends.items():
            for x in range(len(lst)):
                for y in range(x + 1, len(lst)):
                    (i, ei, ui), (j, ej, uj) = lst[x], lst[y]
                    c = -float(ui @ uj)
                    if i != j and c > cos_m and (i, ei) not in used and (j, ej) not in used:
                        cands.append((-c, i, ei, j, ej))
        cands.sort()
        for _, i, ei, j, ej in cands:
            if (i, ei) in used or (j, ej) in used:
                continue
            if try_union(i, j):
                used.add((i, ei)); used.add((j, ej))
                merges += 1
        # then across the small loops the skeleton of one member makes around a hole in its blob
        for i, ei, j, ej in _bubble_pairs(pieces, ends, used, cos_m, params.min_member_length):
            if (i, ei) in used or (j, ej) in used:
                continue
            if try_union(i, j):
                used.add((i, ei)); used.add((j, ej))
                merges += 1
        # then through the junction cluster where two members cross
        for i, ei, j, ej in _crossing_pairs(pieces, ends, hub_degree, used, cos_m, params.min_member_length,
                                            ds.find):
            if (i, ei) in used or (j, ej) in used:
                continue
            if try_union(i, j):
                used.add((i, ei)); used.add((j, ej))
                merges += 1
    if params.bridge_gaps and P:
        cos_g = np.cos(np.radians(params.gap_angle))
        dang = [(i, e, u) for h, lst in ends.items() if hub_degree[h] == 1 for (i, e, u) in lst]
        if len(dang) > 1:
            pos = np.array([pieces.end(i, e) for i, e, _ in dang])
            cands = []
            for x, y in cKDTree(pos).query_pairs(params.max_gap):
                (i, ei, ui), (j, ej, uj) = dang[x], dang[y]
                if -float(ui @ uj) < cos_g:
                    continue
                g = pos[y] - pos[x]
                L = np.linalg.norm(g)
                if L > params.joint_radius and (-float(ui @ g) / L < cos_g or float(uj @ g) / L < cos_g):
                    continue
                cands.append((L, i, j))
            cands.sort()
            for _, i, j in cands:
                if try_union(i, j):
                    gaps += 1
    roots = ds.roots() if P else np.zeros(0, dtype=np.int64)
    uniq, pm = np.unique(roots, return_inverse=True)
    M = len(uniq)
    # refit each member on all its points (robust), fall back on its pieces' geometry
    if pieces.point_label is not None and len(pieces.point_label):
        lab = pm[pieces.point_label]
        # the pieces' inliers start the fit: one more trimming pass is enough
        w0 = np.ones(len(lab)) if pieces.point_weight is None else pieces.point_weight
        w0 = np.where(stub[pieces.point_label], 0.0, w0)
        cells = pieces.point_cells
        centre, d, cnt, _, w = fit_lines_grouped(pieces.point_xyz, lab, M, 1, params.trim_factor,
                                                 floor=0.5 * params.resolution, weights=w0, return_weights=True,
                                                 cells=cells)
        along, across = line_moments(pieces.point_xyz, lab, M, centre, d, w, cells=cells)
    else:
        centre = np.full((M, 3), np.nan); d = np.full((M, 3), np.nan); cnt = np.zeros(M)
        along, across = np.full(M, np.nan), np.full(M, np.nan)
    # members whose cloud fit is weak (few points for their pieces) use their pieces' geometry
    npieces = np.bincount(pm, minlength=M)
    weak = ~((cnt >= 8) & np.all(np.isfinite(d), axis=1)) | ((npieces > 1) & (cnt < 8 * npieces))
    for m in np.flatnonzero(weak):
        pts, w = group_pts[uniq[m]]
        centre[m], d[m], _ = _line_through(pts, w)
    d = unit(d)
    # extent: the pieces' fitted ends projected on the member line
    ends = np.vstack([pieces.centre + pieces.ta[:, None] * pieces.dir, pieces.centre + pieces.tb[:, None] * pieces.dir])
    own = np.concatenate([pm, pm])
    t = ((ends - centre[own]) * d[own]).sum(axis=1)
    tmin = np.full(M, np.inf); tmax = np.full(M, -np.inf)
    np.minimum.at(tmin, own, t)
    np.maximum.at(tmax, own, t)
    along, across = _fallback_moments(along, across, weak, tmin, tmax, params.resolution)
    return Members(piece_member=pm, centre=centre, dir=d, tmin=tmin, tmax=tmax,
                   support=cnt, merges=merges, gaps_bridged=gaps, along_var=along, across_var=across)


def _fallback_moments(along, across, weak, tmin, tmax, resolution):
    """The moments of the members fitted on their pieces' geometry (``weak``): points spread evenly
    over their extent, at the median distance of the cloud-fitted members (half a voxel without
    any); every moment at least that of a tenth of a voxel, so no line counts as exact."""
    along, across = along.copy(), across.copy()
    ok = ~weak & np.isfinite(across)
    typical = float(np.median(across[ok])) if ok.any() else (0.5 * resolution) ** 2
    mid = 0.5 * (tmin + tmax)
    even = (tmax - tmin) ** 2 / 12.0 + mid * mid  # about the line's centre, not the extent's middle
    bad = weak | ~np.isfinite(along) | ~np.isfinite(across)
    along[bad] = np.where(np.isfinite(even[bad]), even[bad], 0.0)
    across[bad] = typical
    floor = (0.1 * resolution) ** 2
    return np.maximum(along, floor), np.maximum(across, floor)
