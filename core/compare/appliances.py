"""Appliances of two surveys: matched with stable ids, and what was added, removed, moved, re-aimed or re-tilted.

Each survey's inventory (:func:`survey_appliances`: records of
:class:`towerskel.core.inventory.ApplianceRecord`) is put in the earlier
survey's frame (the later one's through the alignment) and the items are
paired by type and position (the Hungarian method on the distance between
their centres, within :data:`MATCH_SIZES` times the larger's length, at
least :data:`MATCH_MIN_M`).  A paired item keeps the earlier id; a new one
gets the next number of its type.

Every earlier item is then looked for in the later cloud itself, not only
in the later inventory (an inventory may miss an item in one survey): its
points (in its box grown by :data:`BOX_MARGIN_M`, those of structural
members and those inside the bodies of the items about it -- of either
inventory, its partner and itself aside -- left out) are registered onto the later cloud's points about it
(within :data:`SEARCH_M`) by a trimmed rigid ICP (the :data:`TRIM` nearest
pairs each round), started from where it was and, for a paired item, from
where the later inventory found it.  The item is *found* when
:data:`FOUND_SHARE` of its points end within the run's resolution of a later
point, and measured when :data:`CHANGE_SHARE` do (else it is reported as not
measured: shown in both surveys, but too different to register); its motion (a translation of its centre and a rotation) then gives

* **moved**: the centre's displacement;
* **re-aimed** / **re-tilted**: the change of the boresight's azimuth /
  tilt, for the antennas that radiate along one (:data:`AIMED`: panels and
  dishes; an omni has none, and a radio unit's face says nothing of a
  service): the normal of the front face's plane in each survey (the points
  within the resolution of it, where it was and where it was registered;
  the mount behind it, which a re-aim does not turn, is left out), with its
  error from the plane's residual over its points and the face's size, and
  the joints' residual scatter as the error of each resolution cell of the
  face;

with errors from the registration's residuals (``rms / sqrt(n)`` for the
translation, ``rms / (sqrt(n) r)`` for a rotation over a lever ``r``; ``n``
the points, at most one per resolution cell of the body's surface), the
alignment's, and the joints' residual scatter (how far one feature of two
clouds of an unchanged structure lies apart; over the lever for an angle),
scaled (as the members' are) to the robust spread of the
registered items' changes in units of their errors (per type with
:data:`MIN_CALIBRATE` items or more, else over all), each reported beyond
``k`` of them, ``k = sqrt(2 ln(3 n / alpha))`` for the ``n`` items tested
three ways; a move also exceeds the run's resolution (the distance a
registered point is found within): two clouds' surfaces of an unchanged
item, sampled with other noise and blur, register a centimetre or two apart
whatever their statistics say.  The registration starts where the item was, where the later
inventory found it, and shifted along its length and width
(:data:`INIT_STEPS_M`): a body slid along its long axis fits where it was
nearly as well as where it is.  The shifts along the length reach at most
half of it (:data:`SLIDE_REACH`): a start leaving less than half of the
body over where it was is a jump, not a slide, and registers onto whatever
lies there (a radio unit onto the clamp or panel end 0.45 m above it while
the later cloud still shows it where it was).  A registration that moves the item by more
than the resolution without finding more of it than where it was -- half of
what such a move leaves of the body where it was (a 2.6 m panel moved 0.3 m
down its pipe leaves 12 %: 6 %), at least 3 %, at most :data:`SHARE_GAIN` --
slid along its own shape (a bowl, a long box) and is taken as unmoved; so is a move mostly along its length whose
leading end the other cloud does not show past where it was (:func:`_lead_unbacked`: an end hidden in one cloud
lets a panel slide over the gap to the unit below), unless what that slide reads is a replacement.  An earlier item the later
cloud does not show is **removed** when that cloud holds, in its box, under
:data:`towerskel.core.compare.members.ABSENT_SHARE` of the points the earlier
one does (scaled by the clouds' density ratio); a later item no earlier one
accounts for is looked for in the earlier cloud the same way, and **added**
when that cloud does not show it -- both only for an item its inventory was
sure of (confidence at least :data:`MIN_CONFIDENCE`: a cluster of stray
matches is no appliance).  A paired item whose registration reads a change
is **replaced** instead when its body runs a different length in the two
clouds by :data:`REPLACED_M` (:func:`length_change`, from the points), the
inventories' stated lengths differ as much the same way, and the
registration does not hold one body (:func:`_replaced`): the earlier item
registered onto part of another one, and what that read is said in the
row's note.  An item shown by both clouds but not
registered (its points too different) is reported as not measured, never
as a change.
"""

from __future__ import annotations

import math

import numpy as np

from .members import ABSENT_SHARE, FAMILY_ALPHA

MATCH_SIZES = 0.75
MATCH_MIN_M = 0.5
BOX_MARGIN_M = 0.05
#: the later cloud is searched for an item within this of its box (m): the largest move registered
SEARCH_M = 0.6
#: the share of nearest pairs each ICP round keeps
TRIM = 0.8
ICP_ITERATIONS = 30
#: an item is found in the other cloud when this share of its points end within the resolution of a point
FOUND_SHARE = 0.6
#: ... and its motion is measured when this share of them register
CHANGE_SHARE = 0.85
#: at most this many of an item's points are registered (an even subset) ...
MAX_ICP_POINTS = 4000
#: ... and this many in the short registrations from each start, of this many rounds
COARSE_POINTS = 800
COARSE_ITERATIONS = 6
#: a start other than where the item was wins when it finds this much more of the item (a share): at most
#: SHARE_GAIN, SLIDE_SHARE of what the move leaves where the body was, at least MIN_SHARE_GAIN (see _gain_needed)
SHARE_GAIN = 0.1
SLIDE_SHARE = 0.5
MIN_SHARE_GAIN = 0.03
#: the starts shifted along the item's length, and along its width, m
INIT_STEPS_M = (-0.45, -0.3, -0.15, 0.0, 0.15, 0.3, 0.45)
#: ... those along the length reaching at most this share of it: a start that leaves less than half of the body
#: over where it was is no slide along itself but a jump, and lands on whatever lies there (a clamp, the end of
#: the panel above, a unit the other inventory missed); a true jump starts from where the other inventory found it
SLIDE_REACH = 0.5
WIDTH_STEP_M = 0.3
#: a registration's move is a slide along the length, whose leading end the other cloud must show
#: (_lead_unbacked), when at least this share of it runs along the length
LEAD_ALONG = 0.7
#: the errors are calibrated on this many registered items (of a type, else of all) or more
MIN_CALIBRATE = 3
#: ... the fewest of them its median keeps when it leaves out changed ones (_unchanged_factor): the median of one
#: item is that item's own change (measured on the 40 cached pairs: one item kept adds a false move)
CALIBRATE_KEEP = 2
#: an item is reported added or removed only when its inventory was at least this sure of it
#: (ApplianceRecord.confidence, from its points, fill and faces)
MIN_CONFIDENCE = 0.5
#: the slabs of the points' height index (m)
SLAB_M = 0.5
#: points per leaf of the registrations' KD-trees (scipy's default 16): their nearest-neighbour queries, most of a
#: registration's time, about a sixth faster; the same nearest distances whatever the leaves (only an exact tie
#: of two points could name the other one)
ICP_LEAF_SIZE = 32
#: fewest points of an item for its measurement
MIN_POINTS = 30
APPLIANCE_CHANGES = ("added", "removed", "moved", "re-aimed", "re-tilted", "replaced")
#: a paired item whose registration reads a change is *replaced* when the bodies' spans along its length in the
#: two clouds differ by this much (m): another item of its type and another size on its mount, registered onto part
#: of the other (a move or a turn leaves the length as it was).  A length change alone is no change: an end hidden
#: in one cloud (an occluder up to 0.35 m across an end) looks the same; and the inventories' stated lengths
#: must differ as much the same way, and the registration must not hold one body (see _replaced)
REPLACED_M = 0.2
#: a bin along an item's length shows its body when it holds this share of the body's typical bin (a blurred
#: neighbour's points spilt out of its box hold under a fifth)
BODY_SHARE = 0.25
#: the front face is measured on its points within this share of its half width and half length (its edges,
#: where the sides meet it, left out)
FACE_SHARE = 0.75
#: the types whose aim (azimuth, tilt) is compared: the antennas that radiate along a boresight
AIMED = ("panel", "dish")


def survey_appliances(lattice, cloud) -> tuple[list, str]:
    """(the appliances of one survey as ApplianceRecords in global coordinates, how they were found): the
    inventory's search (:func:`towerskel.core.inventory.inventory.take_inventory`) on the survey's cloud."""
    if cloud is None:
        return [], "no cloud"
    try:
        from ..inventory.inventory import take_inventory
    except ImportError:  # an inventory-less checkout: the inspection's antenna finder
        return _from_inspection(lattice, cloud), "towerskel.core.inspection.antennas.find_antennas"
    inv = take_inventory(lattice, cloud.xyz_at(lattice.offset), crs=cloud.crs)
    return list(inv["records"]), f"towerskel.core.inventory (azimuths from {inv['north']})"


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
    numbers, each slab's start from their counts), so the points about a place are found without a pass over
    the whole cloud.  A slab's points are gathered once, the first time a cube reaches it (:meth:`_rows`; only
    the slabs asked for, the appliances' heights): a cube's test then runs on contiguous rows, not on points
    gathered from all over the cloud each time (the same indices in the same order)."""

    def __init__(self, xyz: np.ndarray):
        self.xyz = xyz
        z = xyz[:, 2]
        self.z0 = float(z.min()) if len(z) else 0.0
        slab = np.subtract(z, self.z0)  # floor((z - z0) / SLAB_M) clipped, in place: one temporary, not four
        slab /= SLAB_M
        np.floor(slab, out=slab)
        np.clip(slab, 0, 32000, out=slab)
        slab = slab.astype(np.int16)
        self.order = np.argsort(slab, kind="stable")
        self.starts = np.r_[0, np.cumsum(np.bincount(slab, minlength=int(slab.max(initial=0)) + 1))]
        self._slab_rows = {}  # slab -> its points (rows of xyz in the slab's order), gathered when first asked

    def cube(self, c: np.ndarray, r: float) -> np.ndarray:
        """Indices of the points within ``r`` of ``c`` in each coordinate, by slab and in their order in the
        cloud within one (the order they are sampled and registered in)."""
        parts = [self.order[self.starts[j]:self.starts[j + 1]][m] for j, m in self._inside(c, r)]
        return np.concatenate(parts) if parts else self.order[:0]

    def cube_points(self, c: np.ndarray, r: float) -> np.ndarray:
        """The points of :meth:`cube` (``xyz[cube(c, r)]``, the same rows in the same order)."""
        parts = [self._rows(j)[m] for j, m in self._inside(c, r)]
        return np.concatenate(parts) if parts else self.xyz[:0]

    def _rows(self, j: int) -> np.ndarray:
        rows = self._slab_rows.get(j)
        if rows is None:
            rows = self._slab_rows[j] = self.xyz[self.order[self.starts[j]:self.starts[j + 1]]]
        return rows

    def _inside(self, c, r) -> list:
        """(slab, mask of its rows within ``r`` of ``c`` in each coordinate) of the slabs the cube reaches."""
        lo = int(np.clip(np.floor((c[2] - r - self.z0) / SLAB_M), 0, len(self.starts) - 1))
        hi = int(np.clip(np.floor((c[2] + r - self.z0) / SLAB_M) + 1, 0, len(self.starts) - 1))
        out = []
        for j in range(lo, hi):
            p = self._rows(j)
            m = np.abs(p[:, 2] - c[2]) <= r
            m &= np.abs(p[:, 0] - c[0]) <= r
            m &= np.abs(p[:, 1] - c[1]) <= r
            out.append((j, m))
        return out


class Frame:
    """One survey's points (local to the comparison's offset, in the survey's own frame) and how the earlier
    frame maps into it (``to_own`` points, ``rot`` directions) and back (``to_earlier``)."""

    def __init__(self, xyz: np.ndarray, to_own=None, rot=None, to_earlier=None):
        self.xyz = xyz
        ident = lambda p: np.asarray(p, dtype=np.float64).reshape(-1, 3)  # noqa: E731
        self.to_own = to_own or ident
        self.to_earlier = to_earlier or ident
        self.rot = np.eye(3) if rot is None else np.asarray(rot, dtype=np.float64)
        self.index = SlabIndex(xyz)

    def box(self, centre: np.ndarray, axes: np.ndarray, half: np.ndarray) -> np.ndarray:
        """The points (earlier frame, local) in the box of ``centre`` (earlier frame, local), ``axes`` (rows,
        earlier frame) and half sizes ``half``."""
        c = self.to_own(centre)[0]
        own_axes = axes @ self.rot.T
        r = float(np.linalg.norm(half))
        p = self.index.cube_points(c, r)
        q = (p - c) @ own_axes.T
        p = p[(np.abs(q[:, 0]) <= half[0]) & (np.abs(q[:, 1]) <= half[1]) & (np.abs(q[:, 2]) <= half[2])]
        return self.to_earlier(p)


def _rec_box(fr: Frame, rec, offset, grow: float = 0.0) -> np.ndarray:
    """The points of ``fr`` in the record's box (earlier frame) grown by the margin and ``grow``."""
    return fr.box(np.asarray(rec.centre) - offset, rec.axes(), 0.5 * np.array(rec.size) + BOX_MARGIN_M + grow)


def _rigid(src: np.ndarray, dst: np.ndarray):
    """(R, t) of the least-squares rigid motion ``dst ~ R src + t`` (Kabsch)."""
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    u, _, vt = np.linalg.svd((dst - cd).T @ (src - cs))
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    R = (u * np.array([1.0, 1.0, d])) @ vt
    return R, cd - R @ cs


class Nearest:
    """The nearest ``dst`` point of each of a set of points as it moves (an ICP's rounds), each as
    ``tree.query(points)`` gives it -- the same index and the same distance, to the last bit -- with the query
    asked again only for the points that may have a new nearest one.  Each query also keeps the second nearest
    distance: a point that moved by ``delta`` since its last query keeps its nearest point while
    ``d1 + delta < d2 - delta`` (no other point can have come closer), its distance then computed here the way
    the tree does (the sum of the squared coordinate differences in axis order, its root).  Late in a
    registration the steps are a fraction of the points' spacing and few points are asked again."""

    #: how much closer than the bound the second point must stay (m): the distances' own rounding
    MARGIN = 1e-9

    def __init__(self, tree, dst: np.ndarray):
        self.tree, self.dst = tree, dst
        self.at = None  # where each point was last queried, its nearest index and distance, the second distance

    def query(self, moved: np.ndarray):
        """(distance, index) of each row's nearest ``dst`` point: ``tree.query(moved, workers=1)``'s."""
        if self.at is None or len(self.at[0]) != len(moved):
            self.at = self._ask(moved)
            return self.at[2].copy(), self.at[1].copy()
        at, j, d1, d2 = self.at
        step = moved - at
        delta = np.sqrt(step[:, 0] * step[:, 0] + step[:, 1] * step[:, 1] + step[:, 2] * step[:, 2])
        again = ~(d1 + 2.0 * delta + self.MARGIN < d2)
        out_j = j.copy()
        diff = moved - self.dst[out_j]
        out_d = np.sqrt(diff[:, 0] * diff[:, 0] + diff[:, 1] * diff[:, 1] + diff[:, 2] * diff[:, 2])
        if again.any():
            rows = np.flatnonzero(again)
            a_at, a_j, a_d1, a_d2 = self._ask(moved[rows])
            at[rows], j[rows], d1[rows], d2[rows] = a_at, a_j, a_d1, a_d2
            out_j[rows], out_d[rows] = a_j, a_d1
        return out_d, out_j

    def _ask(self, pts: np.ndarray):
        """(the points, nearest index, its distance, the second distance) from the tree; where the two nearest
        tie, the nearest as the one-neighbour query names it."""
        d, j = self.tree.query(pts, k=2, workers=1)
        if d.ndim == 1 or d.shape[1] < 2:  # a tree of one point
            d = np.column_stack([d.reshape(-1), np.full(len(pts), np.inf)])
            j = j.reshape(-1, 1)
        d1, j1 = d[:, 0].copy(), j[:, 0].astype(np.int64)
        tie = ~(d1 < d[:, 1])
        if tie.any():
            rows = np.flatnonzero(tie)
            d1[rows], jj = self.tree.query(pts[rows], workers=1)
            j1[rows] = jj
        return pts.copy(), j1, d1, d[:, 1].copy()


def icp(src: np.ndarray, dst: np.ndarray, tol: float, init=None, iterations: int | None = None, tree=None):
    """A trimmed rigid ICP of ``src`` onto ``dst`` (both about the item's centre): (R, t, rms of the kept
    pairs, share of ``src`` within ``tol`` of a ``dst`` point, kept pairs); ``tree``: ``dst``'s cKDTree.  Each
    round's nearest points are the tree's (:class:`Nearest`: asked again only where they may have changed)."""
    from ..spatial import cKDTree

    R, t = (np.eye(3), np.zeros(3)) if init is None else init
    if len(dst) < MIN_POINTS or len(src) < MIN_POINTS:
        return R, t, np.inf, 0.0, 0
    tree = tree if tree is not None else cKDTree(dst, leafsize=ICP_LEAF_SIZE)
    nearest = Nearest(tree, dst)
    rms, kept = np.inf, 0
    for _ in range(iterations or ICP_ITERATIONS):
        moved = src @ R.T + t
        d, j = nearest.query(moved)
        lim = np.quantile(d, TRIM)
        k = d <= lim
        R2, t2 = _rigid(src[k], dst[j[k]])
        step = np.linalg.norm(t2 - t) + np.linalg.norm(R2 - R)
        R, t = R2, t2
        rms, kept = float(np.sqrt(np.mean(d[k] ** 2))), int(k.sum())
        if step < 1e-5:
            break
    d, _ = nearest.query(src @ R.T + t)
    return R, t, rms, float(np.mean(d <= tol)), kept


def _angle(R: np.ndarray) -> float:
    return math.degrees(math.acos(float(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))))


def _inits(rec, partner_shift=None) -> list:
    """Where a registration starts: where the item was, where the other inventory found it, and shifted along
    its length and its width (a body slid along its long axis fits where it was as well as where it is, its
    ends aside)."""
    ax = rec.axes()
    out = [np.zeros(3)]
    if partner_shift is not None:
        out.append(np.asarray(partner_shift, dtype=np.float64))
    reach = SLIDE_REACH * float(rec.size[0])
    for a in INIT_STEPS_M:
        if a and abs(a) <= reach + 1e-9:
            out.append(a * ax[0])
    for b in (-WIDTH_STEP_M, WIDTH_STEP_M):
        out.append(b * ax[1])
    return out


def _in_boxes(p: np.ndarray, others: list, offset, grow: float = 0.0) -> np.ndarray:
    """Which points (earlier frame, local) lie inside any of the records ``others``' bodies (grown by ``grow``)."""
    inside = np.zeros(len(p), dtype=bool)
    for o in others:
        c = np.asarray(o.centre) - offset
        inside |= np.all(np.abs((p - c) @ o.axes().T) <= 0.5 * np.array(o.size) + grow, axis=1)
    return inside


def _gain_needed(rec, shift: np.ndarray) -> float:
    """The share more of an item a registration moving it by ``shift`` must find than where it was: a body
    moved by ``shift`` leaves about ``sum |shift . axis| / size`` of itself where it was (a 2.6 m panel moved 0.3 m
    down its pipe 12 %), so :data:`SLIDE_SHARE` of that, at least :data:`MIN_SHARE_GAIN` (two clouds' scatter), at
    most :data:`SHARE_GAIN`."""
    left = float(np.sum(np.abs(rec.axes() @ np.asarray(shift, dtype=np.float64)) / np.maximum(rec.size, 1e-3)))
    return float(min(SHARE_GAIN, max(MIN_SHARE_GAIN, SLIDE_SHARE * min(left, 1.0))))


def _register(rec, fa: Frame, fb: Frame, offset, structural, tol: float, partner_shift=None,
              others=()) -> dict | None:
    """``rec`` (an item of ``fa``) looked for in ``fb``: its motion, errors and how well it was found (the best
    of short registrations from every start of :func:`_inits`, then registered to the end).  The points of
    structural members, and those inside ``others`` (the bodies of the items about it, of either survey), are
    left out of both sides: a radio unit beside a panel is not registered onto the panel."""
    c = np.asarray(rec.centre) - offset
    r = float(np.linalg.norm(rec.size)) + SEARCH_M
    near = [o for o in others if np.linalg.norm(np.asarray(o.centre) - np.asarray(rec.centre)) <= r + max(o.size)]
    src = _rec_box(fa, rec, offset)
    src = src[~(structural(src) | _in_boxes(src, near, offset))] if len(src) else src
    if len(src) < MIN_POINTS:
        return None
    src = src[:: max(1, -(-len(src) // MAX_ICP_POINTS))] - c
    dst = _rec_box(fb, rec, offset, grow=SEARCH_M)
    dst = dst[~(structural(dst) | _in_boxes(dst, near, offset))] if len(dst) else dst
    dst = dst - c
    from ..spatial import cKDTree

    coarse = src[:: max(1, len(src) // COARSE_POINTS)]
    tree = cKDTree(dst, leafsize=ICP_LEAF_SIZE) if len(dst) >= MIN_POINTS else None
    tried = []
    for t0 in _inits(rec, partner_shift):
        R, t, rms, share, _ = icp(coarse, dst, tol, (np.eye(3), t0), iterations=COARSE_ITERATIONS, tree=tree)
        tried.append((share, -rms, R, t))
    # another start wins only when it finds clearly more of the item (a bowl or a box also fits slid a little)
    best = max(tried, key=lambda x: (round(x[0], 2), x[1]))
    share, _, R, t = best if best[0] >= tried[0][0] + _gain_needed(rec, best[3]) else tried[0]
    R, t, rms, share, kept = icp(src, dst, tol, (R, t), tree=tree)
    d0, _ = tree.query(src, workers=1) if tree is not None else (np.full(len(src), np.inf), None)
    still = float(np.mean(d0 <= tol))  # the share found where it was, unmoved
    ambiguous = np.linalg.norm(t) > tol and share < still + _gain_needed(rec, t)
    if ambiguous:  # it fits where it was about as well: a slide along its own shape, not a move
        R, t = np.eye(3), np.zeros(3)
        share = still
    # a slide whose leading end the other cloud does not show: unmoved too, unless it is another item on the mount
    # that the earlier one slid onto (the replaced rule reads that from the slide: kept here, decided in _decide)
    unbacked = not ambiguous and _lead_unbacked(rec, fa, fb, offset, structural, tol, t, near)
    return {"R": R, "t": t, "rms": rms, "share": share, "kept": kept, "src": src, "unmoved_share": still,
            "ambiguous": bool(ambiguous), "unbacked": bool(unbacked)}


def _lead_unbacked(rec, fa: Frame, fb: Frame, offset, structural, tol: float, t: np.ndarray, near: list) -> bool:
    """Whether a registration that slides ``rec`` along its length by ``t`` finds no body beyond its leading end:
    a body moved by ``s`` along its length runs past where its end was by ``s`` in the other cloud (its span,
    :func:`length_change`'s, binned by ``2 tol``), unless another item's body lies there.  A slide onto its
    own shape where one end is hidden in the other cloud (an occluder over the upper 0.2 m of a panel: the fit
    slides down 15 cm over the gap to the unit below) reaches no further than the end was.  Only a move mostly
    along the length (:data:`LEAD_ALONG`), of at least one bin, with a bin's room before another item's body (its
    points left out: a body moved into it shows only up to it)."""
    ax = rec.axes()
    s = float(np.asarray(t) @ ax[0])
    step = max(2.0 * tol, 0.02)
    if abs(s) < step or abs(s) < LEAD_ALONG * float(np.linalg.norm(t)):
        return False
    sign = 1.0 if s > 0 else -1.0
    c = np.asarray(rec.centre) - offset
    ahead = np.arange(0.0, abs(s) + 1e-9, 0.5 * tol)  # the strip the end moves over, along the face
    probe = c + np.outer(sign * (0.5 * rec.length_m + ahead), ax[0]) + 0.25 * rec.depth_m * ax[2]
    blocked = _in_boxes(probe, near, offset, BOX_MARGIN_M)
    if blocked.any() and ahead[np.argmax(blocked)] < step:
        return False  # its end runs into another item's body (whose points are left out) within a bin
    lc = length_change(rec, rec, fa, fb, offset, structural, near, tol, s)
    if lc is None:
        return False
    (e0, e1), (l0, l1) = lc["earlier_span"], lc["later_span"]
    advance = (l1 - e1) if s > 0 else (e0 - l0)  # how far the other cloud's body runs past the end
    return bool(advance < 0.5 * step)


def _span(x: np.ndarray, edges: np.ndarray) -> tuple[float, float] | None:
    """(lowest, highest) edge of the bins of ``edges`` holding at least :data:`BODY_SHARE` of the positions
    ``x``'s typical (75th percentile) bin: where a body's points run along its length, a hole in it (an
    occluder) bridged; None with too few."""
    if len(x) < MIN_POINTS:
        return None
    h, _ = np.histogram(x, bins=edges)
    full = float(np.percentile(h[h > 0], 75)) if np.any(h > 0) else 0.0
    on = np.flatnonzero(h >= max(BODY_SHARE * full, 1.0))
    if len(on) == 0:
        return None
    return float(edges[on[0]]), float(edges[on[-1] + 1])


def length_change(a, b, fa: Frame, fb: Frame, offset, structural, others=(), tol: float = 0.05,
                  slide: float = 0.0) -> dict | None:
    """How far the body of the earlier item ``a`` and that of the later ``b`` (its partner, earlier frame) run
    along their length, each in its own cloud where it is (not moved back by a registration, which may have slid
    a long body onto a shorter one and the unit below it; a move shifts a span, it does not lengthen it): each
    cloud's points in its own item's box (its axes, so a re-tilted body stays inside) over one stretch of the
    length (the union of the two boxes and of ``a``'s moved ``slide`` along its length -- where its registration
    found it: a later inventory's box may miss part of a moved body --, grown by the margin), structural members' points, those inside the bodies of
    ``others`` (grown by the margin: a blurred unit's points spill out of its stated box) and those behind the
    item's centre (its mount) left out, binned by ``2 tol``; each body's span runs from the first to the last bin
    where its own cloud has at least :data:`BODY_SHARE` of its typical bin.  The inventories' stated sizes
    scatter (an occluded end, a merged neighbour), so the points decide: a body replaced by one of another size
    runs a different length in the two clouds, a moved or turned one the same.  {"earlier_m", "later_m",
    "change_m"} (the spans' lengths, later minus earlier); None with too few points."""
    ax = a.axes()
    ca = np.asarray(a.centre) - offset
    cb = np.asarray(b.centre) - offset
    step = max(2.0 * tol, 0.02)
    s_b = float((cb - ca) @ ax[0])
    lo = min(-0.5 * a.length_m, slide - 0.5 * a.length_m, s_b - 0.5 * b.length_m) - BOX_MARGIN_M
    hi = max(0.5 * a.length_m, slide + 0.5 * a.length_m, s_b + 0.5 * b.length_m) + BOX_MARGIN_M
    half = np.array([0.5 * (hi - lo), 0.5 * max(a.width_m, b.width_m), 0.5 * max(a.depth_m, b.depth_m)]) \
        + np.array([0.0, BOX_MARGIN_M, BOX_MARGIN_M])
    r = float(np.linalg.norm(half)) + float(np.linalg.norm(a.size))
    near = [o for o in others if np.linalg.norm(np.asarray(o.centre) - np.asarray(a.centre)) <= r + max(o.size)]
    n = max(int(round((hi - lo) / step)), 1)
    spans = []
    for fr, rec, s_rec in ((fa, a, 0.0), (fb, b, s_b)):
        # each cloud in its own item's box (its axes: a re-tilted body stays inside), over the same stretch of
        # the length, positions along it counted from a's centre
        axr, cr = rec.axes(), np.asarray(rec.centre) - offset
        along = axr[0] if axr[0] @ ax[0] >= 0 else -axr[0]  # an inventory's "up" may point down
        p = fr.box(cr + (0.5 * (lo + hi) - s_rec) * along, axr, half)
        p = p[~(structural(p) | _in_boxes(p, near, offset, BOX_MARGIN_M))] if len(p) else p
        x = ((p - cr) @ along)[(p - cr) @ axr[2] >= 0.0] + s_rec  # its front half: the mount behind it stays
        spans.append(_span(x, np.linspace(lo, hi, n + 1)))
    if spans[0] is None or spans[1] is None:
        return None
    la, lb = spans[0][1] - spans[0][0], spans[1][1] - spans[1][0]
    return {"earlier_m": la, "later_m": lb, "change_m": lb - la, "earlier_span": spans[0], "later_span": spans[1]}


def _explained(rec, fr: Frame, other: Frame, offset, c: np.ndarray, R: np.ndarray, t: np.ndarray, structural,
               tol: float, others=()) -> float:
    """The share of ``rec``'s points (``fr``'s in its box; structural members' and those in the bodies of
    ``others`` left out, where they are) that end within ``tol`` of a point of ``other`` when moved back by the
    motion ``R``, ``t`` (``other`` -> ``fr``, about ``c``): how much of the item the other survey shows where
    the registration says it was."""
    near = [o for o in others if np.linalg.norm(np.asarray(o.centre) - np.asarray(rec.centre))
            <= float(np.linalg.norm(rec.size)) + max(o.size)]
    q = _rec_box(fr, rec, offset)
    q = q[~(structural(q) | _in_boxes(q, near, offset))] if len(q) else q
    if len(q) < MIN_POINTS:
        return float("nan")
    q = q[:: max(1, -(-len(q) // MAX_ICP_POINTS))]
    back = (q - c - t) @ R + c  # R^T (q - c - t) + c, row by row
    dst = _rec_box(other, rec, offset, grow=SEARCH_M)
    dst = dst[~(structural(dst) | _in_boxes(dst, near, offset))] if len(dst) else dst
    if len(dst) < MIN_POINTS:
        return 0.0
    from ..spatial import cKDTree

    d, _ = cKDTree(dst, leafsize=ICP_LEAF_SIZE).query(back, workers=1)
    return float(np.mean(d <= tol))


def _surface(rec) -> float:
    """The outer surface of an item's body (m^2): what its points sample."""
    L, W, D = rec.size
    if rec.type == "omni":
        return math.pi * max(W, D) * L
    if rec.type == "dish":
        return 2 * math.pi * (0.5 * L) ** 2
    return 2 * (L * W + L * D + W * D)


def _errors(reg: dict, rec, rot_sigma: float, align_sigma: float, res: float,
            repeat: float = 0.0) -> tuple[np.ndarray, float, float]:
    """(translation error per axis (3,), azimuth error, tilt error (degrees)) of a registration: the residual
    over the independent measurements -- the points, at most one per resolution cell of the body's surface
    (neighbouring points share their errors: blur, blobs, a missing patch) -- with the alignment's error and
    ``repeat``, how far one feature of the two clouds lies apart on an unchanged structure (the joints'
    residual scatter per axis), over the item's levers for the angles."""
    n = max(min(reg["kept"], _surface(rec) / max(res, 1e-3) ** 2), 1.0)
    s_pt = reg["rms"] / math.sqrt(3.0)
    st = np.full(3, s_pt / math.sqrt(n))
    st = np.sqrt(st ** 2 + align_sigma ** 2 + repeat ** 2)
    src = reg["src"] - reg["src"].mean(axis=0)
    ax = rec.axes()
    # levers: about the vertical (azimuth) the horizontal spread; about the width axis (tilt) the spread across it
    lev_az = math.sqrt(max(np.mean(src[:, 0] ** 2 + src[:, 1] ** 2), 1e-6))
    q = src - np.outer(src @ ax[1], ax[1])
    lev_t = math.sqrt(max(np.mean((q * q).sum(axis=1)), 1e-6))
    s_az = math.degrees(math.sqrt((s_pt / (math.sqrt(n) * lev_az)) ** 2 + rot_sigma ** 2 + (repeat / lev_az) ** 2))
    s_t = math.degrees(math.sqrt((s_pt / (math.sqrt(n) * lev_t)) ** 2 + rot_sigma ** 2 + (repeat / lev_t) ** 2))
    return st, s_az, s_t


def _front(fr: Frame, centre: np.ndarray, axes: np.ndarray, half: np.ndarray, tol: float, repeat: float = 0.0):
    """(the front face's outward normal, its azimuth error, its tilt error (degrees)) of the body in the box
    ``centre`` / ``axes`` (rows: length, width, depth = boresight) / ``half`` of ``fr``'s points: the points
    within ``tol`` of the front face's plane fitted by their principal axes; None with too few.  Errors: the
    plane's residual over its points and their spread along the width (azimuth) and the length (tilt), and
    ``repeat`` (the joints' residual scatter: how far one feature of two clouds lies apart) as the error of
    each resolution cell of the face; what they leave out, the calibration over the items takes in."""
    grow = np.array([tol, tol, half[2] + tol])
    p = fr.box(centre, axes, half + grow)
    if len(p) < MIN_POINTS:
        return None
    q = (p - centre) @ axes.T
    # the face's own points: near its plane, inside its outline (the sides' front edges left out)
    p = p[(np.abs(q[:, 2] - half[2]) <= tol) & (np.abs(q[:, 1]) <= FACE_SHARE * half[1])
          & (np.abs(q[:, 0]) <= FACE_SHARE * half[0])]
    if len(p) < MIN_POINTS:
        return None
    c = p.mean(axis=0)
    vals, vecs = np.linalg.eigh(np.cov((p - c).T))
    n = vecs[:, 0]
    if n @ axes[2] < 0:
        n = -n
    m = len(p)
    res = math.sqrt(max(vals[0], 1e-12))
    sw = math.sqrt(max(float(((p - c) @ axes[1]) @ ((p - c) @ axes[1])) / len(p), 1e-6))
    sl = math.sqrt(max(float(((p - c) @ axes[0]) @ ((p - c) @ axes[0])) / len(p), 1e-6))
    cells = max(4.0 * FACE_SHARE ** 2 * half[0] * half[1] / max(tol, 1e-3) ** 2, 1.0)
    s_az = math.degrees(math.hypot(res / (math.sqrt(m) * sw), repeat / (math.sqrt(cells) * sw)))
    s_t = math.degrees(math.hypot(res / (math.sqrt(m) * sl), repeat / (math.sqrt(cells) * sl)))
    return n, s_az, s_t


def _pair(recs_a: list, recs_b: list) -> list[tuple[int, int]]:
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
    rows, cols = _linear_sum_assignment()(cost)
    return [(int(i), int(j)) for i, j in zip(rows, cols) if ok[i, j]]


def _linear_sum_assignment():
    """scipy's ``linear_sum_assignment`` (the Hungarian method), loaded from its own extension module without
    the rest of scipy.optimize (about 0.2 s of CPU: :func:`towerskel.core.spatial.scipy_module`)."""
    from ..spatial import scipy_module

    return scipy_module("scipy.optimize._lsap").linear_sum_assignment


def compare_appliances(recs_a: list, recs_b: list, fa: Frame, fb: Frame, offset, align,
                       density_ratio: float = 1.0, alpha: float = FAMILY_ALPHA, structural=None,
                       tol: float = 0.05, workers: int = 1) -> dict:
    """The appliance changes (see the module doc). ``recs_b`` already in the earlier frame; ``fa`` / ``fb``: both
    clouds (:class:`Frame`); ``density_ratio``: later points per earlier point on an unchanged member;
    ``structural(points)``: which points (earlier frame, local) a structural member explains; ``tol``: the
    distance within which a registered point is found (the run's resolution); ``workers`` 2: the items'
    registrations shared with a forked process (:func:`.forked.split`: each item's uses only the two
    inventories and frames; the same answers)."""
    from ..inventory.record import TYPE_LETTER, azimuth_of, tilt_of
    from .forked import split

    offset = np.asarray(offset, dtype=np.float64)
    structural = structural or (lambda p: np.zeros(len(p), dtype=bool))
    pairs = dict(_pair(recs_a, recs_b))
    rot_sigma = float(np.sqrt(np.mean(np.diag(align.cov)[3:6]))) if align.cov is not None else 0.0
    repeat = float(align.sigma0) if np.isfinite(align.sigma0) else 0.0
    used = {}
    for r in recs_a:
        L = TYPE_LETTER[r.type]
        if r.id and r.id[0] == L and r.id[1:].isdigit():
            used[L] = max(used.get(L, 0), int(r.id[1:]))
    measured, rows, ids_b, accounted = [], [], {}, set()

    def measure_one(rec, src_fr, dst_fr, partner, sign, ident, a_rec, b_rec):
        c = np.asarray(rec.centre) - offset
        shift = None if partner is None else np.asarray(partner.centre) - np.asarray(rec.centre)
        others = [o for o in recs_a + recs_b if o is not rec and o is not partner and o.type != rec.type
                  or (o.type == rec.type and o is not rec and o is not partner
                      and np.linalg.norm(np.asarray(o.centre) - np.asarray(rec.centre)) > 0.5 * max(rec.size))]
        reg = _register(rec, src_fr, dst_fr, offset, structural, tol, shift, others)
        row = _row(a_rec, b_rec, ident)
        if reg is None or reg["share"] < FOUND_SHARE:
            return row, reg, None
        if reg["share"] < CHANGE_SHARE:  # shown, but only part of it registers: its motion is not measured
            row.update({"state": "not measured", "found_share": reg["share"],
                        "note": f"{100 * reg['share']:.0f} % of its points register onto the other survey's: "
                                "too few to measure its motion"})
            aim, z = aim_of(rec, src_fr, dst_fr, sign, c, np.zeros(3), np.eye(3))
            if not aim:  # its mount behind it (a pipe, brackets) stays where a turned item's face turns
                return row, reg, "partial"
            row.update(aim, state="measured", note=row["note"] + "; its aim measured on its front face where it was")
            return row, reg, z
        out, z = motion_of(rec, src_fr, dst_fr, sign, c, reg)
        if reg["unbacked"]:
            # measured unmoved, as a slide; the slide's own reading kept for the replaced rule (_decide)
            still = dict(reg, R=np.eye(3), t=np.zeros(3), share=reg["unmoved_share"])
            slid = (out, z)
            out, z = motion_of(rec, src_fr, dst_fr, sign, c, still)
            out["note"] = ("its registration slid along its length, but the other survey shows no body past its "
                           "leading end: slid along its own shape, taken as unmoved")
            out["_slid"] = slid
        row.update(out)
        return row, reg, z

    def motion_of(rec, src_fr, dst_fr, sign, c, reg):
        """(the row's figures, their changes in units of their errors) of a registration ``reg`` of ``rec``."""
        R, t = reg["R"], reg["t"]
        if sign < 0:  # registered later -> earlier: the change is the inverse motion
            R, t = R.T, -R.T @ t
        move = t  # the centre's displacement (the registration runs about the centre)
        s_al = math.sqrt(np.diag(align.sigma_at(c[None])[0]).mean())
        st, s_az, s_t = _errors(reg, rec, rot_sigma, s_al, tol, repeat)
        out = {"state": "measured", "move_vector": move.tolist(), "move_m": float(np.linalg.norm(move)),
               "move_sigma_m": float(np.linalg.norm(st) / math.sqrt(3)), "found_share": reg["share"],
               "registration_rms_m": reg["rms"], "rotation_deg": _angle(R)}
        ax = rec.axes()
        out.update({"move_along_length_m": float(move @ ax[0]), "move_along_width_m": float(move @ ax[1]),
                    "move_along_depth_m": float(move @ ax[2])})
        z = {"move": float(np.linalg.norm(move / st))}
        if reg["ambiguous"]:
            out["note"] = ("its registration slid along its own shape without finding more of it: taken as "
                           "unmoved")
        aim, z_aim = aim_of(rec, src_fr, dst_fr, sign, c, move, R)
        out.update(aim)
        z.update(z_aim)
        return out, z

    def _length(row, a, b, reg) -> None:
        """The paired ``a`` (earlier) and ``b`` (later): their bodies' spans along the length in the two clouds
        (:func:`length_change`) and the share of the later item the earlier cloud shows, moved back by ``reg``'s
        motion (:func:`_explained`; where it is when not measured), in the row."""
        others = [o for o in recs_a + recs_b if o is not a and o is not b]
        R, t = (reg["R"], reg["t"]) if reg is not None else (np.eye(3), np.zeros(3))
        slide = float(t @ a.axes()[0])  # the registration's move along the length
        lc = length_change(a, b, fa, fb, offset, structural, others, tol, slide)
        if lc is None:
            return
        (e0, e1), (l0, l1) = lc["earlier_span"], lc["later_span"]
        # how far the earlier body, moved where it registered, runs past the later body's seen span at an end
        row.update({"length_earlier_m": lc["earlier_m"], "length_later_m": lc["later_m"],
                    "length_change_m": lc["change_m"],
                    "length_overhang_m": max(l0 - (e0 + slide), (e1 + slide) - l1),
                    "later_found_share": _explained(b, fb, fa, offset, np.asarray(a.centre) - offset, R, t,
                                                    structural, tol, others)})

    def aim_of(rec, src_fr, dst_fr, sign, c, move, R):
        """(the row's azimuth and tilt figures, their changes in units of their errors) of an aimed item: its
        front face in each survey (its mount behind it never turns with it), earlier where the item was,
        later where it was registered; ({}, {}) for an item not aimed or a face not measured."""
        if rec.boresight is None or rec.type not in AIMED:
            return {}, {}
        fa_, fb_ = (src_fr, dst_fr) if sign > 0 else (dst_fr, src_fr)
        ax = rec.axes()
        half = 0.5 * np.array(rec.size)
        # the record is the earlier item (sign > 0) or the later one (sign < 0); R, move: earlier -> later
        fr_a = _front(fa_, c if sign > 0 else c - move, ax if sign > 0 else ax @ R, half, tol, repeat)
        fr_b = _front(fb_, c + move if sign > 0 else c, ax @ R.T if sign > 0 else ax, half, tol, repeat)
        if fr_a is None or fr_b is None:
            return {}, {}
        (b0, sa0, st0), (b1, sa1, st1) = fr_a, fr_b
        daz = (azimuth_of(b1) - azimuth_of(b0) + 180.0) % 360.0 - 180.0
        dt = tilt_of(b1) - tilt_of(b0)
        s_az = math.sqrt(sa0 ** 2 + sa1 ** 2 + math.degrees(rot_sigma) ** 2)
        s_t = math.sqrt(st0 ** 2 + st1 ** 2 + math.degrees(rot_sigma) ** 2)
        return ({"azimuth_earlier_deg": azimuth_of(b0), "azimuth_later_deg": azimuth_of(b1),
                 "azimuth_change_deg": daz, "azimuth_sigma_deg": s_az, "tilt_earlier_deg": tilt_of(b0),
                 "tilt_later_deg": tilt_of(b1), "tilt_change_deg": dt, "tilt_sigma_deg": s_t},
                {"azimuth": abs(daz) / s_az, "tilt": abs(dt) / s_t})

    def earlier_item(i):
        """The earlier item ``i`` registered onto the later cloud, and its length against its partner's."""
        a = recs_a[i]
        j = pairs.get(i)
        b = recs_b[j] if j is not None else None
        row, reg, z = measure_one(a, fa, fb, b, +1, a.id, a, b)
        if b is not None:
            _length(row, a, b, reg if z not in (None, "partial") else None)
        return row, z

    for i, (a, (row, z)) in enumerate(zip(recs_a, split(earlier_item, len(recs_a), workers))):
        j = pairs.get(i)
        if z == "partial":
            if j is not None:
                ids_b[j] = a.id
                accounted.add(j)
            rows.append(row)
            continue
        if z is not None:
            if j is not None:
                ids_b[j] = a.id
                accounted.add(j)
            measured.append((row, z))
            moved_centre = np.asarray(a.centre) + np.asarray(row.get("move_vector", np.zeros(3)))
            for jj, bb in enumerate(recs_b):  # later items where this one was found are this one
                if jj not in accounted and bb.type == a.type and \
                        np.linalg.norm(np.asarray(bb.centre) - moved_centre) <= 0.5 * max(a.size):
                    accounted.add(jj)
                    ids_b[jj] = a.id
            rows.append(row)
            continue
        na = len(_rec_box(fa, a, offset))
        nb = len(_rec_box(fb, a, offset))
        share = nb / max(na * density_ratio, 1e-9)
        row["points_share_later"] = share
        if share < ABSENT_SHARE and a.confidence < MIN_CONFIDENCE:
            row.update({"state": "not measured", "note": f"gone from the later cloud, but the earlier inventory "
                                                        f"was not sure of it (confidence {a.confidence:.2f})"})
        elif share < ABSENT_SHARE:
            row.update({"state": "measured", "change": "removed",
                        "note": f"the later cloud holds {100 * share:.0f} % of its points in its box"})
        else:
            row.update({"state": "not measured", "note": f"the later cloud holds {100 * share:.0f} % of its points "
                                                        "in its box, but they do not register onto it"})
        if j is not None:
            ids_b[j] = a.id
            accounted.add(j)
        rows.append(row)
    later_only = [j for j in range(len(recs_b)) if j not in accounted]
    for j in later_only:
        L = TYPE_LETTER[recs_b[j].type]
        used[L] = used.get(L, 0) + 1
        ids_b[j] = f"{L}{used[L]:02d}"

    def later_item(k):
        """The later item ``later_only[k]`` (no earlier one accounts for it) registered onto the earlier cloud."""
        j = later_only[k]
        row, _, z = measure_one(recs_b[j], fb, fa, None, -1, ids_b[j], None, recs_b[j])
        return row, z

    for j, (row, z) in zip(later_only, split(later_item, len(later_only), workers)):
        b = recs_b[j]
        if z == "partial":
            rows.append(row)
            continue
        if z is not None:  # shown by both clouds: the earlier inventory missed it
            row["note"] = "the earlier inventory did not find it; its points are there"
            measured.append((row, z))
            rows.append(row)
            continue
        nb = len(_rec_box(fb, b, offset))
        na = len(_rec_box(fa, b, offset))
        share = na * density_ratio / max(nb, 1e-9)
        row["points_share_earlier"] = share
        if share < ABSENT_SHARE and b.confidence < MIN_CONFIDENCE:
            row.update({"state": "not measured", "note": f"not in the earlier cloud, but the later inventory was "
                                                        f"not sure of it (confidence {b.confidence:.2f})"})
        elif share < ABSENT_SHARE:
            row.update({"state": "measured", "change": "added",
                        "note": f"the earlier cloud holds {100 * share:.0f} % of its points in its box"})
        else:
            row.update({"state": "not measured", "note": f"the earlier cloud holds {100 * share:.0f} % of its "
                                                        "points in its box, but they do not register onto it"})
        rows.append(row)
    k = math.sqrt(2.0 * math.log(max(3 * len(measured), 1) / alpha))
    cal = _calibration(measured, k)
    _decide(measured, k, cal, tol)
    return {"rows": rows, "k": k, "calibration": cal, "later_ids": ids_b, "pairs": len(pairs),
            "registered": len(measured)}


def _decide(measured: list, k: float, cal: dict, tol: float) -> None:
    """Each registered item's change (its row's ``change``), at ``k`` of its errors scaled by its type's
    calibration factors ``cal`` (:func:`_calibration`); the errors in the row scaled likewise."""
    for row, z in measured:
        f = cal.get(row["type"], cal["all"])
        slid = row.pop("_slid", None)
        if slid is not None:  # a slide taken as unmoved (_lead_unbacked): unless its slide is another item's
            slid_row = dict(row, **slid[0])
            slid_changes = _changes(slid[1], slid_row, k, f, tol)
            if slid_changes and _replaced(slid_row, slid_changes):
                row.update(slid[0])
                z = slid[1]
        changes = _changes(z, row, k, f, tol)
        if changes and _replaced(row, changes):
            # the earlier item registered onto part of another one: its "motion" is no change of it
            changes = ["replaced"]
            row["note"] = (f"another {row['type']} on its mount: its body runs {row['length_later_m']:.2f} m along "
                           f"its length in the later cloud, {row['length_earlier_m']:.2f} m in the earlier one; read "
                           f"as one item it would have {_as_change(row, z, k, f, tol)}")
        row["change"] = ", ".join(changes)
        if "move_sigma_m" in row:
            row["move_sigma_m"] *= f["move"]
        if "azimuth_sigma_deg" in row:
            row["azimuth_sigma_deg"] *= f["azimuth"]
            row["tilt_sigma_deg"] *= f["tilt"]
        row["threshold_sigmas"] = k
        row["calibration"] = f


def _changes(z: dict, row: dict, k: float, f: dict, tol: float) -> list:
    """The changes a registered item's ``z`` (its changes in units of their errors) read at ``k`` of its errors
    scaled by ``f``: a move also beyond what the surfaces resolve (``tol``)."""
    changes = []
    if "move" in z and z["move"] > k * f["move"] and row["move_m"] > tol:
        changes.append("moved")
    if "azimuth" in z and z["azimuth"] > k * f["azimuth"]:
        changes.append("re-aimed")
    if "tilt" in z and z["tilt"] > k * f["tilt"]:
        changes.append("re-tilted")
    return changes


def _replaced(row: dict, changes: list) -> bool:
    """Whether a paired item whose registration reads a change is two items (see :data:`REPLACED_M`): its body
    runs a different length in the two clouds by REPLACED_M, the inventories' stated lengths differ that much
    the same way, and the registration does not hold one body moved along its length: one of them registers onto
    the other on under :data:`CHANGE_SHARE` of its points, or it moved less than REPLACED_M along its length (on
    the same mount; a moved body all there whose span lost an end in one cloud moved the whole way), or its
    registration also turned it (``changes``: a re-aim or re-tilt) and the earlier body, moved where it registered,
    runs REPLACED_M past the later body's seen span at an end (``length_overhang_m``: a longer body slid along its
    length onto a shorter one and the unit below it).  A move alone with such an overhang stays a move: a panel
    moved 0.3 m down over the unit below it loses its lower end into the unit's box in the later cloud and
    overhangs as much (tall-slender blurred 3 of the cached pairs)."""
    if "length_change_m" not in row:
        return False
    d = row["length_change_m"]
    stated = row["later_size_m"][0] - row["earlier_size_m"][0]
    if abs(d) < REPLACED_M or abs(stated) < REPLACED_M or stated * d <= 0:
        return False
    back = row["later_found_share"]
    return bool(row["found_share"] < CHANGE_SHARE or (np.isfinite(back) and back < CHANGE_SHARE)
                or abs(row.get("move_along_length_m", 0.0)) < REPLACED_M
                or (row.get("length_overhang_m", 0.0) >= REPLACED_M and any(c != "moved" for c in changes)))


def _as_change(row: dict, z: dict, k: float, f: dict, tol: float) -> str:
    """What a replaced item's registration onto the other one would have read as (the note's words)."""
    out = []
    if "move" in z and z["move"] > k * f["move"] and row["move_m"] > tol:
        out.append(f"moved {100 * row['move_m']:.1f} cm")
    if "azimuth" in z and z["azimuth"] > k * f["azimuth"]:
        out.append(f"re-aimed {row['azimuth_change_deg']:+.1f} deg")
    if "tilt" in z and z["tilt"] > k * f["tilt"]:
        out.append(f"re-tilted {row['tilt_change_deg']:+.1f} deg")
    return ", ".join(out)


def _calibration(measured: list, k: float) -> dict:
    """Per type (and ``all``): the factors ``f >= 1`` the errors are scaled by -- the median of the registered
    items' changes in units of their errors over its value for a Gaussian (1.538 for a 3-D move, 0.674 for an
    angle), from :data:`MIN_CALIBRATE` items or more (a type with fewer takes all types' factors), over the items
    the factor reads unchanged (:func:`_unchanged_factor`)."""
    meds = {"move": 1.5382, "azimuth": 0.6745, "tilt": 0.6745}

    def factors(zs: list) -> dict:
        out = {}
        for q, med in meds.items():
            v = [z[q] for z in zs if q in z]
            out[q] = _unchanged_factor(v, med, k) if len(v) >= MIN_CALIBRATE else 1.0
        return out

    cal = {"all": factors([z for _, z in measured])}
    for t in {row["type"] for row, _ in measured}:
        zs = [z for row, z in measured if row["type"] == t]
        if len(zs) >= MIN_CALIBRATE:
            cal[t] = factors(zs)
    return cal


def _unchanged_factor(v, med: float, k: float) -> float:
    """The factor ``f >= 1`` of changes ``v`` (in units of their errors; ``med``: their median for a Gaussian)
    calibrated on the items it reads unchanged: the largest is left out while it lies beyond ``k`` times the
    factor of the others, down to :data:`CALIBRATE_KEEP` items.  With three panels of which two read a change (a
    planted move, a false slide) the plain median is a changed item's own change and hides the move (default
    drone seed 1: a factor of 77.6).  The items left out are those reported (the factor only falls as they go),
    those kept are not (with ``k`` above twice ``med``, two kept are never beyond their own median's level)."""
    v = np.sort(np.asarray(v, dtype=float))
    while len(v) > CALIBRATE_KEEP and v[-1] > k * max(1.0, float(np.median(v[:-1])) / med):
        v = v[:-1]
    return float(max(1.0, np.median(v) / med))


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
