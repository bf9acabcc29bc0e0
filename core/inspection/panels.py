"""The centreline of every leg panel: a straight chord plus a bow, fitted on the points along it.

A *panel* of a leg is its stretch between two consecutive levels.  Its
points are the cloud's points around it (when the cloud is given) or the
lattice's own vertices along it (the leg's nodes and the interior vertices
of its paths).  In the frame of the chord ``A -> B`` between the panel's
level points, each point has a position ``t`` along the chord (0 at A, 1 at
B) and a sideways offset ``d`` (two components across the chord); the
model is

    d(t) = c0 + c1 t + s * 4 t (1 - t)

fitted by least squares on all points at once (numpy, one 3 x 3 system per
panel).  ``c0`` and ``c0 + c1`` are where the centreline meets the two
levels, ``s`` is the bow: the rise at mid-panel of the centreline over the
straight line between its ends.  Cloud points are trimmed (those farther
than :data:`TRIM_FACTOR` x the panel's mean distance from the model, never closer than
:data:`TRIM_FLOOR_M`, are dropped and the fit repeated) and the stretches
within :data:`END_MARGIN` of either level are left out (the braces meet
the leg there), and so are slices of a panel much denser than its others
(blobs of matching noise smeared on the member, which would pull the
centreline sideways).  Standard errors come from the residuals.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: cloud points farther than this from a leg's line at their height are not the leg's (m)
LEG_RADIUS_M = 0.2
#: share of the panel at each end left out of the cloud fit (the joints and their braces)
END_MARGIN = 0.15
#: trimming of the cloud fit: residuals above TRIM_FACTOR x the panel's mean residual (at least
#: TRIM_FLOOR_M) are dropped
TRIM_FACTOR = 2.0
TRIM_FLOOR_M = 0.03
TRIM_PASSES = 2
#: the cloud fit leaves out the slices (of SLICES per panel) holding over DENSE_SLICE x the median count
SLICES = 20
DENSE_SLICE = 1.35
#: at most this many cloud points go into the panel fits (an even subset beyond it)
MAX_FIT_POINTS = 3_000_000
#: a cloud fit needs at least this many points, in at least this share of the panel's slices between its end
#: margins: fewer, and the leg is not measured there (a leg the lattice placed where the cloud has no leg)
MIN_FIT_POINTS = 10
MIN_FIT_COVER = 0.4
#: a cloud fit whose centreline ends outside LEG_RADIUS_M of the chord, or whose bow exceeds this share of it,
#: follows something else than the leg (a brace leaving it, a misplaced chord): not measured
MAX_BOW_SHARE = 0.5


@dataclass
class PanelFits:
    """Per panel (rows ``leg * (levels - 1) + panel``): the fitted centreline."""

    leg: np.ndarray  # (P,) leg index
    panel: np.ndarray  # (P,) panel index from the bottom (between level panel and panel + 1)
    A: np.ndarray  # (P, 3) chord start (level point below), local
    B: np.ndarray  # (P, 3) chord end (level point above)
    e1: np.ndarray  # (P, 3) across the chord, horizontal
    e2: np.ndarray  # (P, 3) across the chord, the third axis
    coef: np.ndarray  # (P, 3, 2) c0, c1, s per across-component (NaN where not fitted)
    sigma: np.ndarray  # (P, 3, 2) their standard errors (NaN where unknown)
    points: np.ndarray  # (P,) points used
    rms: np.ndarray  # (P,) RMS residual of the used points (m)
    source: str  # "cloud" or "lattice"
    straight: "PanelFits | None" = None  # the same panels fitted without a bow (s = 0), cloud fits only

    @property
    def bow(self) -> np.ndarray:
        """(P, 3) bow vectors, local (NaN where not fitted)."""
        s = self.coef[:, 2]
        return s[:, :1] * self.e1 + s[:, 1:] * self.e2

    def significant_bow(self, k: float = 3.0) -> np.ndarray:
        """(P,) whether the bow exceeds ``k`` standard errors (in either across-component)."""
        with np.errstate(invalid="ignore"):
            return np.any(np.abs(self.coef[:, 2]) > k * self.sigma[:, 2], axis=1)

    def level_points(self):
        """:meth:`end_points` of the straight fit where the bow is not significant (more precise ends),
        of this fit elsewhere."""
        ends = self.end_points()
        if self.straight is None:
            return ends
        line = self.straight.end_points()
        bowed = self.significant_bow()
        return tuple(np.where(bowed[:, None] if e.ndim == 2 else bowed, e, s) for e, s in zip(ends, line))

    def end_points(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(start (P,3), end (P,3), sigma start (P,), sigma end (P,)): where the centreline meets its levels."""
        c0, c1 = self.coef[:, 0], self.coef[:, 1]
        start = self.A + c0[:, :1] * self.e1 + c0[:, 1:] * self.e2
        c01 = c0 + c1
        end = self.A + (self.B - self.A) + c01[:, :1] * self.e1 + c01[:, 1:] * self.e2
        sg = self.sigma[:, 0] ** 2
        ok = np.isfinite(sg)
        s0 = np.sqrt(np.where(ok.any(axis=1), np.where(ok, sg, 0.0).sum(axis=1) / np.maximum(ok.sum(axis=1), 1),
                              np.nan))  # the mean of the known ones (NaN where none)
        # var(c0 + c1) is not var(c0) + var(c1) (they correlate); the end's error is about the start's by symmetry
        return start, end, s0, s0.copy()


def _frames(A: np.ndarray, B: np.ndarray):
    u = B - A
    L = np.linalg.norm(u, axis=1)
    u = u / np.maximum(L, 1e-12)[:, None]
    ref = np.where((np.abs(u[:, 2]) < 0.99)[:, None], np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
    e1 = np.cross(ref, u)
    e1 /= np.maximum(np.linalg.norm(e1, axis=1), 1e-12)[:, None]
    e2 = np.cross(u, e1)
    return u, L, e1, e2


def _dense_slices(t: np.ndarray, grp: np.ndarray, P: int, inside: np.ndarray) -> np.ndarray:
    """Points in slices of their panel holding over :data:`DENSE_SLICE` x the panel's median slice count:
    a blob of matching noise smeared on the member, which would pull the centreline sideways."""
    b = np.clip((t * SLICES).astype(np.int64), 0, SLICES - 1)
    key = grp * SLICES + b
    cnt = np.bincount(key[inside], minlength=P * SLICES).reshape(P, SLICES).astype(np.float64)
    lo, hi = int(np.ceil(END_MARGIN * SLICES)), int(np.floor((1 - END_MARGIN) * SLICES))
    med = np.median(cnt[:, lo:hi], axis=1) if hi > lo else np.zeros(P)
    dense = cnt > DENSE_SLICE * np.maximum(med, 1.0)[:, None]
    return dense.ravel()[key]


def fit_centrelines(A, B, pts, grp, leg, panel, source: str, trim: bool, margin: float, bow: bool = True) -> PanelFits:
    """Fit the model of the module doc for panels ``A[i] -> B[i]`` on points ``pts`` of panel ``grp``
    (``bow`` False: a straight centreline, ``s = 0``)."""
    A, B = np.asarray(A, float).reshape(-1, 3), np.asarray(B, float).reshape(-1, 3)
    P = len(A)
    u, L, e1, e2 = _frames(A, B)
    rel = pts - A[grp]
    t = (rel * u[grp]).sum(axis=1) / np.maximum(L[grp], 1e-12)
    inside = (t >= margin - 1e-9) & (t <= 1 - margin + 1e-9)
    if trim:
        inside &= ~_dense_slices(t, grp, P, inside)
    pts_t, g, rel = t[inside], grp[inside], rel[inside]
    d = np.stack([(rel * e1[g]).sum(axis=1), (rel * e2[g]).sum(axis=1)], axis=1)
    cols = [np.ones_like(pts_t), pts_t] + ([4 * pts_t * (1 - pts_t)] if bow else [])
    X = np.stack(cols, axis=1)
    m = X.shape[1]
    w = np.ones(len(g))
    coef = np.full((P, m, 2), np.nan)
    sigma = np.full((P, m, 2), np.nan)
    rms = np.full(P, np.nan)
    n = np.zeros(P, dtype=np.int64)
    for it in range(TRIM_PASSES + 1 if trim else 1):
        N = np.zeros((P, m, m))
        R = np.zeros((P, m, 2))
        for a in range(m):
            for b in range(a, m):
                N[:, a, b] = N[:, b, a] = np.bincount(g, weights=w * X[:, a] * X[:, b], minlength=P)
            for k in range(2):
                R[:, a, k] = np.bincount(g, weights=w * X[:, a] * d[:, k], minlength=P)
        n = np.bincount(g, weights=w, minlength=P).round().astype(np.int64)
        ok = (n >= m) & (np.abs(np.linalg.det(N)) > 1e-12 * np.maximum(n, 1) ** m)
        Ninv = np.full((P, m, m), np.nan)
        Ninv[ok] = np.linalg.inv(N[ok])
        coef = np.einsum("pij,pjk->pik", Ninv, R)
        res = d - np.einsum("ni,nik->nk", X, coef[g])
        r = np.sqrt((res * res).sum(axis=1))
        dof = np.maximum(n - m, 1)
        s2 = np.bincount(g, weights=w * r * r, minlength=P) / (2 * dof)  # per across-component
        rms = np.sqrt(np.bincount(g, weights=w * r * r, minlength=P) / np.maximum(n, 1))
        sigma = np.sqrt(np.maximum(s2, 0))[:, None, None] * np.sqrt(np.abs(np.diagonal(Ninv, axis1=1, axis2=2)))[:, :, None]
        sigma = np.broadcast_to(sigma, (P, m, 2)).copy()
        sigma[~(n > m)] = np.nan
        if not trim or it == TRIM_PASSES:
            break
        mean_r = np.bincount(g, weights=w * r, minlength=P) / np.maximum(n, 1)
        lim = np.maximum(TRIM_FACTOR * np.where(n > 0, mean_r, np.inf), TRIM_FLOOR_M)
        w = (r <= lim[g]).astype(np.float64)
    if trim:  # the cloud: a panel whose points do not run along its interior does not measure the leg
        used = w > 0
        b = np.clip((pts_t[used] * SLICES).astype(np.int64), 0, SLICES - 1)
        occ = np.zeros((P, SLICES), dtype=bool)
        occ[g[used], b] = True
        lo, hi = int(np.floor(margin * SLICES)), int(np.ceil((1 - margin) * SLICES))
        cover = occ[:, lo:hi].mean(axis=1) if hi > lo else np.ones(P)
        weak = (n < MIN_FIT_POINTS) | (cover < MIN_FIT_COVER)
        with np.errstate(invalid="ignore"):  # a centreline that leaves the points' tube is not the leg's
            ends = np.fmax(np.linalg.norm(coef[:, 0], axis=1), np.linalg.norm(coef[:, 0] + coef[:, 1], axis=1))
            weak |= ~(ends <= LEG_RADIUS_M)
            if bow:
                weak |= ~(np.linalg.norm(coef[:, 2], axis=1) <= MAX_BOW_SHARE * LEG_RADIUS_M)
        coef[weak] = np.nan
        sigma[weak] = np.nan
    if not bow:  # the same layout as a bowed fit, with s = 0 known exactly
        coef = np.concatenate([coef, np.zeros((P, 1, 2))], axis=1)
        sigma = np.concatenate([sigma, np.zeros((P, 1, 2))], axis=1)
        coef[~np.isfinite(coef[:, 0, 0]), 2] = np.nan
    return PanelFits(leg=np.asarray(leg), panel=np.asarray(panel), A=A, B=B, e1=e1, e2=e2, coef=coef, sigma=sigma,
                     points=n, rms=rms, source=source)


def leg_level_points(lattice, legs) -> np.ndarray:
    """(levels, legs, 3) local positions of the legs' level points (a node, or the leg's line at the level)."""
    return legs.level_points


def _panel_chords(level_pts: np.ndarray):
    n_lev, n_legs = level_pts.shape[:2]
    leg = np.repeat(np.arange(n_legs), n_lev - 1)
    panel = np.tile(np.arange(n_lev - 1), n_legs)
    return level_pts[panel, leg], level_pts[panel + 1, leg], leg, panel


def cloud_points_by_panel(xyz: np.ndarray, level_pts: np.ndarray, radius: float = LEG_RADIUS_M):
    """The points of ``xyz`` within ``radius`` (in plan) of a leg's line at their height, and their panel
    (row ``leg * (levels - 1) + panel``): (points (N, 3), panel row (N,)).  Levels go up the legs."""
    n_lev, n_legs = level_pts.shape[:2]
    if len(xyz) > MAX_FIT_POINTS:
        xyz = xyz[:: int(np.ceil(len(xyz) / MAX_FIT_POINTS))]
    out_p, out_g = [], []
    for i in range(n_legs):
        zl, xl, yl = level_pts[:, i, 2], level_pts[:, i, 0], level_pts[:, i, 1]
        box = ((xyz[:, 0] >= xl.min() - radius) & (xyz[:, 0] <= xl.max() + radius)
               & (xyz[:, 1] >= yl.min() - radius) & (xyz[:, 1] <= yl.max() + radius))  # cheap first cut
        sel = np.flatnonzero(box)
        sel = sel[(xyz[sel, 2] >= zl[0]) & (xyz[sel, 2] <= zl[-1])]
        z = xyz[sel, 2]
        dx = xyz[sel, 0] - np.interp(z, zl, xl)
        dy = xyz[sel, 1] - np.interp(z, zl, yl)
        sel = sel[dx * dx + dy * dy <= radius * radius]
        pan = np.clip(np.searchsorted(zl, xyz[sel, 2], side="right") - 1, 0, n_lev - 2)
        out_p.append(xyz[sel])
        out_g.append(i * (n_lev - 1) + pan)
    return np.concatenate(out_p), np.concatenate(out_g).astype(np.int64)


def lattice_points_by_panel(lattice, legs, level_pts: np.ndarray, eps: float = 1e-9):
    """The lattice's own vertices along each leg panel (the leg's nodes and the interior vertices of its
    paths); a vertex at a level belongs to both panels it bounds."""
    n_lev = level_pts.shape[0]
    out_p, out_g = [], []
    for i, (nid, eids) in enumerate(zip(legs.legs, legs.leg_edges)):
        v = np.vstack([lattice.nodes[nid]] + [lattice.edge_paths[k][1:-1] for k in eids])
        zl = level_pts[:, i, 2]
        pan = np.searchsorted(zl, v[:, 2], side="right") - 1
        for p in (pan, pan - 1):
            pc = np.clip(p, 0, n_lev - 2)
            ok = (p >= 0) & (p <= n_lev - 2) & (v[:, 2] >= zl[pc] - eps) & (v[:, 2] <= zl[pc + 1] + eps)
            out_p.append(v[ok])
            out_g.append(i * (n_lev - 1) + p[ok])
    return np.concatenate(out_p), np.concatenate(out_g).astype(np.int64)


def fit_leg_panels(lattice, legs, cloud_xyz: np.ndarray | None) -> PanelFits:
    """The centreline of every leg panel, from the cloud when given, else from the lattice's vertices."""
    level_pts = leg_level_points(lattice, legs)
    A, B, leg, panel = _panel_chords(level_pts)
    if cloud_xyz is not None and len(cloud_xyz):
        pts, grp = cloud_points_by_panel(cloud_xyz, level_pts)
        fits = fit_centrelines(A, B, pts, grp, leg, panel, "cloud", trim=True, margin=END_MARGIN)
        fits.straight = fit_centrelines(A, B, pts, grp, leg, panel, "cloud", trim=True, margin=END_MARGIN, bow=False)
        return fits
    pts, grp = lattice_points_by_panel(lattice, legs, level_pts)
    return fit_centrelines(A, B, pts, grp, leg, panel, "lattice", trim=False, margin=0.0)
