"""``fit_structure``: a sparse cloud of a four-legged lattice pylon -> a lattice fitted to its points.

Steps (each in its module):

1. the frame (:mod:`.frame`): the ground (dropped), the body's track, the
   plan axes with the arms along u;
2. the faces and legs (:mod:`.faces`): four faces linear between a knee and
   the top of the lower body, straight above; legs where they meet;
3. the arm levels (:mod:`.arms`), then the faces again without the arm bands,
   then the arms again on the final faces;
4. the body's levels, horizontals, face diagonals and plan braces where the
   points support them, the other panels unresolved (:mod:`.bracing`);
5. the lattice (:mod:`.build`), then the wires (:mod:`.wires`): the points it
   does not explain that run along the line or hang from the arms, with
   their attachment points.

A cloud that is not such a pylon -- fewer than :data:`MIN_POINTS` points, no
body to track, a body leaning more than :data:`MAX_LEAN` (a crane's boom),
faces holding too few of the points inside the body, a squat, flat or pole-thin
body (:data:`MIN_SLENDERNESS`, :data:`MAX_ASPECT`, :data:`MIN_FOOT`), legs mostly far from the
points (:data:`MAX_LEGS_FAR`) -- raises :class:`NotAPylon`, and the
caller keeps the voxel lattice.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..cloud import PointCloud, even_step
from ..lattice import Lattice
from .arms import arm_bands, find_arms
from .bracing import diagonals, horizontals, level_heights, merge_levels, plan_braces
from .build import assemble
from .faces import fit_faces
from .frame import pylon_frame
from .params import SparseParams
from .support import distance_to_segments, sample_segments, support
from .wires import classify_wires

#: a pylon needs at least this many points, spanning at least this height (m)
MIN_POINTS, MIN_HEIGHT = 150, 5.0
#: The faces are searched on an even subset of at most so many body points: an airborne pylon's body holds
#: 10^3 - 10^4, and the search's cost grows with the points (a dense cloud taken for a sparse one -- a
#: cloud in feet read as metres -- would otherwise take minutes).
MAX_FIT_POINTS = 10_000
#: ASPRS class of transmission towers: a classified cloud with these (and others) is fitted on them
PYLON_CLASS = 15


#: a body whose slices' centre moves more than this per metre of height is no pylon (a crane's boom)
MAX_LEAN = 0.15
#: the fitted legs may lie farther than FAR from the points over at most this share of their length
MAX_LEGS_FAR, FAR = 0.5, 0.75
#: a pylon is at least this many times as tall as its foot is wide, and its foot at most this elongated
MIN_SLENDERNESS, MAX_ASPECT = 2.5, 3.0
#: ... and its foot at least this wide both ways (m): a pole is no lattice pylon
MIN_FOOT = 1.0


class NotAPylon(ValueError):
    """The cloud does not look like a four-legged lattice pylon (the message says why)."""


@dataclass
class StructureFit:
    lattice: Lattice
    report: dict = field(default_factory=dict)
    labels: np.ndarray | None = None  # per point of the fitted cloud: 0 structure, 1 conductor, 2 insulator,
    # 3 unexplained, 4 ground, 5 other class (left out)


def _points(cloud: PointCloud) -> tuple[np.ndarray, np.ndarray, str]:
    """The points to fit (mask over the cloud) and why: class 15 when the cloud is classified with others."""
    cls = cloud.classification
    if cls is not None and len(cls) == len(cloud):
        codes = np.unique(cls)
        if PYLON_CLASS in codes and len(codes) > 1 and (cls == PYLON_CLASS).sum() >= MIN_POINTS:
            return cls == PYLON_CLASS, f"the points of class {PYLON_CLASS} (transmission tower) of a classified cloud"
    return np.ones(len(cloud), dtype=bool), "all points"


#: points apart from the tower (a tree, a bush beside it, a vehicle) are left out: the 26-connected parts of
#: the points in cubes of this side (m), all but the one of the greatest height span
APART_CUBE = 1.0


def fitted_mask(cloud: PointCloud, params: SparseParams | None = None, exclude: np.ndarray | None = None
                ) -> tuple[np.ndarray, str]:
    """Which points of ``cloud`` a sparse cloud's lattice is made of and judged on, and in words: a classified
    cloud's pylon class (else every point), without the ground (:func:`.frame.find_ground`), without the points
    ``exclude`` says (a mask over the cloud: the structure fit's conductors, say) and without the parts then
    apart from the tower (:data:`APART_CUBE`: trees, bushes, vehicles -- a tree a conductor touched among
    them; the tower is the part of the greatest height span)."""
    from ..voxel_parts import voxel_labels
    from .frame import find_ground

    p = (params or SparseParams()).check()
    use, which = _points(cloud)
    idx = np.flatnonzero(use)
    xyz = cloud.xyz[idx]
    if len(xyz) >= MIN_POINTS:
        _, on_ground = find_ground(xyz, p.ground_band)
        if on_ground.any() and (~on_ground).sum() >= MIN_POINTS:
            idx, xyz = idx[~on_ground], xyz[~on_ground]
            which += ", the ground left out"
    if exclude is not None:
        drop = np.asarray(exclude, dtype=bool)[idx]
        if drop.any() and (~drop).sum() >= MIN_POINTS:
            idx, xyz = idx[~drop], xyz[~drop]
            which += f", {int(drop.sum())} point{'' if drop.sum() == 1 else 's'} of wires left out"
    if len(xyz) >= MIN_POINTS:
        cubes = np.floor((xyz - xyz.min(axis=0)) / APART_CUBE).astype(np.int64)
        ijk, inv = np.unique(cubes, axis=0, return_inverse=True)
        lab = voxel_labels(ijk)[inv.ravel()]
        if lab.max() > 0:  # the tower is the tallest thing in its cloud (trees beside it are lower)
            k = lab.max() + 1
            top = np.full(k, -np.inf)
            low = np.full(k, np.inf)
            np.maximum.at(top, lab, xyz[:, 2])
            np.minimum.at(low, lab, xyz[:, 2])
            keep = lab == int(np.argmax(top - low))
            if keep.sum() >= MIN_POINTS:
                which += f", {int((~keep).sum())} points apart from the tower left out"
                idx = idx[keep]
    mask = np.zeros(len(cloud), dtype=bool)
    mask[idx] = True
    return mask, which


def fitted_points(cloud: PointCloud, params: SparseParams | None = None) -> tuple[np.ndarray, str, float]:
    """The points a sparse cloud's lattice is made of and judged on (:func:`fitted_mask`): (local xyz, which
    points in words, their spacing in metres, 0 when there are too few to measure)."""
    from ..autoparams import measure_spacing

    mask, which = fitted_mask(cloud, params)
    xyz = cloud.xyz[mask]
    spacing = measure_spacing(xyz) if len(xyz) >= 2 else 0.0
    return xyz, which, float(spacing)


def fit_structure(cloud: PointCloud, spacing: float | None = None, params: SparseParams | None = None) -> StructureFit:
    """The structure of the pylon in ``cloud`` (local coordinates); ``spacing``: the point spacing of the
    points fitted (m), None: measured on them (:func:`towerskel.core.autoparams.measure_spacing`).
    Raises :class:`NotAPylon` for a cloud that is not one (also where a degenerate cloud leaves a step
    without the points it needs)."""
    p = (params or SparseParams()).check()
    try:
        return _fit(cloud, spacing, p)
    except NotAPylon:
        raise
    except (ValueError, IndexError, np.linalg.LinAlgError) as exc:
        raise NotAPylon(f"the points do not hold a pylon's structure ({type(exc).__name__}: {exc})") from None


def _fit(cloud: PointCloud, spacing: float | None, p: SparseParams) -> StructureFit:
    t0 = time.perf_counter()
    use, which = _points(cloud)
    xyz = cloud.xyz[use]
    if len(xyz) < MIN_POINTS:
        raise NotAPylon(f"{len(xyz)} points: a pylon's structure needs at least {MIN_POINTS}")
    if float(np.ptp(xyz[:, 2])) < MIN_HEIGHT:
        raise NotAPylon(f"the points span {np.ptp(xyz[:, 2]):.1f} m in height: a pylon is at least {MIN_HEIGHT:g} m tall")
    if spacing is None:
        from ..autoparams import measure_spacing

        spacing = measure_spacing(xyz)
    frame, on_ground, body = pylon_frame(xyz, p.slice_height, p.ground_band)
    if body.sum() < MIN_POINTS // 2 or frame.top - frame.foot < MIN_HEIGHT:
        raise NotAPylon(f"no body of a tower (at least {MIN_HEIGHT:g} m tall) to follow in the points")
    utz = frame.to_frame(xyz)
    rest = ~on_ground
    body_utz = utz[body & rest]
    face_utz = body_utz[:: even_step(len(body_utz), MAX_FIT_POINTS)]  # the face search: a bounded cost
    try:
        faces = fit_faces(face_utz, frame.foot, frame.top, p, ground=frame.ground is not None)
        levels = find_arms(utz[rest], faces, p, spacing, faces.lower_top)
        faces = fit_faces(face_utz, frame.foot, frame.top, p, arm_bands(levels, p.arm_band),
                          ground=frame.ground is not None)
    except ValueError as exc:
        raise NotAPylon(f"no four faces of a body: {exc}") from None
    levels = find_arms(utz[rest], faces, p, spacing, faces.lower_top)
    bands = arm_bands(levels, p.arm_band)
    lean = _lean(body_utz, frame.foot, frame.top)
    if lean > MAX_LEAN:
        raise NotAPylon(f"the body leans {lean:.2f} m per metre of height (a pylon stands upright: at most {MAX_LEAN:g})")
    share = _face_share(body_utz, faces)
    if share < p.min_face_share:
        raise NotAPylon(f"only {100 * share:.0f} % of the body's points lie on its four faces "
                        f"(a four-legged pylon has at least {100 * p.min_face_share:.0f} %)")
    top = _body_top(body_utz, faces, frame.top)
    foot_section = 2 * faces.half([frame.foot])[0]
    if top - frame.foot < MIN_SLENDERNESS * foot_section.max() or foot_section.min() < MIN_FOOT or \
            foot_section.max() > MAX_ASPECT * max(foot_section.min(), 1e-6):
        raise NotAPylon(f"a body {top - frame.foot:.1f} m tall on a foot of {foot_section[0]:.1f} x {foot_section[1]:.1f} m "
                        f"is no pylon (at least {MIN_SLENDERNESS:g} times as tall as wide, the foot at least "
                        f"{MIN_FOOT:g} m wide and at most {MAX_ASPECT:g} times as long as wide)")
    radius, step = p.radius(spacing), p.support_step
    fixed = [frame.foot, top, *[lev.height for lev in levels],
             *[k for k in faces.knots if frame.foot < k < top]]
    found = level_heights(body_utz, faces, bands, frame.foot, top)
    z_levels = merge_levels(found, fixed)
    tree = cKDTree(utz[rest])
    kept_h = horizontals(tree, faces, z_levels, radius, step, p.support_share)
    panels = diagonals(utz[rest], faces, z_levels, kept_h, radius, step, p.support_share)
    plan = plan_braces(tree, faces, z_levels, kept_h, radius, step, p.support_share)
    bottoms = _bottom_chords(tree, faces, levels, radius, step, p.support_share)
    lattice = assemble(faces, frame.foot, top, z_levels, kept_h, panels, plan, levels, frame, cloud.offset,
                       bottoms)
    legs_far = _legs_far(lattice, xyz[rest])
    if legs_far > MAX_LEGS_FAR:
        raise NotAPylon(f"{100 * legs_far:.0f} % of the fitted legs' length lies more than {FAR:g} m from the points "
                        f"(a pylon's legs: at most {100 * MAX_LEGS_FAR:.0f} %)")
    # the wires: what the lattice does not explain (frame coordinates of its nodes)
    lat_utz = frame.to_frame(lattice.nodes)
    dist = distance_to_segments(utz[rest], lat_utz[lattice.edges[:, 0]], lat_utz[lattice.edges[:, 1]])
    wire_label, attachments = classify_wires(utz[rest], dist, faces, levels, top, p)
    labels = np.full(len(cloud), 5, dtype=np.int8)
    sub = np.full(len(xyz), 4, dtype=np.int8)
    sub[rest] = wire_label
    labels[use] = sub
    for a in attachments:
        a["position"] = (frame.from_frame(np.array(a["position"]))[0] + cloud.offset).tolist()
        if a["clamp"] is not None:
            a["clamp"] = (frame.from_frame(np.array(a["clamp"]))[0] + cloud.offset).tolist()
    report = _report(frame, faces, top, levels, z_levels, kept_h, panels, plan, attachments, labels, which,
                     share, p, spacing, cloud.offset)
    report["face_search_points"] = int(len(face_utz))
    report["seconds"] = round(time.perf_counter() - t0, 3)
    lattice.meta = {"stage": "structure fit", "structure": report,
                    "classification": {"axis": [0.0, 0.0, 1.0], "legs": 4,
                                       "legs_height": [float(frame.foot), float(top)]}}
    return StructureFit(lattice=lattice, report=report, labels=labels)


def _bottom_chords(tree, faces, levels, radius, step, share) -> set:
    """(level, side) of the arms whose bottom chords (legs at the bottom band to the tip) are supported."""
    out = set()
    for li, lev in enumerate(levels):
        if lev.bottom is None:
            continue
        for arm in lev.arms:
            legs = (0, 1) if arm.side > 0 else (3, 2)
            a = np.array([faces.corner(leg, [lev.bottom])[0] for leg in legs])
            b = np.array([[arm.tip, t, lev.height] for t in arm.tip_t])
            s, _ = support(tree, a, b, radius, step, trim=0.3)
            if np.all(s >= share):
                out.add((li, arm.side))
    return out


def _face_share(utz: np.ndarray, faces) -> float:
    """Of the body's points inside its section grown by a metre, the share within half a metre of a face."""
    out = faces.outside(utz)
    inside = out.max(axis=1) < 1.0
    near = (np.abs(out) < 0.5).any(axis=1) & (out.max(axis=1) < 0.5)
    return float(near[inside].mean()) if inside.any() else 0.0


def _legs_far(lattice: Lattice, xyz: np.ndarray) -> float:
    """Share of the length of the lattice's legs farther than FAR from the points."""
    legs = np.array([c == "leg" for c in lattice.edge_class])
    if not legs.any():
        return 1.0
    pts, _ = sample_segments(lattice.nodes[lattice.edges[legs, 0]], lattice.nodes[lattice.edges[legs, 1]], 0.1)
    d, _ = cKDTree(xyz).query(pts, distance_upper_bound=FAR)
    return float((~np.isfinite(d)).mean())


def _lean(utz: np.ndarray, foot: float, top: float) -> float:
    """How far the centre of the body's slices (metre slices of its lower 60 %) moves per metre of height."""
    h = utz[:, 2] - foot
    sel = h < 0.6 * (top - foot)
    sid = np.floor(h[sel]).astype(np.int64)
    rows = []
    for k in np.unique(sid):
        q = utz[sel][sid == k]
        if len(q) >= 4:
            lo, hi = np.percentile(q[:, :2], [10, 90], axis=0)
            rows.append((k + 0.5, *(0.5 * (lo + hi))))
    if len(rows) < 4:
        return 0.0
    r = np.array(rows)
    A = np.c_[np.ones(len(r)), r[:, 0]]
    slope = np.linalg.lstsq(A, r[:, 1:], rcond=None)[0][1]
    return float(np.hypot(*slope))


def _body_top(utz: np.ndarray, faces, top: float) -> float:
    """The legs' top: the highest of the body's points inside the section grown by half a metre."""
    inside = faces.outside(utz).max(axis=1) < 0.5
    return float(utz[inside, 2].max()) if inside.any() else float(top)


def _report(frame, faces, top, levels, z_levels, kept_h, panels, plan, attachments, labels, which, share, p,
            spacing, offset) -> dict:
    def glob(utz):
        return (frame.from_frame(np.asarray(utz, dtype=np.float64)) + offset).tolist()

    sec_foot, sec_top = 2 * faces.half([frame.foot])[0], 2 * faces.half([top])[0]
    arms = []
    for lev in levels:
        sides = []
        for a in lev.arms:
            axis_u = float(faces.centre([lev.height])[0][0])
            sides.append({"side": "u+" if a.side > 0 else "u-", "span_from_axis_m": round(abs(a.tip - axis_u), 3),
                          "reach_from_face_m": round(a.reach, 3), "points": a.points,
                          "tip": glob([[a.tip, 0.5 * sum(a.tip_t), lev.height]])[0],
                          "tip_width_m": round(a.tip_t[1] - a.tip_t[0], 3)})
        arms.append({"height_m": round(lev.height - frame.foot, 3), "sides": sides,
                     "bottom_m": None if lev.bottom is None else round(lev.bottom - frame.foot, 3)})
    counts = {k: int(v) for k, v in zip(*np.unique([pn.bracing for pn in panels], return_counts=True))} \
        if panels else {}
    return {
        "method": "sparse structure fit",
        "points_used": which,
        "ground": frame.ground is not None,
        "frame": {"arms_azimuth_deg": round(float(np.degrees(frame.angle)) % 360.0, 2),
                  "foot": float(frame.foot), "top": float(top)},
        "body": {"height_m": round(top - frame.foot, 3), "knee_m": round(faces.knee - frame.foot, 3),
                 "lower_body_top_m": round(faces.lower_top - frame.foot, 3),
                 "section_at_foot_m": [round(float(v), 3) for v in sec_foot],
                 "section_at_top_m": [round(float(v), 3) for v in sec_top],
                 "face_points_share": round(share, 3), "knots_m": [round(float(k - frame.foot), 3) for k in faces.knots]},
        "arm_levels": arms,
        "levels_m": [round(z - frame.foot, 3) for z in z_levels],
        "horizontals": len(kept_h),
        "plan_levels_m": [round(z_levels[k] - frame.foot, 3) for k in plan],
        "panels": [{"face": pn.face, "z_m": [round(pn.z[0] - frame.foot, 3), round(pn.z[1] - frame.foot, 3)],
                    "bracing": pn.bracing, "support": list(pn.share)} for pn in panels],
        "panel_bracing": counts,
        "attachments": attachments,
        "wire_points": int(((labels == 1) | (labels == 2)).sum()),
        "unexplained_points": int((labels == 3).sum()),
        "ground_points": int((labels == 4).sum()),
        "spacing_m": round(float(spacing), 4),
        "params": p.as_dict(),
    }
