"""Members: pieces that continue straight (through a hub or across a gap)
joined into one line, then refitted on all their points."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .chains import DisjointSet
from .geometry import fit_lines_grouped, unit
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

    def __len__(self):
        return len(self.centre)

    def point(self, m: int, t: float) -> np.ndarray:
        return self.centre[m] + t * self.dir[m]


def _line_through(pts, w):
    c = (pts * w[:, None]).sum(0) / w.sum()
    x = (pts - c) * np.sqrt(w)[:, None]
    _, _, vt = np.linalg.svd(x, full_matrices=False)
    d = vt[0]
    r = pts - c
    along = r @ d
    dev = np.sqrt(np.maximum((r * r).sum(1) - along ** 2, 0))
    return c, d, dev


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
    if params.merge_collinear:
        cands = []
        for h, lst in ends.items():
            for x in range(len(lst)):
                for y in range(x + 1, len(lst)):
                    (i, ei, ui), (j, ej, uj) = lst[x], lst[y]
                    c = -float(ui @ uj)
                    if i != j and c > cos_m:
                        cands.append((-c, i, ei, j, ej))
        cands.sort()
        used = set()
        for _, i, ei, j, ej in cands:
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
        centre, d, cnt, _ = fit_lines_grouped(pieces.point_xyz, lab, M, 1, params.trim_factor,
                                              floor=0.5 * params.resolution, weights=pieces.point_weight)
    else:
        centre = np.full((M, 3), np.nan); d = np.full((M, 3), np.nan); cnt = np.zeros(M)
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
    return Members(piece_member=pm, centre=centre, dir=d, tmin=tmin, tmax=tmax,
                   support=cnt, merges=merges, gaps_bridged=gaps)
