"""Appliances of two surveys: matched with stable ids, and what was added, removed, moved, re-aimed or re-tilted.

Each survey's inventory (:func:`survey_appliances`: records of
:class:`towerskel.core.inventory.ApplianceRecord`) is put in the earlier
survey's frame (the later one's through the alignment) and the items are
paired by type and position (the Hungarian method on the distance between
their centres, within :data:`MATCH_SIZES` times the larger's length, at
least :data:`MATCH_MIN_M`).  A paired item keeps the earlier id; a new one
gets the next number of its type.

A pair is measured again on both clouds in one frame, the earlier item's
axes (length, width, depth = boresight): each survey's points in its own
item's box (grown by :data:`BOX_MARGIN_M`) give, along each axis, the two
ends of the body (the :data:`END_QUANTILE` and ``1 -`` that quantile of the
points' positions) and the body's principal axes.  Then

* **moved**: along each axis, the two ends' shifts when they agree in sign
  (the smaller of the two: a shift of one end only is an occlusion, a merged
  neighbour or a different blur, not a move), as one vector; its error from
  the quantiles' (``L sqrt(q (1 - q) / n)`` for a body of length L on n
  points) and the alignment's;
* **re-aimed** / **re-tilted**: the change of the boresight's azimuth /
  tilt (the bodies' smallest principal axis; an omni has none); errors from
  the principal axes' perturbation (``lambda_i lambda_3 / (n (lambda_i -
  lambda_3)^2)`` per rotation) and the alignment's rotation;

each beyond ``k`` of its errors, ``k = sqrt(2 ln(3 n / alpha))`` for the
``n`` pairs tested three ways (:data:`towerskel.core.compare.members.FAMILY_ALPHA`).
An earlier item without a pair is **removed** when the later cloud holds,
in its box, under :data:`towerskel.core.compare.members.ABSENT_SHARE` of the
points the earlier one does (scaled by the two clouds' density ratio);
a later item without a pair is **added** likewise; otherwise the other
inventory missed it and it is reported as not matched, not as a change.
"""

from __future__ import annotations

import math

import numpy as np

from .members import ABSENT_SHARE, FAMILY_ALPHA

MATCH_SIZES = 0.75
MATCH_MIN_M = 0.5
BOX_MARGIN_M = 0.08
END_QUANTILE = 0.02
#: the slabs of the points' height index (m)
SLAB_M = 0.5
#: fewest points of an item for its measurement
MIN_POINTS = 30
APPLIANCE_CHANGES = ("added", "removed", "moved", "re-aimed", "re-tilted")


def survey_appliances(lattice, cloud) -> tuple[list, str]:
    """(the appliances of one survey as ApplianceRecords in global coordinates, how they were found)."""
    try:  # the inventory, when the project has one
        from ..inventory import find_appliances  # type: ignore[attr-defined]
    except ImportError:
        find_appliances = None
    if find_appliances is not None:
        return list(find_appliances(lattice, cloud)), "towerskel.core.inventory.find_appliances"
    return _from_inspection(lattice, cloud), "towerskel.core.inspection.antennas.find_antennas"


def _from_inspection(lattice, cloud) -> list:
    from ..inspection.antennas import find_antennas
    from ..inspection.legs import find_legs
    from ..inspection.support import measure_support
    from ..inventory.record import ApplianceRecord, assign_ids, boresight_from

    if cloud is None:
        return []
    xyz = cloud.xyz_at(lattice.offset)
    support = measure_support(lattice, xyz)
    legs = find_legs(lattice)
    if legs.ok:
        c = lattice.nodes[legs.levels].mean(axis=1)
        base_z = float(c[0, 2])

        def axis_xy(z):
            return np.array([np.interp(z, c[:, 2], c[:, 0]), np.interp(z, c[:, 2], c[:, 1])])
    else:
        base_z = float(lattice.nodes[:, 2].min())
        mid = lattice.nodes[:, :2].mean(axis=0)

        def axis_xy(z):
            return mid
    found = find_antennas(lattice, support, base_z, axis_xy, cloud.crs, full_xyz=xyz)
    out = []
    for it in found["items"]:
        kind = {"panel": "panel", "cylinder": "omni", "dish": "dish"}.get(it["kind"], "other")
        if kind == "omni":
            bs, up = None, (0.0, 0.0, 1.0)
        else:
            tilt = it.get("downtilt_deg") if kind == "panel" else -(it.get("elevation_deg") or 0.0)
            bs = boresight_from(it["azimuth_deg"], tilt or 0.0)
            z = np.array([0.0, 0.0, 1.0])
            up = z - (z @ bs) * bs
            up = tuple(up / np.linalg.norm(up))
        size = (it["length_m"], it["width_m"], it["depth_m"])
        if kind == "dish":
            d = 0.5 * (size[0] + size[1])
            size = (d, d, size[2])
        out.append(ApplianceRecord(type=kind, centre=(it["x"], it["y"], it["z"]), length_m=size[0], width_m=size[1],
                                   depth_m=size[2], up=up, boresight=None if bs is None else tuple(bs),
                                   rad_height_m=it["mount_height_m"], points=it["points"],
                                   confidence=min(1.0, float(it.get("fill", 1.0))), north=found["azimuth_from"]))
    return assign_ids(out)


def to_earlier_frame(records: list, align, offset) -> list:
    """The later survey's records (global) in the earlier one's frame (global, after the alignment)."""
    out = []
    R = align.rotation
    for r in records:
        c = align.apply(np.asarray(r.centre) - offset)[0] + offset
        up = R @ np.asarray(r.up)
        bs = None if r.boresight is None else R @ np.asarray(r.boresight)
        out.append(r.with_(centre=tuple(c), up=tuple(up), boresight=None if bs is None else tuple(bs),
                           extra=dict(r.extra)))
    return out


class SlabIndex:
    """The points of a cloud by height: sorted into slabs of :data:`SLAB_M` once (a radix sort of the slab
    numbers), so the points near a height are found without a pass over the whole cloud."""

    def __init__(self, xyz: np.ndarray):
        self.xyz = xyz
        z = xyz[:, 2]
        self.z0 = float(z.min()) if len(z) else 0.0
        slab = np.clip(np.floor((z - self.z0) / SLAB_M), 0, 32000).astype(np.int16)
        self.order = np.argsort(slab, kind="stable")
        self.starts = np.searchsorted(slab[self.order], np.arange(int(slab.max(initial=0)) + 2))

    def near(self, z: float, r: float) -> np.ndarray:
        """Indices of the points whose height lies within ``r`` of ``z``."""
        lo = int(np.clip(np.floor((z - r - self.z0) / SLAB_M), 0, len(self.starts) - 1))
        hi = int(np.clip(np.floor((z + r - self.z0) / SLAB_M) + 1, 0, len(self.starts) - 1))
        idx = self.order[self.starts[lo]:self.starts[hi]]
        return idx[np.abs(self.xyz[idx, 2] - z) <= r]


class Frame:
    """One survey's points (local to the comparison's offset, in the survey's own frame) and how the earlier
    frame maps into it (``to_own`` points, ``rot`` directions)."""

    def __init__(self, xyz: np.ndarray, to_own=None, rot=None):
        self.xyz = xyz
        self.to_own = to_own or (lambda p: np.asarray(p, dtype=np.float64).reshape(-1, 3))
        self.rot = np.eye(3) if rot is None else np.asarray(rot, dtype=np.float64)
        self.index = SlabIndex(xyz)


def _box_points(fr: Frame, rec, axes: np.ndarray, offset, origin=None) -> np.ndarray:
    """The points of ``fr`` in the record's box (earlier frame) grown by the margin, projected on ``axes``
    (earlier frame), relative to ``origin`` (local, earlier frame; default the record's centre)."""
    c = fr.to_own(np.asarray(rec.centre) - offset)[0]
    own_axes = rec.axes() @ fr.rot.T
    half = 0.5 * np.array(rec.size) + BOX_MARGIN_M
    r = float(np.linalg.norm(half))
    p = fr.xyz[fr.index.near(c[2], r)]
    p = p[np.all(np.abs(p[:, :2] - c[:2]) <= r, axis=1)]
    p = p[np.all(np.abs((p - c) @ own_axes.T) <= half, axis=1)]
    o = c if origin is None else fr.to_own(origin)[0]
    return (p - o) @ (axes @ fr.rot.T).T


def _measure(proj: np.ndarray):
    """(lo (3,), hi (3,), sigma of an end (3,), boresight (3,) in the axes' frame, sigma of its azimuth-like
    and tilt-like rotations (2,)) of an item's points projected on its axes; None with too few points."""
    n = len(proj)
    if n < MIN_POINTS:
        return None
    q = END_QUANTILE
    lo, hi = np.quantile(proj, q, axis=0), np.quantile(proj, 1 - q, axis=0)
    ext = hi - lo
    s_end = ext * math.sqrt(q * (1 - q) / n) + 1e-4
    c = proj - proj.mean(axis=0)
    vals, vecs = np.linalg.eigh(c.T @ c / n)
    n3 = vecs[:, 0]  # the smallest: the depth axis (boresight)
    if n3[2] < 0:
        n3 = -n3
    l3 = vals[0]
    # rotations of the depth axis towards the width axis (azimuth-like) and the length axis (tilt-like)
    lw, ll = vals[1], vals[2]
    s_rot = np.sqrt(np.array([lw * l3 / (n * max(lw - l3, 1e-12) ** 2), ll * l3 / (n * max(ll - l3, 1e-12) ** 2)]))
    return lo, hi, s_end, n3, s_rot


def _consistent(dlo: np.ndarray, dhi: np.ndarray) -> np.ndarray:
    """Per axis: the shift of both ends when they agree in sign (the smaller), else 0."""
    same = np.sign(dlo) == np.sign(dhi)
    return np.where(same, np.sign(dlo) * np.minimum(np.abs(dlo), np.abs(dhi)), 0.0)


def _angles(v: np.ndarray) -> tuple[float, float]:
    from ..inventory.record import azimuth_of, tilt_of

    return azimuth_of(v), tilt_of(v)


def _pair(recs_a: list, recs_b: list) -> list[tuple[int, int]]:
    from scipy.optimize import linear_sum_assignment

    if not recs_a or not recs_b:
        return []
    ca = np.array([r.centre for r in recs_a])
    cb = np.array([r.centre for r in recs_b])
    d = np.linalg.norm(ca[:, None] - cb[None], axis=2)
    la = np.array([max(r.size) for r in recs_a])
    lb = np.array([max(r.size) for r in recs_b])
    gate = np.maximum(MATCH_SIZES * np.maximum(la[:, None], lb[None]), MATCH_MIN_M)
    ta = np.array([r.type for r in recs_a], dtype=object)
    tb = np.array([r.type for r in recs_b], dtype=object)
    ok = (d <= gate) & (ta[:, None] == tb[None])
    cost = np.where(ok, d, 1e6)
    rows, cols = linear_sum_assignment(cost)
    return [(int(i), int(j)) for i, j in zip(rows, cols) if ok[i, j]]


def compare_appliances(recs_a: list, recs_b: list, fa: Frame, fb: Frame, offset, align,
                       density_ratio: float = 1.0, alpha: float = FAMILY_ALPHA) -> dict:
    """The appliance changes (see the module doc). ``recs_b`` already in the earlier frame; ``fa`` / ``fb``: both
    clouds (local to ``offset``, each in its own frame, :class:`Frame`); ``density_ratio``: later points per
    earlier point on an unchanged member."""
    from ..inventory.record import TYPE_LETTER

    offset = np.asarray(offset, dtype=np.float64)
    pairs = _pair(recs_a, recs_b)
    k = math.sqrt(2.0 * math.log(max(3 * len(pairs), 1) / alpha))
    rot_sigma = 0.0
    if align.cov is not None:
        rot_sigma = float(np.sqrt(np.mean(np.diag(align.cov)[3:6])))
    rows = []
    ids_b = {}
    used = {}
    for r in recs_a:
        L = TYPE_LETTER[r.type]
        if r.id and r.id[0] == L and r.id[1:].isdigit():
            used[L] = max(used.get(L, 0), int(r.id[1:]))
    for i, j in pairs:
        a, b = recs_a[i], recs_b[j]
        ids_b[j] = a.id
        axes = a.axes()
        origin = np.asarray(a.centre) - offset
        ma = _measure(_box_points(fa, a, axes, offset, origin))
        mb = _measure(_box_points(fb, b, axes, offset, origin))
        row = _row(a, b, a.id)
        if ma is None or mb is None:
            row.update({"state": "not measured", "note": "too few points in one survey's box"})
            rows.append(row)
            continue
        lo_a, hi_a, se_a, n_a, sr_a = ma
        lo_b, hi_b, se_b, n_b, sr_b = mb
        move = _consistent(lo_b - lo_a, hi_b - hi_a)
        c_a = np.asarray(a.centre) - offset
        s_al = np.sqrt(np.diag(align.sigma_at(c_a[None])[0]).mean())
        s_move = np.sqrt(se_a ** 2 + se_b ** 2 + s_al ** 2)
        mv = move @ axes
        z_move = float(np.linalg.norm(move / s_move))
        row.update({"state": "measured", "move_m": float(np.linalg.norm(move)),
                    "move_vector": mv.tolist(), "move_sigma_m": float(np.linalg.norm(s_move) / math.sqrt(3)),
                    "move_along_length_m": float(move[0]), "move_along_width_m": float(move[1]),
                    "move_along_depth_m": float(move[2])})
        changes = []
        if z_move > k:
            changes.append("moved")
        if a.boresight is not None:
            ga, gb = n_a @ axes, n_b @ axes
            if ga @ np.asarray(a.boresight) < 0:
                ga = -ga
            if gb @ np.asarray(a.boresight) < 0:
                gb = -gb
            az_a, t_a = _angles(ga)
            az_b, t_b = _angles(gb)
            daz = (az_b - az_a + 180.0) % 360.0 - 180.0
            dt = t_b - t_a
            s_az = math.degrees(math.sqrt(sr_a[0] ** 2 + sr_b[0] ** 2 + rot_sigma ** 2)) / max(
                math.cos(math.radians(t_a)), 0.1)
            s_t = math.degrees(math.sqrt(sr_a[1] ** 2 + sr_b[1] ** 2 + rot_sigma ** 2))
            row.update({"azimuth_earlier_deg": az_a, "azimuth_later_deg": az_b, "azimuth_change_deg": daz,
                        "azimuth_sigma_deg": s_az, "tilt_earlier_deg": t_a, "tilt_later_deg": t_b,
                        "tilt_change_deg": dt, "tilt_sigma_deg": s_t})
            if abs(daz) > k * s_az:
                changes.append("re-aimed")
            if abs(dt) > k * s_t:
                changes.append("re-tilted")
        row["change"] = ", ".join(changes)
        row["threshold_sigmas"] = k
        rows.append(row)
    paired_a = {i for i, _ in pairs}
    paired_b = {j for _, j in pairs}
    for i, a in enumerate(recs_a):
        if i in paired_a:
            continue
        row = _row(a, None, a.id)
        na = len(_box_points(fa, a, a.axes(), offset))
        nb = len(_box_points(fb, a, a.axes(), offset))
        share = nb / max(na * density_ratio, 1e-9)
        row["points_share_later"] = share
        if share < ABSENT_SHARE:
            row.update({"state": "measured", "change": "removed",
                        "note": f"the later cloud holds {100 * share:.0f} % of its points in its box"})
        else:
            row.update({"state": "not matched", "note": f"the later inventory did not find it, though the later cloud "
                                                        f"holds {100 * share:.0f} % of its points in its box"})
        rows.append(row)
    for j, b in enumerate(recs_b):
        if j in paired_b:
            continue
        L = TYPE_LETTER[b.type]
        used[L] = used.get(L, 0) + 1
        ident = f"{L}{used[L]:02d}"
        ids_b[j] = ident
        row = _row(None, b, ident)
        nb = len(_box_points(fb, b, b.axes(), offset))
        na = len(_box_points(fa, b, b.axes(), offset))
        share = na * density_ratio / max(nb, 1e-9)
        row["points_share_earlier"] = share
        if share < ABSENT_SHARE:
            row.update({"state": "measured", "change": "added",
                        "note": f"the earlier cloud holds {100 * share:.0f} % of its points in its box"})
        else:
            row.update({"state": "not matched", "note": f"the earlier inventory did not find it, though the earlier "
                                                        f"cloud holds {100 * share:.0f} % of its points in its box"})
        rows.append(row)
    return {"rows": rows, "k": k, "later_ids": ids_b, "pairs": len(pairs)}


def _row(a, b, ident: str) -> dict:
    r = a if a is not None else b
    out = {"id": ident, "type": r.type, "earlier_id": a.id if a is not None else "",
           "later_id": b.id if b is not None else "", "state": "", "change": "", "note": ""}
    for tag, rec in (("earlier", a), ("later", b)):
        if rec is None:
            continue
        out[f"{tag}_centre"] = list(rec.centre)
        out[f"{tag}_size_m"] = list(rec.size)
        out[f"{tag}_rad_height_m"] = rec.rad_height_m
        out[f"{tag}_points"] = rec.points
    return out
