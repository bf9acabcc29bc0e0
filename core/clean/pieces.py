"""Straight pieces: chains split at bends, each fitted with a robust line on
the cloud points around it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ..spatial import cKDTree

from .chains import ChainGraph, components, polyline_lengths
from .geometry import Cells, cell_moments, douglas_peucker, fit_lines_grouped, turn_angle, unit


@dataclass
class Pieces:
    hub_a: np.ndarray  # (P,) hub ids
    hub_b: np.ndarray
    paths: list  # P polylines
    centre: np.ndarray | None = None  # (P, 3) a point on the fitted line
    dir: np.ndarray | None = None  # (P, 3) unit, from hub_a towards hub_b
    ta: np.ndarray | None = None  # (P,) line parameter of the a end
    tb: np.ndarray | None = None
    support: np.ndarray | None = None  # (P,) inlier cloud points
    spread: np.ndarray | None = None  # (P,) median distance of inliers to the line (m)
    point_xyz: np.ndarray | None = None  # the fitting points (subset of the cloud)
    point_label: np.ndarray | None = None  # piece of each fitting point (-1: none)
    point_weight: np.ndarray | None = None  # 1 for the inliers of the piece's robust fit
    point_cells: Cells | None = None  # the fitting points are these cells' centroids (params.fit_cell)

    def __len__(self):
        return len(self.hub_a)

    def end(self, i: int, which: int) -> np.ndarray:
        t = self.ta[i] if which == 0 else self.tb[i]
        return self.centre[i] + t * self.dir[i]


def split_chains(cg: ChainGraph, deviation: float, angle: float, min_length: float,
                 enabled: bool = True) -> tuple[np.ndarray, Pieces]:
    """Split chains at bends; returns the (possibly grown) hub positions and the pieces.

    A bend is a Douglas-Peucker vertex (tolerance ``deviation``) where the
    polyline turns by more than ``angle`` degrees.  Pieces shorter than
    ``min_length`` are folded into the hub at their end.
    """
    hub_pos = [p for p in cg.hub_pos]
    ha, hb, paths = [], [], []
    for a, b, path in cg.chains:
        if not enabled or len(path) < 3:
            cuts = [0, len(path) - 1]
        else:
            cuts = douglas_peucker(path, deviation)
            changed = True
            while changed and len(cuts) > 2:
                changed = False
                angs = [turn_angle(path[cuts[i - 1]], path[cuts[i]], path[cuts[i + 1]]) for i in range(1, len(cuts) - 1)]
                k = int(np.argmin(angs))
                if angs[k] < angle:
                    del cuts[k + 1]
                    changed = True
        hubs = [a]
        for c in cuts[1:-1]:
            hub_pos.append(path[c].copy())
            hubs.append(len(hub_pos) - 1)
        hubs.append(b)
        for i in range(len(cuts) - 1):
            ha.append(hubs[i])
            hb.append(hubs[i + 1])
            paths.append(path[cuts[i]:cuts[i + 1] + 1])
    hub_pos = np.array(hub_pos).reshape(-1, 3)
    # fold very short pieces into a hub (a kink right at a junction)
    n_raw = len(cg.hub_pos)
    ha, hb = np.array(ha, dtype=np.int64), np.array(hb, dtype=np.int64)
    L = polyline_lengths(paths)
    fold = (L < min_length) & (ha != hb)
    roots = components(len(hub_pos), np.stack([ha[fold], hb[fold]], axis=1))
    keep = list(np.flatnonzero(~fold))
    # a merged hub sits at its raw hubs' mean (the junction cluster), else at its split points' mean
    is_raw = np.arange(len(hub_pos)) < n_raw
    has_raw = np.bincount(roots, weights=is_raw, minlength=len(hub_pos)) > 0
    w = np.where(is_raw | ~has_raw[roots], 1.0, 0.0)
    cnt = np.bincount(roots, weights=w, minlength=len(hub_pos))
    pos = np.stack([np.bincount(roots, weights=w * hub_pos[:, k], minlength=len(hub_pos)) for k in range(3)], axis=1)
    pos = np.where(cnt[:, None] > 0, pos / np.maximum(cnt, 1e-12)[:, None], hub_pos)
    # hub ids are the component labels from here on
    pieces = Pieces(hub_a=roots[ha[keep]] if keep else np.zeros(0, np.int64),
                    hub_b=roots[hb[keep]] if keep else np.zeros(0, np.int64),
                    paths=[paths[i] for i in keep])
    loops = pieces.hub_a == pieces.hub_b
    if np.any(loops):  # a piece folded onto itself carries no direction: drop it
        idx = np.flatnonzero(~loops)
        pieces = Pieces(hub_a=pieces.hub_a[idx], hub_b=pieces.hub_b[idx], paths=[pieces.paths[i] for i in idx])
    return pos, pieces


#: metres: distances this close to a bound count as on it (ties decided alike at any offset)
TIE_M = 1e-6


def _samples(pieces: Pieces, step: float):
    """Points every ``step`` along all piece paths: (samples (S,3), piece (S,))."""
    P = np.vstack(pieces.paths)
    n_per = np.array([len(p) for p in pieces.paths])
    owner = np.repeat(np.arange(len(pieces.paths)), n_per)
    same = owner[1:] == owner[:-1]
    a, b, own = P[:-1][same], P[1:][same], owner[1:][same]
    L = np.linalg.norm(b - a, axis=1)
    k = np.maximum(np.ceil(L / step).astype(np.int64), 1)
    seg = np.repeat(np.arange(len(a)), k)
    start = np.repeat(np.cumsum(k) - k, k)
    t = ((np.arange(len(seg)) - start + 1) / k[seg])[:, None]
    S = np.vstack([P[np.cumsum(n_per) - n_per], a[seg] + t * (b[seg] - a[seg])])
    lab = np.concatenate([np.arange(len(pieces.paths)), own[seg]])
    return S, lab


def assign_points(pieces: Pieces, hub_pos: np.ndarray, hub_degree: np.ndarray, xyz: np.ndarray,
                  radius: float, step: float, exclude: float) -> np.ndarray:
    """Label each point with the piece whose path is nearest (within ``radius``), -1 otherwise.

    Points nearer than ``exclude`` to a hub where several pieces meet are left
    out (label -1): the blob of a joint belongs to no single member.
    """
    if len(pieces) == 0 or len(xyz) == 0:
        return np.full(len(xyz), -1, dtype=np.int64)
    S, lab = _samples(pieces, step)
    L = polyline_lengths(pieces.paths)
    e = np.minimum(exclude, 0.25 * L)[lab]
    out_lab = lab.copy()
    for hubs in (pieces.hub_a, pieces.hub_b):
        h = hubs[lab]
        # TIE_M: a sample exactly at distance e (the sample at a quarter of a straight two-vertex piece,
        # or one a whole number of steps from the hub) is decided the same way whatever the rounding
        near = (hub_degree[h] >= 2) & (np.linalg.norm(S - hub_pos[h], axis=1) < e - TIE_M)
        out_lab[near] = -1
    # a piece that lost every sample keeps the ones farthest from its hubs
    has = np.bincount(out_lab[out_lab >= 0], minlength=len(pieces)) > 0
    out_lab[~has[lab]] = lab[~has[lab]]
    # samples at one place (every piece's first sample at a shared hub) get one label, so which of the
    # coincident samples the tree returns cannot matter: a piece's label before -1, then the lowest
    order = np.lexsort((out_lab, out_lab < 0, S[:, 2], S[:, 1], S[:, 0]))
    So = S[order]
    first = np.r_[True, np.any(So[1:] != So[:-1], axis=1)]
    S, out_lab = So[first], out_lab[order][first]
    from ..cpus import query_workers

    dist, idx = cKDTree(S).query(xyz, distance_upper_bound=radius, workers=query_workers())
    out = np.full(len(xyz), -1, dtype=np.int64)
    ok = np.isfinite(dist)
    out[ok] = out_lab[idx[ok]]
    return out


def fit_pieces(pieces: Pieces, hub_pos, hub_degree, xyz, params, use_cloud: bool = True,
               cells: Cells | None = None) -> None:
    """Fill in the fitted line of every piece (robust TLS on its cloud points).  ``cells``: the cells of
    ``xyz`` at ``params.fit_cell`` voxel sides when they are made already (:class:`.clean.FitCells`)."""
    P = len(pieces)
    r = params.resolution
    if P == 0:
        pieces.centre = np.zeros((0, 3)); pieces.dir = np.zeros((0, 3))
        pieces.ta = pieces.tb = pieces.support = pieces.spread = np.zeros(0)
        pieces.point_xyz = np.zeros((0, 3)); pieces.point_label = np.zeros(0, dtype=np.int64)
        return
    # the path's own straight line: fallback and orientation
    pa = np.array([p[0] for p in pieces.paths])
    pb = np.array([p[-1] for p in pieces.paths])
    chord = unit(pb - pa)
    if use_cloud and len(xyz):
        # the points gathered into small cells (their counts and moments: the same least-squares lines,
        # a fraction of the work), each cell assigned and trimmed as one
        if params.fit_cell <= 0:
            cells = None
        elif cells is None:
            cells = cell_moments(xyz, params.fit_cell * r)
        fx = xyz if cells is None else cells.xyz
        lab = assign_points(pieces, hub_pos, hub_degree, fx, params.point_radius, 0.5 * r, params.joint_radius)
        sel = lab >= 0
        pts, pl = fx[sel], lab[sel]
        sub = None if cells is None else Cells(pts, cells.count[sel], cells.cov[sel])
        centre, d, cnt, spread, w = fit_lines_grouped(pts, pl, P, params.fit_iterations, params.trim_factor,
                                                      floor=0.5 * r, return_weights=True, cells=sub)
        pieces.point_xyz, pieces.point_label, pieces.point_weight, pieces.point_cells = pts, pl, w, sub
    else:
        centre = np.full((P, 3), np.nan); d = np.full((P, 3), np.nan)
        cnt = np.zeros(P); spread = np.full(P, np.nan)
        pieces.point_xyz, pieces.point_label = np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    # fallback: TLS on the path vertices
    bad = ~(cnt >= 8) | ~np.all(np.isfinite(d), axis=1)
    for i in np.flatnonzero(bad):
        p = pieces.paths[i]
        c = p.mean(axis=0)
        if len(p) >= 3:
            _, _, vt = np.linalg.svd(p - c, full_matrices=False)
            dd = vt[0]
        else:
            dd = chord[i]
        centre[i], d[i] = c, dd
    # orient every line from the piece's a end towards its b end
    flip = (d * chord).sum(axis=1) < 0
    d[flip] *= -1
    pieces.centre, pieces.dir = centre, unit(d)
    pieces.ta = ((pa - centre) * pieces.dir).sum(axis=1)
    pieces.tb = ((pb - centre) * pieces.dir).sum(axis=1)
    pieces.support, pieces.spread = cnt, spread
