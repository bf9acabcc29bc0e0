"""Member classes from the tower's axis, legs and faces.

Rules (angles in degrees, lengths in metres; see :class:`CleanParams`):

1. **Axis**: start from the cloud's principal axis when the cloud is clearly
   elongated (else the z axis), then take the length-weighted principal
   direction of the members within 25 degrees of it, twice.  The axis need
   not be vertical.
2. **Legs**: near-axis members (within ``leg_angle``) that are connected
   end to end form tracks; a track is a leg when it spans at least a quarter
   of the tallest track's height and lies on the outside of the section
   (on the convex hull, in plan, of the near-axis members at its height).
   The pole (on the axis), ladder rails (inside) and antennas (short) are not legs.
3. **Faces**: the planes through two legs adjacent in azimuth.  A member with
   both ends within ``face_tolerance`` of a face (and between its legs) is a
   *horizontal* when it is within ``horizontal_angle`` of the plane across
   the axis, else a *diagonal*.
4. **Plan**: a member across the axis (within ``horizontal_angle``) inside the
   section whose line passes near the axis or ends at a leg.
5. **Other**: everything else: above the legs' top, below their foot,
   outside the section or not in a face (pole, arms, antennas, ladder, cables).
"""

from __future__ import annotations

import numpy as np

from .geometry import unit


def _principal(dirs, w):
    T = (dirs[:, :, None] * dirs[:, None, :] * w[:, None, None]).sum(axis=0)
    vals, vecs = np.linalg.eigh(T)
    return vecs[:, 2]


def estimate_axis(nodes, edges, cloud_xyz=None, given=None):
    if given is not None:
        g = np.asarray(given, dtype=np.float64)
        a = unit(g / np.abs(g).max())  # scaled first: (1e300, 0, 1) is a direction too
        return a if a[2] >= 0 else -a
    a = np.array([0.0, 0.0, 1.0])
    pts = cloud_xyz if cloud_xyz is not None and len(cloud_xyz) > 100 else nodes
    if len(pts) > 10:
        sub = pts[:: max(1, len(pts) // 20_000)]
        c = sub - sub.mean(axis=0)
        vals, vecs = np.linalg.eigh(c.T @ c / len(c))
        if vals[2] > 2.0 * vals[1]:
            a = vecs[:, 2]
    if a[2] < 0:
        a = -a
    d = nodes[edges[:, 1]] - nodes[edges[:, 0]]
    L = np.linalg.norm(d, axis=1)
    u = d / np.maximum(L, 1e-12)[:, None]
    for lim in (25.0, 15.0):
        sel = np.abs(u @ a) > np.cos(np.radians(lim))
        if sel.sum() < 2:
            break
        a = _principal(u[sel], L[sel])
        if a[2] < 0:
            a = -a
    return unit(a)


def _plan_basis(a):
    ref = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = unit(ref - (ref @ a) * a)
    e2 = np.cross(a, e1)
    return e1, e2


def _components(n_nodes, edges):
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if len(edges) == 0:
        return np.zeros(0, dtype=np.int64)
    m = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n_nodes, n_nodes))
    _, lab = connected_components(m, directed=False)
    return lab[edges[:, 0]]


def classify_members(nodes, edges, emem, members, cloud_xyz=None, params=None):
    """Class of every output edge, and a dict describing the tower found."""
    K = len(edges)
    classes = np.array(["other"] * K, dtype=object)
    a = estimate_axis(nodes, edges, cloud_xyz, params.axis)
    e1, e2 = _plan_basis(a)
    h = nodes @ a
    P = np.stack([nodes @ e1, nodes @ e2], axis=1)
    d = nodes[edges[:, 1]] - nodes[edges[:, 0]]
    L = np.linalg.norm(d, axis=1)
    u = d / np.maximum(L, 1e-12)[:, None]
    cos_axis = np.abs(u @ a)
    near_axis = cos_axis > np.cos(np.radians(params.leg_angle))
    info = {"axis": a.tolist(), "legs": 0}
    # tracks of near-axis edges
    idx = np.flatnonzero(near_axis)
    if len(idx) == 0:
        return list(classes), info
    comp = _components(len(nodes), edges[idx])
    tracks = {}
    for k, c in zip(idx, comp):
        tracks.setdefault(int(c), []).append(int(k))
    span = {c: float(h[edges[ks]].max() - h[edges[ks]].min()) for c, ks in tracks.items()}
    top_span = max(span.values())
    cand = [c for c in tracks if span[c] >= 0.25 * top_span]
    cand_edges = np.array(sorted(k for c in cand for k in tracks[c]))
    # the axis line: centre of the candidates' plan extent near their foot
    hm = 0.5 * (h[edges[:, 0]] + h[edges[:, 1]])
    Pm = 0.5 * (P[edges[:, 0]] + P[edges[:, 1]])
    h_lo = hm[cand_edges].min()
    low = cand_edges[hm[cand_edges] <= h_lo + 0.2 * top_span]
    # plan positions drift with height when the axis is a little off: correct with the candidates' trend
    centre = Pm[low].mean(axis=0)
    window = max(0.1 * top_span, 1.0)
    tol_hull = params.face_tolerance
    leg_tracks = []
    for c in cand:
        ks = np.array(tracks[c])
        ok = 0.0
        for k in ks:
            # a leg lies on the outer hull of the near-axis members at its height
            near = cand_edges[np.abs(hm[cand_edges] - hm[k]) <= window]
            pts = Pm[near]
            try:
                from scipy.spatial import ConvexHull

                eq = ConvexHull(pts).equations
                on_hull = float((eq[:, :2] @ Pm[k] + eq[:, 2]).max()) >= -tol_hull
            except Exception:  # fewer than 3 points or all collinear: every one is on the hull
                on_hull = True
            if on_hull:
                ok += L[k]
        if ok >= 0.5 * L[ks].sum():
            leg_tracks.append(c)
    info["legs"] = len(leg_tracks)
    if len(leg_tracks) < 3:
        for c in leg_tracks:
            classes[tracks[c]] = "leg"
        info["note"] = "fewer than 3 legs found: faces not built"
        return list(classes), info
    leg_edges = np.array(sorted(k for c in leg_tracks for k in tracks[c]))
    classes[leg_edges] = "leg"
    leg_h_lo = min(h[edges[tracks[c]]].min() for c in leg_tracks)
    leg_h_hi = max(h[edges[tracks[c]]].max() for c in leg_tracks)
    info["legs_height"] = [float(leg_h_lo), float(leg_h_hi)]
    # each leg's plan position as a function of height (piecewise linear)
    legs = []
    for c in leg_tracks:
        nid = np.unique(edges[tracks[c]].ravel())
        o = np.argsort(h[nid])
        legs.append((h[nid][o], P[nid][o]))
    az = np.array([np.arctan2(*(np.median(p, axis=0) - centre)[::-1]) for _, p in legs])
    order = np.argsort(az)
    legs = [legs[i] for i in order]
    az = az[order]
    # tracks of one leg broken by a gap share its azimuth: join them
    groups = [[0]]
    for i in range(1, len(legs)):
        if abs(az[i] - az[groups[-1][-1]]) < np.radians(20.0):
            groups[-1].append(i)
        else:
            groups.append([i])
    if len(groups) > 1 and (az[groups[0][0]] + 2 * np.pi - az[groups[-1][-1]]) < np.radians(20.0):
        groups[0] = groups.pop() + groups[0]
    merged = []
    for g in groups:
        hs = np.concatenate([legs[i][0] for i in g])
        ps = np.vstack([legs[i][1] for i in g])
        o = np.argsort(hs)
        merged.append((hs[o], ps[o]))
    legs = merged
    nL = len(legs)
    info["legs"] = nL
    if nL < 3:
        info["note"] = "fewer than 3 legs found: faces not built"
        return list(classes), info

    def leg_at(i, hh):
        hs, ps = legs[i]
        return np.stack([np.interp(hh, hs, ps[:, 0]), np.interp(hh, hs, ps[:, 1])], axis=-1)

    tol = params.face_tolerance
    rest = np.flatnonzero(classes != "leg")
    ha, hb = h[edges[rest, 0]], h[edges[rest, 1]]
    Pa, Pb = P[edges[rest, 0]], P[edges[rest, 1]]
    inside_h = (np.minimum(ha, hb) >= leg_h_lo - tol) & (np.maximum(ha, hb) <= leg_h_hi + tol)
    elev = np.degrees(np.arcsin(np.clip(np.abs(u[rest] @ a), 0, 1)))
    flat = elev < params.horizontal_angle
    in_face = np.zeros(len(rest), dtype=bool)
    for f in range(nL):
        g = (f + 1) % nL
        ok = np.ones(len(rest), dtype=bool)
        for hh, pp in ((ha, Pa), (hb, Pb)):
            A, B = leg_at(f, hh), leg_at(g, hh)
            s = B - A
            sl = np.linalg.norm(s, axis=1)
            sn = s / np.maximum(sl, 1e-12)[:, None]
            rel = pp - A
            t = (rel * sn).sum(axis=1)
            dist = np.abs(rel[:, 0] * sn[:, 1] - rel[:, 1] * sn[:, 0])
            ok &= (dist <= tol) & (t >= -tol) & (t <= sl + tol)
        in_face |= ok
    # inside the section: within the polygon of the legs at that height (plus tolerance)
    def inside(hh, pp):
        res = np.ones(len(hh), dtype=bool)
        for f in range(nL):
            A, B = leg_at(f, hh), leg_at((f + 1) % nL, hh)
            s = B - A
            rel = pp - A
            cross = s[:, 0] * rel[:, 1] - s[:, 1] * rel[:, 0]
            res &= cross >= -tol * np.linalg.norm(s, axis=1)
        return res
    # legs are sorted by increasing azimuth: the polygon is counter-clockwise, interior on the left
    ins = inside(ha, Pa) & inside(hb, Pb)
    # plan braces pass near the axis or end at a leg
    cen_h = lambda hh: np.mean([leg_at(i, hh) for i in range(nL)], axis=0)  # noqa: E731
    hmid = 0.5 * (ha + hb)
    c_mid = cen_h(hmid)
    ud = Pb - Pa
    udn = ud / np.maximum(np.linalg.norm(ud, axis=1), 1e-12)[:, None]
    rel = c_mid - Pa
    axis_dist = np.abs(rel[:, 0] * udn[:, 1] - rel[:, 1] * udn[:, 0])
    leg_nodes = np.unique(edges[leg_edges].ravel())
    at_leg = np.isin(edges[rest, 0], leg_nodes) | np.isin(edges[rest, 1], leg_nodes)
    sec = np.linalg.norm(leg_at(0, hmid) - c_mid, axis=1)
    near_axis_line = axis_dist <= np.maximum(tol, 0.15 * sec)
    cls = np.where(inside_h & in_face, np.where(flat, "horizontal", "diagonal"), "other")
    cls = np.where(inside_h & ~in_face & flat & ins & (near_axis_line | at_leg), "plan", cls)
    classes[rest] = cls
    info["faces"] = nL
    return list(classes), info
