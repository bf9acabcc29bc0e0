"""Measuring one found item on the cloud's points: a box (panel, radio unit), a dish, an omni antenna.

Every size and centre comes from faces, not from the spread of the points:
noise of ``sigma`` widens a percentile extent by about ``2 x 2 sigma`` (a
10 cm deep panel in 1.5 cm of noise reads 16 cm), while the mean position of
the points on a face is that face's position whatever the noise.

* :func:`measure_box`: each point gets the normal of its neighbourhood; per
  axis of the box, the points whose normal lies along the axis are its two
  faces there (:func:`.shapes.two_faces`), their means the box's extent and
  centre along the axis; the front face's plane (least squares) turns the
  box onto the exact boresight.  An axis whose two faces are not both seen
  falls back to the robust extent less the noise's widening; in a cloud
  noisier than the search assumes (the front face's own scatter,
  :func:`face_scatter`, over :data:`NOISIER` x the noise) to the most likely
  ends of the points' spread in that scatter (:func:`spread_edges`).
* :func:`measure_dish`: the axis is the normal of the rim's best plane (or
  the front cover's); the diameter is twice the rim's radius (the mean radial
  distance of the outermost ring, a shroud's radius); the front face is the
  cover's plane (radome) or the rim's (open dish); a feed horn in front
  belongs to the dish.
* :func:`measure_cylinder`: the axis by principal components, the length
  from its two end caps (or the robust extent), the diameter from the mean
  squared radial distance less twice the noise variance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .shapes import Box, normals, two_faces

#: a point's normal lies along an axis within this
ALONG_COS = 0.85
#: points of a face used for its plane: within this many noise sigmas (at least 2 cm) of it
PLANE_SIGMAS = 2.5


@dataclass
class Measured:
    centre: np.ndarray
    axes: np.ndarray  # rows: length (up), width, depth (boresight)
    size: np.ndarray  # length, width, depth
    faces: int  # axes measured from both faces (0-3)
    residual: float  # RMS distance of the front face's points to its plane (m)
    points: int
    depth_faces: bool = False  # the depth measured between the front and the back face


def point_normals(pts: np.ndarray, cell: float = 0.02, radius: float = 0.05):
    """(normal per point, planarity per point) from the cubes of side ``cell`` around it."""
    from .voxels import voxelize

    vx = voxelize(pts, cell)
    from .voxels import neighbourhood_shape

    vals, vecs, _ = neighbourhood_shape(vx.centre, vx.count, radius)
    plan = (vals[:, 1] - vals[:, 2]) / np.maximum(vals[:, 0], 1e-12)
    return vecs[vx.of_point, 2], plan[vx.of_point]


def _plane(p: np.ndarray):
    c = p.mean(axis=0)
    vals, vecs = np.linalg.eigh(np.cov((p - c).T))
    return c, vecs[:, 0], float(np.sqrt(max(vals[0], 0.0)))


def measure_box(pts: np.ndarray, box: Box, noise: float, outward: np.ndarray | None = None) -> Measured:
    """The box of ``pts`` (the item's points) refined from its faces; ``box`` is the first guess (axes rows
    length, width, depth), ``outward``: the horizontal direction away from the tower (orients the depth axis)."""
    axes = box.axes.copy()
    if outward is not None and axes[2] @ outward < 0:
        axes[2] = -axes[2]
        axes[1] = -axes[1]
    nrm, _ = point_normals(pts)
    centre = box.centre.copy()
    residual = float("nan")
    tol = max(PLANE_SIGMAS * noise, 0.02)
    for _ in range(2):  # the front plane turns the box, then the faces are measured again in the new frame
        q = (pts - centre) @ axes.T
        along = np.abs(nrm @ axes[2]) > ALONG_COS
        lo, hi = two_faces(q[along, 2], noise)
        if hi is None:
            break
        on = along & (np.abs(q[:, 2] - hi) <= tol)
        if on.sum() < 30:
            break
        c, n, residual = _plane(pts[on])
        n = n if n @ axes[2] > 0 else -n
        up = axes[0] - (axes[0] @ n) * n
        up /= np.linalg.norm(up)
        axes = np.stack([up, np.cross(n, up), n])
    q = (pts - centre) @ axes.T
    size = np.zeros(3)
    mid = np.zeros(3)
    faces = 0
    end_tol = max(4 * noise, 0.04)
    spread = []  # the axes measured from the spread of the points, not from two faces
    for k in range(3):
        along = np.abs(nrm @ axes[k]) > ALONG_COS
        lo, hi = two_faces(q[along, k], noise)
        a, b = np.percentile(q[:, k], 1), np.percentile(q[:, k], 99)
        back_ok = lo is not None and abs(lo - a) <= end_tol
        if k == 2:  # in depth the back may have its mount behind it: the front's nearest parallel face
            fb = front_and_back(q[along, 2], noise)
            if fb is not None and abs(fb[1] - b) <= end_tol:
                lo, hi = fb
                back_ok = True
        # faces count only at the ends of the points' extent (an open end -- a panel's member without caps --
        # has none; points turned that way elsewhere, at a mount, are no face)
        if lo is not None and hi is not None and hi - lo > 0.02 and back_ok and abs(hi - b) <= end_tol:
            size[k], mid[k] = hi - lo, 0.5 * (lo + hi)
            faces += 1
        else:  # the ends of an even spread from its 2nd and 98th percentiles (the faces along it do spread
            # evenly over its length; the noise blurs both percentiles alike)
            a, b = np.percentile(q[:, k], 2), np.percentile(q[:, k], 98)
            size[k] = max((b - a) / 0.96, 0.02)
            mid[k] = 0.5 * (a + b)
            spread.append(k)
    if spread and 2 not in spread:  # the front measured from its face: its points' scatter about its plane
        scatter = face_scatter(q[:, 2] - mid[2] - 0.5 * size[2], size[2])
        if scatter is not None and scatter > NOISIER * noise:
            slab = np.abs(q[:, 2] - mid[2]) <= 0.5 * size[2] + 0.1
            for k in spread:
                edges = spread_edges(q[slab, k], scatter, size[k])
                if edges is not None and 0.96 * size[k] - 4.1 * scatter <= edges[1] - edges[0] <= size[k]:
                    size[k], mid[k] = edges[1] - edges[0], 0.5 * (edges[0] + edges[1])
    return Measured(centre + mid @ axes, axes, size, faces, residual, len(pts), 2 not in spread)


#: an axis measured from the points' spread (no two faces seen) in a cloud noisier than the search assumes --
#: the front face's scatter more than this many times the noise -- takes its ends from the edges of the spread
#: (:func:`spread_edges`): the 2nd-98th percentiles reach about two of its sigmas beyond each end (a 0.35 m wide
#: panel in 3 cm of noise read 0.42-0.43 m).  The ends found are kept when they lie within the percentiles' extent
#: and no farther inside it than noise can push a percentile out: the 2nd percentile of any spread blurred by a
#: sigma lies at most 2.05 sigmas below its lower end, so ``(p98 - p2) / 0.96`` is at most ``(w + 4.1 sigma) / 0.96``
NOISIER = 1.5
#: the front face's points whose scatter is taken: within this of its plane (m)
SCATTER_WINDOW_M = 0.06


def face_scatter(d: np.ndarray, depth: float) -> float | None:
    """The noise sigma of a box's points about its front face: ``d`` their offsets from its plane, ``depth`` the
    box's; from those within :data:`SCATTER_WINDOW_M` of the plane and less than half the depth from it (the back
    lies behind), centred on their median: the sigma whose normal spread, cut to that window, has their median
    absolute deviation (the points whose normal lies along the face's would do less well: the noise turns the
    normals of the points it takes farthest); None with fewer than 30 of them."""
    from scipy.special import ndtr

    w = min(SCATTER_WINDOW_M, 0.45 * depth)
    x = d[np.abs(d) <= w]
    if len(x) < 30:
        return None
    x = x - np.median(x)
    x = x[np.abs(x) <= w]
    if len(x) < 30:
        return None
    a = float(np.median(np.abs(x)))
    lo, hi = 0.5 * a, 4.0 * a + 1e-6  # P(|n| < a) = P(|n| < w) / 2 for a normal n of the sigma, by bisection
    for _ in range(40):
        s = 0.5 * (lo + hi)
        if (2 * ndtr(a / s) - 1) > 0.5 * (2 * ndtr(w / s) - 1):
            lo = s
        else:
            hi = s
    return 0.5 * (lo + hi)


def spread_edges(x: np.ndarray, sigma: float, guess: float):
    """(low, high) ends of a box along one axis from its points' positions ``x`` there, in noise ``sigma``: the
    most likely ends of an even spread between them (its two faces across the axis) plus the faces along it at
    its ends (the sides, their share free), blurred by the noise, over a floor of stray points (blobs, a pipe);
    None when the fit fails or takes no side faces and as many stray points as it may (no box's spread)."""
    from scipy.optimize import minimize
    from scipy.special import ndtr

    if len(x) < 50 or sigma <= 0:
        return None
    span = max(float(x.max() - x.min()), 1e-3)
    c0 = float(np.median(x))
    root = np.sqrt(2 * np.pi)
    step = min(0.25 * sigma, 0.005)  # the positions binned: the likelihood over a few hundred bins, not every point
    n = np.bincount(np.floor((x - x.min()) / step).astype(np.int64)).astype(np.float64)
    keep = n > 0
    xb, n = float(x.min()) + (np.flatnonzero(keep) + 0.5) * step, n[keep]

    def nll(th):  # and its gradient
        c, w, m, e = th
        ua, ub = (xb - (c - w / 2)) / sigma, (xb - (c + w / 2)) / sigma
        pa, pb = np.exp(-0.5 * ua * ua) / root, np.exp(-0.5 * ub * ub) / root
        even = (ndtr(ua) - ndtr(ub)) / w
        ends = (pa + pb) / (2 * sigma)
        f = np.maximum((1 - m - e) * even + m * ends + e / span, 1e-300)
        d_even = np.stack([(pb - pa) / (sigma * w), (pa + pb) / (2 * sigma * w) - even / w])
        d_ends = np.stack([(ua * pa + ub * pb) / (2 * sigma * sigma), (ub * pb - ua * pa) / (4 * sigma * sigma)])
        df = np.vstack([(1 - m - e) * d_even + m * d_ends, ends - even, 1 / span - even])
        g = n / f
        return -float(np.sum(n * np.log(f))), -(df @ g)

    # (SLSQP: L-BFGS-B's answers, but L-BFGS-B asks the threaded BLAS at every step -- 20-30 x slower on a busy
    # machine)
    r = minimize(nll, [c0, guess, 0.2, 0.05], method="SLSQP", jac=True,
                 bounds=[(c0 - 0.2, c0 + 0.2), (0.05, 2 * guess + 0.1), (0.0, 0.7), (0.0, 0.5)])
    c, w, m, e = r.x
    if not r.success or (m <= 0.01 and e >= 0.45):
        return None
    return float(c - w / 2), float(c + w / 2)


#: the back face behind a front: at least this share of the front's face points (a bracket or the pipe's
#: front between them holds far fewer)
BACK_SHARE = 0.3


def front_and_back(v: np.ndarray, noise: float, min_points: int = 12):
    """(back, front) mean positions of a box's faces from projections ``v`` on its depth axis (oriented away
    from the tower) of the points whose normal lies along it; None when there are not two faces.  The front
    is the outermost peak of their histogram (smoothed by the noise); the back the nearest peak behind it
    (:data:`MIN_DEPTH_M` to :data:`MAX_DEPTH_M` away) holding :data:`BACK_SHARE` of the front's points: a
    panel's back, not the pipe, the brackets or the arm behind it (which :func:`.shapes.two_faces`, taking
    the extremes, would reach)."""
    if len(v) < 2 * min_points:
        return None
    step = 0.01
    lo = float(v.min())
    bins = np.floor((v - lo) / step).astype(np.int64)
    h = np.bincount(bins).astype(np.float64)
    sig = max(noise, step) / step
    k = np.arange(-int(3 * sig) - 1, int(3 * sig) + 2)
    hs = np.convolve(h, np.exp(-0.5 * (k / sig) ** 2), mode="same")
    w = max(int(round(sig)), 1)
    peaks = [j for j in range(len(hs)) if hs[j] > 0 and hs[j] >= hs[max(j - w, 0):j + w + 1].max()]
    if len(peaks) < 2:
        return None
    top = max(hs[j] for j in peaks)
    front = max(j for j in peaks if hs[j] >= BACK_SHARE * top)
    behind = [j for j in peaks if MIN_DEPTH_M <= (front - j) * step <= MAX_DEPTH_M and hs[j] >= BACK_SHARE * hs[front]]
    if not behind:
        return None
    back = max(behind)
    tol = max(2.5 * noise, 0.02)
    out = []
    for j in (back, front):
        pos = lo + (j + 0.5) * step
        x = v[np.abs(v - pos) <= tol]
        if len(x) < min_points:
            return None
        out.append(float(x.mean()))
    return (out[0], out[1]) if out[1] - out[0] > 0.02 else None


#: a box's depth (front to back face, m)
MIN_DEPTH_M, MAX_DEPTH_M = 0.03, 0.45


def _radial(pts: np.ndarray, c: np.ndarray, b: np.ndarray):
    q = pts - c
    z = q @ b
    return z, np.linalg.norm(q - np.outer(z, b), axis=1)


def _circle_centre(q: np.ndarray, n: np.ndarray) -> np.ndarray:
    """The centre (3-D offset) of the circle through points ``q`` seen along ``n`` (algebraic least squares:
    unbiased on a partial arc, where a centroid moves towards the part seen)."""
    u = np.cross(n, [0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.cross(n, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    x, y = q @ u, q @ v
    A = np.stack([2 * x, 2 * y, np.ones(len(x))], axis=1)
    sol = np.linalg.lstsq(A, x * x + y * y, rcond=None)[0]
    return sol[0] * u + sol[1] * v + ((q @ n).mean()) * n * 0.0


def _disc_radius(pts, c, b, r: np.ndarray, noise: float, sectors: int = 16) -> float:
    """The dish's radius: the outer edge of the last ring (about the axis) whose points lie all around it --
    most of :data:`sectors` directions -- then the 90th percentile of ``r^2`` inside it (points spread evenly
    over a disc have ``r^2`` even in ``[0, R^2]``); a pipe or a stub reaching out beyond the rim fills two
    directions only."""
    q = pts - c
    z = q @ b
    rad = q - np.outer(z, b)
    u = np.cross(b, [0.0, 0.0, 1.0]) if abs(b[2]) < 0.9 else np.cross(b, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(b, u)
    ang = np.arctan2(rad @ v, rad @ u)
    sec = np.floor((ang + np.pi) / (2 * np.pi) * sectors).astype(np.int64) % sectors
    rmax = float(np.percentile(r, 99.5)) if len(r) else 0.0
    dr = max(0.02, rmax / 40)
    ring = np.floor(r / dr).astype(np.int64)
    n_ring = int(ring.max()) + 1 if len(ring) else 0
    cover = np.zeros((n_ring, sectors), dtype=bool)
    cover[ring, sec] = True
    full = cover.mean(axis=1) >= 0.75
    edge = (int(np.flatnonzero(full).max()) + 1) * dr if full.any() else rmax
    inside = r <= edge + 2 * noise
    return float(np.sqrt(max(np.percentile(r[inside] ** 2, 90) / 0.905 - 2 * noise * noise, 1e-4)))


def _bowl_fit(z: np.ndarray, r: np.ndarray, noise: float) -> tuple[float, float]:
    """(vertex, curvature) of the bowl ``z = a + c r^2`` by least squares, points beyond 3 noise (2 cm at least)
    of the fit dropped and the fit repeated (a pipe or a bracket behind the dish goes)."""
    X = np.stack([np.ones(len(z)), r ** 2], axis=1)
    w = np.ones(len(z), dtype=bool)
    coef = np.array([np.percentile(z, 5) if len(z) else 0.0, 0.0])
    for _ in range(4):
        if w.sum() < 10:
            break
        coef = np.linalg.lstsq(X[w], z[w], rcond=None)[0]
        w = np.abs(z - X @ coef) <= max(3 * noise, 0.02)
    return float(coef[0]), float(coef[1])


def _bowl_vertex(z: np.ndarray, r: np.ndarray, noise: float) -> float:
    return _bowl_fit(z, r, noise)[0]


def measure_dish(pts: np.ndarray, axis_guess: np.ndarray, noise: float, outward: np.ndarray | None = None):
    """(centre of the front face, boresight, diameter, depth, radome?) of a dish's points (see the module doc).

    In the dish's frame (``z`` along the boresight, ``r`` from the axis): the rim radius ``R`` from the
    90th percentile of ``r^2`` (points spread evenly over a disc have ``r^2`` even in ``[0, R^2]``); a
    *radome* puts its cover's points (``0.2 R < r < 0.6 R``) in front of the rim ring's, an open dish its
    bowl behind; an open dish's bowl ``z = a + c r^2`` fitted (trimmed least squares) gives the vertex
    ``a`` and the rim's plane ``a + c R^2``; a radome's cover plane is its front, the lowest points of its
    bowl its back, its shroud's radius its size."""
    b = axis_guess / np.linalg.norm(axis_guess)
    if outward is not None and b @ outward < 0:
        b = -b
    c = pts.mean(axis=0)
    tol = max(PLANE_SIGMAS * noise, 0.02)
    R = 0.0
    for _ in range(4):
        z, r = _radial(pts, c, b)
        R = _disc_radius(pts, c, b, r, noise)
        keep = r <= 1.15 * R + 2 * noise
        ring = keep & (r >= 0.8 * R)
        if ring.sum() < 30:
            break
        # the rim's own points: the front of the outer ring (a pipe or a bracket behind the dish is not its rim)
        zr = np.percentile(z[ring], 75)
        ring &= z >= zr - max(0.1 * 2 * R, 3 * noise)
        if ring.sum() < 30:
            break
        rc, n, _ = _plane(pts[ring])
        n = n if n @ b > 0 else -n
        if abs(n @ b) < 0.9:
            break
        c = c + _circle_centre(pts[ring] - c, n)  # the axis through the rim's circle (a part of it is enough)
        b = n
        pts = pts[keep]
    z, r = _radial(pts, c, b)
    R = _disc_radius(pts, c, b, r, noise)
    ring = (r >= 0.85 * R) & (r <= 1.1 * R + 2 * noise)
    mid = (r >= 0.2 * R) & (r <= 0.6 * R)
    if ring.sum() < 10 or mid.sum() < 10:
        return c, b, 2 * R, float(np.percentile(z, 99) - np.percentile(z, 1)), False
    # a radome's cover is level with the front edge of its shroud; an open dish's bowl at 0.6 R lies 0.64 x its
    # depth behind its rim
    # (a share of the points, not a percentile: the struts of an open dish's feed cross the middle in front)
    rim_front = np.percentile(z[ring], 90)
    radome = bool(np.mean(np.abs(z[mid] - rim_front) <= max(2.5 * noise, 0.03)) > 0.3)
    if radome:
        top = float(np.percentile(z[mid], 97))
        cover = mid & (np.abs(z - top) <= tol)
        front = float(np.mean(z[cover])) if cover.sum() >= 10 else top - 1.65 * noise
        behind = (r <= 0.95 * R) & (z < front - 2 * tol)
        back = _bowl_vertex(z[behind], r[behind], noise) if behind.sum() >= 10 else float(np.percentile(z, 1))
        shroud = ring & (z < front - tol) & (z > back)
        diameter = 2 * float(np.mean(r[shroud])) if shroud.sum() >= 20 else 2 * R
    else:
        bowl = (r <= 0.95 * R) & ~((r < 0.2 * R) & (z > np.median(z[ring])))  # the feed horn stands in front
        back, curv = _bowl_fit(z[bowl], r[bowl], noise)
        front = float(back + curv * R * R)
        diameter = 2 * R
    return c + front * b, b, float(diameter), float(max(front - back, 0.02)), radome


def measure_cylinder(pts: np.ndarray, noise: float):
    """(centre, axis, length, diameter) of a cylinder's points (an omni antenna's radome)."""
    c = pts.mean(axis=0)
    vals, vecs = np.linalg.eigh(np.cov((pts - c).T))
    a = vecs[:, 2]
    if a[2] < 0:
        a = -a
    q = pts - c
    t = q @ a
    radial = q - np.outer(t, a)
    # the axis through the section's centre: the mean of the radial offsets (the section is a ring)
    c = c + radial.mean(axis=0)
    q = pts - c
    t = q @ a
    r2 = np.sum((q - np.outer(t, a)) ** 2, axis=1)
    radius = float(np.sqrt(max(np.mean(r2) - 2 * noise * noise, (0.5 * 0.02) ** 2)))
    lo, hi = np.percentile(t, 0.5), np.percentile(t, 99.5)
    length = max(hi - lo - 2 * 1.5 * noise, 0.05)
    return c + 0.5 * (lo + hi) * a, a, float(length), 2 * radius
