"""The pylon's frame: the ground, the body's points, its plan axes (arms along u, line along t).

* **ground** -- a cloud that holds the ground (its lowest metre spreads over
  several times the plan area of the layer 3-6 m up, or holds five times its
  points: an airborne scan's returns are mostly ground) gets a ground plane, robustly fitted through the lowest point of each 2 m cell;
  points within ``ground_band`` of it are dropped and heights are measured
  from it -- when they cover a surface: in cells of three times their plan
  spacing, most occupied cells have six of their eight neighbours occupied
  (ground, in every scan); a lattice's lowest face (chords and braces, a
  girder's bottom lying on the cloud's floor) fills only lines of cells and is
  steel, not ground;
* **body track** -- when there is ground (so vegetation may stand beside the
  body), from 40 % of the height down, slice by slice, the body's plan box is
  the robust extent (3-97 %) of the points inside the box above grown by
  what legs splaying at up to 35 degrees need: trees and bushes beside the
  body fall outside;
* **plan axes** -- the angle at which the body's lower slices have the
  smallest sum of robust extents (a rectangle's sides), searched in half
  degrees; of its two axes the arms lie along the one beyond whose body faces
  (and within the other's) more points lie in the upper half: wires leave the
  arm tips along the other axis, so they do not tip the choice; but where
  points lie far beyond the faces along one axis (20 m, or 0.6 of the
  height: farther than any arm reaches), within the other's, that axis is
  the line (wires running on: a portal's conductors hang between its
  columns, inside its width, and outnumber its beam's ends).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: the body's slices may grow by this much per metre going down (legs splaying at 35 degrees)
SPLAY = math.tan(math.radians(35.0))
#: the body is tracked down from this share of its height (above it: all points; trees are lower)
TRACK_FROM = 0.4
#: robust extent quantiles of a slice (%)
EXTENT_Q = (3.0, 97.0)
#: points this far beyond a body face (m, or this share of the height when more), within the other
#: faces, are wires running on along the line: no arm reaches that far (a 60 m pylon's longest arms end
#: about 20 m from its axis); at least FAR_POINTS of them, twice as many as along the other axis
FAR_M, FAR_SHARE, FAR_POINTS = 20.0, 0.6, 20
#: the ground's points cover a surface: in cells of SURFACE_CELL times their plan spacing, at least
#: SURFACE_SHARE of the occupied cells have SURFACE_NEIGHBOURS of their 8 neighbours occupied (ground 0.95-0.98
#: on every generated scan; a lattice face's chords and braces 0.2-0.3)
SURFACE_CELL, SURFACE_NEIGHBOURS, SURFACE_SHARE = 3.0, 6, 0.5


@dataclass
class Frame:
    """Plan rotation and the ground: ``u = x cos(angle) + y sin(angle)``, ``t = -x sin + y cos``."""

    angle: float
    ground: np.ndarray | None  # (c0, cx, cy): ground height c0 + cx x + cy y, or None
    foot: float  # height of the body's foot (the ground under the axis, else its lowest point)
    top: float  # its highest point

    def to_frame(self, xyz: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.angle), math.sin(self.angle)
        return np.c_[xyz[:, 0] * c + xyz[:, 1] * s, -xyz[:, 0] * s + xyz[:, 1] * c, xyz[:, 2]]

    def from_frame(self, utz: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.angle), math.sin(self.angle)
        utz = np.asarray(utz, dtype=np.float64).reshape(-1, 3)
        return np.c_[utz[:, 0] * c - utz[:, 1] * s, utz[:, 0] * s + utz[:, 1] * c, utz[:, 2]]


def _area(xy: np.ndarray) -> float:
    if len(xy) < 5:
        return 0.0
    lo, hi = np.percentile(xy, [5, 95], axis=0)
    return float(np.prod(np.maximum(hi - lo, 0.5)))


def covers_surface(xy: np.ndarray) -> bool:
    """Whether plan points ``xy`` cover a surface, not lines (see :data:`SURFACE_CELL`)."""
    from scipy.spatial import cKDTree

    if len(xy) < 20:
        return True
    d, _ = cKDTree(xy).query(xy, k=2)
    cell = SURFACE_CELL * max(float(np.median(d[:, 1])), 1e-3)
    ij = np.floor((xy - xy.min(axis=0)) / cell).astype(np.int64) + 1
    width = int(ij[:, 1].max()) + 2
    keys = np.unique(ij[:, 0] * width + ij[:, 1])
    near = np.zeros(len(keys), dtype=np.int64)
    for du in (-1, 0, 1):
        for dt in (-1, 0, 1):
            if du or dt:
                q = keys + du * width + dt
                k = np.clip(np.searchsorted(keys, q), 0, len(keys) - 1)
                near += keys[k] == q
    return bool((near >= SURFACE_NEIGHBOURS).mean() >= SURFACE_SHARE)


def find_ground(xyz: np.ndarray, band: float) -> tuple[np.ndarray | None, np.ndarray]:
    """The ground plane (or None) and the mask of the points on it (when they cover a surface)."""
    z = xyz[:, 2]
    z0 = float(np.percentile(z, 0.5))
    low = z < z0 + 1.0
    mid = (z > z0 + 3.0) & (z < z0 + 6.0)
    wide = _area(xyz[low, :2]) >= 3.0 * max(_area(xyz[mid, :2]), 4.0)
    many = low.sum() >= 5 * max(mid.sum(), 10)  # trees spread the layer above as wide as the ground
    if low.sum() < 20 or not (wide or many):
        return None, np.zeros(len(xyz), dtype=bool)
    cell = np.floor(xyz[:, :2] / 2.0).astype(np.int64)
    _, inv = np.unique(cell, axis=0, return_inverse=True)
    inv = inv.ravel()
    order = np.lexsort((z, inv))
    first = order[np.r_[True, inv[order][1:] != inv[order][:-1]]]  # the lowest point of each cell
    pts = xyz[first]
    w = np.ones(len(pts))
    coef = np.array([z0, 0.0, 0.0])
    A = np.c_[np.ones(len(pts)), pts[:, 0], pts[:, 1]]
    for _ in range(6):  # robust: cells whose lowest point is on an object weigh nothing
        coef = np.linalg.lstsq(A * w[:, None], pts[:, 2] * w, rcond=None)[0]
        r = pts[:, 2] - A @ coef
        scale = max(1.4826 * np.median(np.abs(r)), 0.05)
        w = np.clip(1 - (r / (4.0 * scale)) ** 2, 0, None) ** 2
    h = z - (coef[0] + coef[1] * xyz[:, 0] + coef[2] * xyz[:, 1])
    on = h < band
    if not covers_surface(xyz[on, :2]):  # a lattice's lowest face: steel on lines, no ground
        return None, np.zeros(len(xyz), dtype=bool)
    return coef, on


def track_body(xyz: np.ndarray, foot: float, top: float, slice_height: float) -> np.ndarray:
    """Mask of the points inside the body's box tracked from the top down (see the module doc)."""
    z = xyz[:, 2]
    keep = np.zeros(len(xyz), dtype=bool)
    upper = z > foot + TRACK_FROM * (top - foot)
    if upper.sum() < 10:
        return np.ones(len(xyz), dtype=bool)
    lo, hi = np.percentile(xyz[upper, :2], EXTENT_Q, axis=0)
    keep[upper] = True
    box = (lo, hi)
    edges = np.arange(foot + TRACK_FROM * (top - foot), foot - slice_height, -slice_height)
    for z_hi in edges:
        s = (z <= z_hi) & (z > z_hi - slice_height)
        grow = SPLAY * slice_height + 0.5
        inside = s & np.all(xyz[:, :2] >= box[0] - grow, axis=1) & np.all(xyz[:, :2] <= box[1] + grow, axis=1)
        keep |= inside
        if inside.sum() >= 6:
            lo, hi = np.percentile(xyz[inside, :2], EXTENT_Q, axis=0)
            box = (np.maximum(lo, box[0] - grow), np.minimum(hi, box[1] + grow))
    return keep


def body_angle(xyz: np.ndarray, foot: float, top: float, slice_height: float) -> float:
    """The plan angle (radians, in [0, pi/2)) at which the body's lower slices are smallest."""
    h = xyz[:, 2] - foot
    H = top - foot
    sel = (h > 0.1 * H) & (h < 0.45 * H)
    if sel.sum() < 20:
        sel = h < 0.5 * H
    p, zs = xyz[sel, :2], h[sel]
    sid = np.floor(zs / slice_height).astype(np.int64)
    slices = [np.flatnonzero(sid == k) for k in np.unique(sid)]
    slices = [s for s in slices if len(s) >= 5]
    best, best_a = np.inf, 0.0
    for a in np.radians(np.arange(0.0, 90.0, 0.5)):
        c, s = math.cos(a), math.sin(a)
        u, t = p[:, 0] * c + p[:, 1] * s, -p[:, 0] * s + p[:, 1] * c
        total = 0.0
        for idx in slices:
            lo_u, hi_u = np.percentile(u[idx], EXTENT_Q)
            lo_t, hi_t = np.percentile(t[idx], EXTENT_Q)
            total += (hi_u - lo_u) + (hi_t - lo_t)
        if total < best - 1e-9:
            best, best_a = total, a
    return float(best_a)


def arms_axis(utz: np.ndarray, foot: float, top: float) -> int:
    """0 when the arms run along u, 1 when along t (then the frame turns by 90 degrees)."""
    h = utz[:, 2] - foot
    H = top - foot
    low = (h > 0.1 * H) & (h < 0.45 * H)
    up = h > 0.45 * H
    if low.sum() < 10 or up.sum() < 10:
        return 0
    sid = np.floor(h[low]).astype(np.int64)  # metre slices: the median slice's extent (robust to the few
    ext = []                                  # slices an insulator or a wire reaches into)
    for k in np.unique(sid):
        q = utz[low][sid == k, :2]
        if len(q) >= 4:
            ext.append(np.percentile(q, [5, 95], axis=0))
    if not ext:
        return 0
    lo, hi = np.median(np.array(ext), axis=0)
    c, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    d = np.abs(utz[up, :2] - c) - half
    far = max(FAR_M, FAR_SHARE * H)
    far_u = int(((d[:, 0] > far) & (d[:, 1] < 1.5)).sum())
    far_t = int(((d[:, 1] > far) & (d[:, 0] < 1.5)).sum())
    if max(far_u, far_t) >= FAR_POINTS and max(far_u, far_t) >= 2 * min(far_u, far_t):
        return 1 if far_u > far_t else 0  # wires run on far beyond where any arm ends: that axis is the line
    along_u = int(((d[:, 0] > 1.0) & (d[:, 1] < 1.5)).sum())
    along_t = int(((d[:, 1] > 1.0) & (d[:, 0] < 1.5)).sum())
    return 0 if along_u >= along_t else 1


def pylon_frame(xyz: np.ndarray, slice_height: float, ground_band: float) -> tuple[Frame, np.ndarray, np.ndarray]:
    """The frame, the mask of the ground points and the mask of the body track's points."""
    coef, on_ground = find_ground(xyz, ground_band)
    rest = ~on_ground
    z = xyz[:, 2]
    top = float(z[rest].max()) if rest.any() else float(z.max())
    if coef is not None and rest.any():  # (every point on the ground plane: a flat cloud, no pylon above it)
        centre = np.median(xyz[rest & (z > np.percentile(z[rest], 50)), :2], axis=0)
        foot = float(coef[0] + coef[1] * centre[0] + coef[2] * centre[1])
    else:
        foot = float(np.percentile(z, 0.2))
    # vegetation stands on the ground: without ground, no body track (a class-filtered cloud)
    body = rest & track_body(xyz, foot, top, slice_height) if coef is not None else rest
    angle = body_angle(xyz[body], foot, top, slice_height)
    frame = Frame(angle=angle, ground=coef, foot=foot, top=top)
    if arms_axis(frame.to_frame(xyz[body]), foot, top) == 1:
        frame.angle = angle + math.pi / 2
    return frame, on_ground, body
