"""Member classes from the tower's axis, legs and faces.

Rules (angles in degrees, lengths in metres; the tuning is in :class:`CleanParams`):

1. **Axis**: start from the cloud's principal axis when the cloud is clearly
   elongated (``axis_elongation``; else the z axis), then take the
   length-weighted principal direction of the members within 25 degrees of
   it, then within 15 (``axis_refine_angles``).  The axis need not be vertical.
2. **Legs** (:mod:`.legs`): a leg is put together from its pieces, so that one
   broken by gaps, fitted panel by panel or missing for a stretch is still one leg.

   a. *Chains*: near-axis members (within ``leg_angle``) are chained up the
      tower: a member continues the one below it from its top node (the
      straightest when several leave it), or across a gap of up to
      ``leg_gap_share`` of the height when each one's line passes within
      ``face_tolerance`` of the other's end; a chain never turns by
      ``leg_angle`` or more.
   b. *Outside*: a chain spanning at least ``hull_window_min`` lies on the
      outside of the section when ``leg_hull_share`` of its length is on the
      plan convex hull of the tall chains (``leg_span_share`` of the tallest)
      at its height: the pole and the ladder rails are inside.
   c. *Azimuth and distance*: about the axis line (the straight line through
      the cloud's mean plan position in slabs across the axis) a leg keeps its
      azimuth: a chain is cut where it turns by more than ``leg_merge_angle``
      (a long diagonal nearly along the axis, from one leg to the next, is no
      leg); and a leg stands about as far from the axis as the others (not a
      ladder rail where a leg is missing, nor the pole on the top).
   d. *One leg per azimuth*: pieces within ``leg_merge_angle`` of the longest
      one's azimuth are one leg, the pieces at least ``leg_piece_length`` long
      joined first while each lies on the leg so far (within ``face_tolerance``,
      plus ``tan(leg_angle)`` per metre of height from its nearest node), then
      the shorter ones beyond its ends; a leg is kept when it spans at least
      ``leg_span_share`` of the tallest leg's height.  Every near-axis member
      lying along a leg is part of it.  Faces need three legs side by side
      over ``leg_span_share`` of that height.
3. **Faces**: the planes through two legs adjacent in azimuth.  A member with
   both ends within ``face_tolerance`` of a face (and between its legs) is a
   *horizontal* when it is within ``horizontal_angle`` of the plane across
   the axis with both ends at one height (within ``face_tolerance``: the
   diagonal of a wide, low panel is flat too, but rises by the panel's
   height), else a *diagonal*.
4. **Plan**: a member across the axis (within ``horizontal_angle``) inside the
   section whose line passes near the axis (``plan_axis_share``) or ends at a leg.
5. **Arm**: a member neither leg nor in a face whose middle lies outside the
   section by more than ``face_tolerance`` (above the legs' top: outside their
   section at the top), above the lowest quarter of the legs' height
   (:data:`ARM_LOW_SHARE`; low down, outside the section, stand the ground's
   skeleton and the fence), in a part of such members (joined at their nodes)
   reaching :data:`ARM_REACH` or more beyond the section: a pylon's cross-arms
   and beam (a telecom tower's mounts and platforms reach less).  Where more
   than :data:`OUTSIDE_LOW_MAX` of the members' length in the legs' lowest
   quarter lies outside the section, the legs found do not outline the body
   (three legs of four make a triangle) and no member is an arm for lying
   outside it.
6. **Other**: everything else: above the legs' top inside their section, below
   their foot, or inside the section but not in a face (pole, peak, antennas,
   ladder, cables).

A finished lattice whose legs are known (the sparse path's: the legs of the
fitted pylon, braces added after the classification and labelled by their
slope alone) gets its classes again (:func:`lattice_classes`): the legs found
among its leg members and every member near the axis (the axis of the
finished lattice), then rules 3-6; above the legs' top and below their foot
a member its slope classed keeps that class (no face judges it there: the
braces of a wine-glass head's columns, the body below legs found from
half-way up), and where the legs found do not outline the body every class
stays as it was.

The ground's skeleton at the legs' foot is dropped afterwards, by the cleaning
(``drop_ground``), from the classes and the legs' height range found here.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np

from ..components import component_labels
from .frame import TowerFrame, edge_directions, tower_frame
from .geometry import unit
from .legs import Legs, axis_points, find_legs, side_by_side
from .params import CleanParams

#: the cloud stands for the tower in the first guess of the axis when it has more points than this
#: (else the lattice's nodes do)
_MIN_CLOUD_POINTS = 100
#: fewer points than this give no principal direction worth taking (the z axis is the first guess)
_MIN_AXIS_POINTS = 10
#: an arm member's middle lies above this share of the legs' height range (a conductor hangs well clear of
#: the ground: the lowest arms of the generated families stand at 0.43-0.89 of the height; outside the
#: section lower down stand the ground's skeleton, trees and the fence round the base)
ARM_LOW_SHARE = 0.25
#: an arm reaches at least this far beyond the body's section (m): a conductor's cross-arm holds its phase
#: clear of the body (the generated pylons' shortest, a barrel's earth-wire arm, reaches 2.4 m); a telecom
#: tower's mounts, side arms and platforms (the busy-telecom preset's reach 1.9 m at most) stay other
ARM_REACH = 2.2
#: more than this share of the members low down outside the legs' section: the legs found do not outline the
#: body, and no member is called an arm for lying outside it
OUTSIDE_LOW_MAX = 0.25
_NO_ARMS = "the legs found leave members low down outside their section: no arms"
_NO_FACES = "fewer than 3 legs found: faces not built"
_NO_SECTION = "fewer than 3 legs side by side: faces not built"


# ------------------------------------------------------------------ axis
def _principal(dirs, w):
    T = (dirs[:, :, None] * dirs[:, None, :] * w[:, None, None]).sum(axis=0)
    vals, vecs = np.linalg.eigh(T)
    return vecs[:, 2]


def _tower_axis(nodes, edges, cloud_xyz, p: CleanParams):
    """The tower axis (unit, pointing up): ``p.axis`` when given, else estimated (rule 1)."""
    if p.axis is not None:
        g = np.asarray(p.axis, dtype=np.float64)
        a = unit(g / np.abs(g).max())  # scaled first: (1e300, 0, 1) is a direction too
        return a if a[2] >= 0 else -a
    a = np.array([0.0, 0.0, 1.0])
    pts = cloud_xyz if cloud_xyz is not None and len(cloud_xyz) > _MIN_CLOUD_POINTS else nodes
    if len(pts) > _MIN_AXIS_POINTS:
        sub = pts[:: max(1, len(pts) // p.axis_sample_points)]
        c = sub - sub.mean(axis=0)
        vals, vecs = np.linalg.eigh(c.T @ c / len(c))
        if vals[2] > p.axis_elongation * vals[1]:
            a = vecs[:, 2]
    if a[2] < 0:
        a = -a
    L, u = edge_directions(nodes, edges)
    for lim in p.axis_refine_angles:
        sel = np.abs(u @ a) > np.cos(np.radians(lim))
        if sel.sum() < 2:
            break
        a = _principal(u[sel], L[sel])
        if a[2] < 0:
            a = -a
    return unit(a)


def estimate_axis(nodes, edges, cloud_xyz=None, given=None):
    """The tower axis (unit, pointing up): ``given`` when not None, else estimated
    from the cloud and the edges with the default tuning of :class:`CleanParams`."""
    return _tower_axis(nodes, edges, cloud_xyz, CleanParams(axis=given))


# ------------------------------------------------------------------ faces and braces
def _in_face(legs: Legs, ha, Pa, hb, Pb, tol):
    """Edges (ends at heights ha / hb, plan Pa / Pb) with both ends within ``tol`` of a face, between its legs."""
    in_face = np.zeros(len(ha), dtype=bool)
    for f in range(legs.n):
        g = (f + 1) % legs.n
        ok = np.ones(len(ha), dtype=bool)
        for hh, pp in ((ha, Pa), (hb, Pb)):
            A, B = legs.at(f, hh), legs.at(g, hh)
            s = B - A
            sl = np.linalg.norm(s, axis=1)
            sn = s / np.maximum(sl, 1e-12)[:, None]
            rel = pp - A
            t = (rel * sn).sum(axis=1)
            dist = np.abs(rel[:, 0] * sn[:, 1] - rel[:, 1] * sn[:, 0])
            ok &= (dist <= tol) & (t >= -tol) & (t <= sl + tol)
        in_face |= ok
    return in_face


def _beyond_section(legs: Legs, hh, pp):
    """How far points (heights hh, plan pp) lie outside the polygon of the legs at their height (m; negative
    inside): the most any face's line has them on its outer side."""
    # legs are sorted by increasing azimuth: the polygon is counter-clockwise, interior on the left
    out = np.full(len(hh), -np.inf)
    for f in range(legs.n):
        A, B = legs.at(f, hh), legs.at((f + 1) % legs.n, hh)
        s = B - A
        rel = pp - A
        cross = s[:, 0] * rel[:, 1] - s[:, 1] * rel[:, 0]
        out = np.maximum(out, -cross / np.maximum(np.linalg.norm(s, axis=1), 1e-12))
    return out


def _inside_section(legs: Legs, hh, pp, tol):
    """Points (heights hh, plan pp) within the polygon of the legs at their height, plus ``tol``."""
    return _beyond_section(legs, hh, pp) <= tol


def _plan_line(legs: Legs, ha, Pa, hb, Pb, ends_at_leg, p: CleanParams):
    """Edges whose plan line passes near the axis, or that end at a leg (rule 4, without the angle)."""
    hmid = 0.5 * (ha + hb)
    c_mid = legs.centre(hmid)
    ud = Pb - Pa
    udn = ud / np.maximum(np.linalg.norm(ud, axis=1), 1e-12)[:, None]
    rel = c_mid - Pa
    axis_dist = np.abs(rel[:, 0] * udn[:, 1] - rel[:, 1] * udn[:, 0])
    sec = np.linalg.norm(legs.at(0, hmid) - c_mid, axis=1)
    near_axis_line = axis_dist <= np.maximum(p.face_tolerance, p.plan_axis_share * sec)
    return near_axis_line | ends_at_leg


def _classify_braces(edges, fr: TowerFrame, legs: Legs, rest, leg_edges, leg_h_lo, leg_h_hi, p: CleanParams):
    """Class of the non-leg edges ``rest``: horizontal, diagonal, plan or other (rules 3-5)."""
    tol = p.face_tolerance
    h, P = fr.h, fr.P
    ha, hb = h[edges[rest, 0]], h[edges[rest, 1]]
    Pa, Pb = P[edges[rest, 0]], P[edges[rest, 1]]
    inside_h = (np.minimum(ha, hb) >= leg_h_lo - tol) & (np.maximum(ha, hb) <= leg_h_hi + tol)
    elev = np.degrees(np.arcsin(np.clip(np.abs(fr.u[rest] @ fr.a), 0, 1)))
    flat = elev < p.horizontal_angle
    level = flat & (np.abs(hb - ha) <= tol)  # both ends at one height: not a shallow diagonal
    in_face = _in_face(legs, ha, Pa, hb, Pb, tol)
    ins = _inside_section(legs, ha, Pa, tol) & _inside_section(legs, hb, Pb, tol)
    leg_nodes = np.unique(edges[leg_edges].ravel())
    at_leg = np.isin(edges[rest, 0], leg_nodes) | np.isin(edges[rest, 1], leg_nodes)
    plan_line = _plan_line(legs, ha, Pa, hb, Pb, at_leg, p)
    cls = np.where(inside_h & in_face, np.where(level, "horizontal", "diagonal"), "other")
    return np.where(inside_h & ~in_face & flat & ins & plan_line, "plan", cls)


def _arms(edges, fr: TowerFrame, legs: Legs, cand, leg_h_lo, leg_h_hi, tol):
    """Which of the edges ``cand`` are arm members (rule 5): the middle outside the section by more than ``tol``
    (above the legs' top, their section at the top), above the lowest part of the legs' height, in a part of
    such edges (joined at their nodes) that reaches :data:`ARM_REACH` or more beyond the section."""
    hm = fr.hm[cand]
    clip = (leg_h_lo, leg_h_hi)
    out = ~_inside_section(legs, np.clip(hm, *clip), fr.Pm[cand], tol)
    out &= hm >= leg_h_lo + ARM_LOW_SHARE * (leg_h_hi - leg_h_lo)
    if not out.any():
        return out
    nid, inv = np.unique(edges[cand[out]].ravel(), return_inverse=True)
    pairs = inv.reshape(-1, 2)
    part = component_labels(len(nid), pairs)
    reach = np.full(part.max() + 1, -np.inf)
    np.maximum.at(reach, part, _beyond_section(legs, np.clip(fr.h[nid], *clip), fr.P[nid]))
    out[np.flatnonzero(out)] = reach[part[pairs[:, 0]]] >= ARM_REACH
    return out


def _outside_low(fr: TowerFrame, legs: Legs, rest, leg_h_lo, leg_h_hi, tol) -> float:
    """Share of the length of the edges ``rest`` in the legs' lowest part (:data:`ARM_LOW_SHARE`, above the
    ground band ``tol``) whose middle lies outside the section by more than ``tol``: near 0 where the legs
    found outline the body, large where a leg is missing (three legs of four make a triangle half a face
    of the body lies outside)."""
    hm = fr.hm[rest]
    low = (hm > leg_h_lo + tol) & (hm < leg_h_lo + ARM_LOW_SHARE * (leg_h_hi - leg_h_lo))
    if not low.any():
        return 0.0
    out = ~_inside_section(legs, hm[low], fr.Pm[rest][low], tol)
    L = fr.L[rest][low]
    return float(L[out].sum() / max(L.sum(), 1e-12))


def _body_classes(edges, fr: TowerFrame, legs: Legs, classes, leg_edges, p: CleanParams, info: dict):
    """``classes`` with the non-leg edges classed from the legs ``legs`` (made of ``leg_edges``): rules 3-6
    (``info`` receives the legs' height range and the share outside the section low down).  Returns the
    classes."""
    leg_h = fr.h[edges[leg_edges]]
    leg_h_lo, leg_h_hi = float(leg_h.min()), float(leg_h.max())
    info["legs_height"] = [leg_h_lo, leg_h_hi]
    rest = np.flatnonzero(classes != "leg")
    classes[rest] = _classify_braces(edges, fr, legs, rest, leg_edges, leg_h_lo, leg_h_hi, p)
    low = _outside_low(fr, legs, rest, leg_h_lo, leg_h_hi, p.face_tolerance)
    info["outside_low"] = round(low, 3)
    if low <= OUTSIDE_LOW_MAX:
        other = rest[classes[rest] == "other"]
        classes[other[_arms(edges, fr, legs, other, leg_h_lo, leg_h_hi, p.face_tolerance)]] = "arm"
    else:
        info["arms_note"] = _NO_ARMS
    return classes


# ------------------------------------------------------------------ all together
def _section(edges, fr: TowerFrame, idx, points, p: CleanParams, info: dict, along: bool = True):
    """The legs among the near-axis edges ``idx`` (rule 2; ``points``: :func:`.legs.axis_points`) and their
    edges, with ``along`` every near-axis edge along a leg among them (a piece left out of its chains); the
    legs None when fewer than three stand side by side (no faces: ``info["note"]`` says why).
    ``info["legs"]``: how many."""
    leg_sets = find_legs(edges, fr, idx, points, p)
    info["legs"] = len(leg_sets)
    if not leg_sets:
        return None, np.zeros(0, dtype=np.int64)
    leg_edges = np.concatenate(leg_sets)
    if len(leg_sets) < 3:
        info["note"] = _NO_FACES
        return None, leg_edges
    spans = np.array([[fr.h[edges[ks]].min(), fr.h[edges[ks]].max()] for ks in leg_sets])
    if side_by_side(spans, 3) < p.leg_span_share * float(np.ptp(spans, axis=1).max()):
        info["note"] = _NO_SECTION  # pieces of one skeleton line up a narrow body, say
        return None, leg_edges
    legs = Legs.of(edges, fr, leg_sets, p)
    return legs, np.union1d(leg_edges, idx[legs.along(edges, fr, idx, p.face_tolerance)]) if along else leg_edges


def classify_members(nodes, edges, emem, members, cloud_xyz=None, params=None, detail=None):
    """Class of every output edge, and a dict describing the tower found.

    ``detail``: a dict that, when the faces are built, receives the tower frame (``"frame"``), the
    legs (``"legs"``, a :class:`.legs.Legs`) and their height range (``"legs_height"``)."""
    classes = np.array(["other"] * len(edges), dtype=object)
    a = _tower_axis(nodes, edges, cloud_xyz, params)
    fr = tower_frame(nodes, edges, a)
    info = {"axis": a.tolist(), "legs": 0}
    idx = np.flatnonzero(np.abs(fr.u @ a) > np.cos(np.radians(params.leg_angle)))
    if len(idx) == 0:
        return list(classes), info
    legs, leg_edges = _section(edges, fr, idx, axis_points(nodes, edges, fr, cloud_xyz), params, info)
    classes[leg_edges] = "leg"
    if legs is None:
        return list(classes), info
    classes = _body_classes(edges, fr, legs, classes, leg_edges, params, info)
    leg_h_lo, leg_h_hi = info["legs_height"]
    info["faces"] = legs.n
    if detail is not None:
        detail.update(frame=fr, legs=legs, legs_height=(leg_h_lo, leg_h_hi))
    return list(classes), info


def lattice_classes(nodes, edges, classes, cloud_xyz=None, params=None):
    """The classes of a finished lattice whose legs are known (its ``leg`` edges; the sparse path's, with braces
    added after its classification and labelled by their slope): the legs found among its leg members and the
    members near the axis, then rules 3-6 (the module's last paragraph); every leg member stays a leg.  Returns
    (classes, a dict: ``legs`` found, ``faces``, ``legs_height``, ``outside_low``, ``arms``); the classes
    unchanged when fewer than three legs stand side by side or the legs found do not outline the body."""
    p = params or CleanParams()
    cls = np.array(list(classes), dtype=object)
    if not (cls == "leg").any():
        return list(cls), {"legs": 0}
    a = _tower_axis(nodes, edges, cloud_xyz, p)
    fr = tower_frame(nodes, edges, a)
    # the legs known and every member near the axis: a leg the first classification missed (its axis tilted by
    # the members then) is found with the axis of the lattice as finished
    idx = np.flatnonzero((cls == "leg") | (np.abs(fr.u @ a) > np.cos(np.radians(p.leg_angle))))
    info = {}
    legs, leg_edges = _section(edges, fr, idx, axis_points(nodes, edges, fr, cloud_xyz), p, info, along=False)
    if legs is None:
        return list(cls), info
    given = cls.copy()
    cls[leg_edges] = "leg"
    cls = _body_classes(edges, fr, legs, cls, leg_edges, p, info)
    if info.get("arms_note"):  # the legs found do not outline the body: the classes as they were
        return list(given), info
    # above the legs' top and below their foot no face judges a member: one classed by its own slope keeps that
    # class (the braces of a wine-glass head's columns; of a body whose legs are found from half-way up only),
    # one with none is an arm outside the section (above) or other
    lo, hi = info["legs_height"]
    beyond = (fr.hm > hi + p.face_tolerance) | (fr.hm < lo - p.face_tolerance)
    keep = beyond & ~np.isin(given, ("other", "", "leg"))
    cls[keep] = given[keep]
    info.update(faces=legs.n, arms=int((cls == "arm").sum()))
    return list(cls), info


def classify_lattice(lattice, cloud_xyz=None):
    """``lattice`` (changed in place and returned) with the classes of :func:`lattice_classes`, its tuning the
    lattice's own (``meta["clean_params"]``, else the defaults); what was found goes to
    ``meta["classification"]["from_legs"]``.  ``cloud_xyz``: the points it was drawn from, local to it."""
    if lattice.n_edges == 0 or not any(c == "leg" for c in lattice.edge_class):
        return lattice
    given = dict(lattice.meta.get("clean_params") or {})
    known = {f.name for f in fields(CleanParams)}
    p = CleanParams(**{k: (tuple(v) if isinstance(v, list) and k != "axis" else v)
                       for k, v in given.items() if k in known})
    if p.face_tolerance is None:
        p = p.resolved(float(lattice.meta.get("resolution") or p.resolution or 0.5))
    classes, info = lattice_classes(lattice.nodes, lattice.edges, lattice.edge_class, cloud_xyz, p)
    lattice.edge_class = classes
    lattice.meta["classification"] = dict(lattice.meta.get("classification") or {}, from_legs=info)
    return lattice
