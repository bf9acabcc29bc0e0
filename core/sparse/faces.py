"""The body's four faces as offsets that change with height; the legs where they meet.

A face is an offset along u (faces u+ and u-) or t (t+ and t-) that is
linear between knots -- the body's foot, the knee where the legs stop
splaying, the top of the lower body, the top -- so each leg is a polyline
with a knee.  Every member of a face lies in its plane (legs, horizontals,
diagonals), so a face is fitted on all the points of its plane, not only the
few on the legs.

* **lower body** (from the foot up to the first height where the slices'
  extent jumps: an arm, its insulators, wires): per face, two lines meeting
  at the knee, each the line on which points lie in the most height slices
  (a Hough search over offset and slope on the face's half of the body;
  counting slices, not points, favours the face -- legs, horizontals' ends,
  the face's own braces, all the way up -- over a horizontal band or a
  cluster); the knee is searched in half metres for the best sum over the
  four faces;
* **upper body** (the arms' zone): the body there is no wider than at the top
  of the lower body, so the points outside that section grown by a margin
  are arms, insulators and wires; the arm bands (:mod:`.arms`) are left out
  too; each face is then the straight line with the best score on the
  remaining points (for the faces across the arms, u, only the points near
  the other two faces: the corners, where the legs are; insulator strings
  hang in the middle).

A line's score counts the height slices holding a point on it, less
``OUTSIDE_WEIGHT`` for every slice holding a point outside it: a face has
next to nothing outside, while a line through the body's inside (where the
other faces' crossing members are) has the outer points beyond it.
Opposite faces are fitted as a pair: mirror images about a vertical axis
(their slopes opposite, within ``LEAN``) unless fitting them apart scores
``SYMMETRY_MARGIN`` slices more -- a face the scan barely saw (one side is
shadowed) then follows its opposite.

Faces: 0 = u+, 1 = t+, 2 = u-, 3 = t- (counter-clockwise, as the legs
0 = (u+, t-), 1 = (u+, t+), 2 = (u-, t+), 3 = (u-, t-); face f lies between
legs f and f + 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: (axis, sign) of each face: face 0 is u+ (axis 0, +1) ...
FACE_AXES = ((0, 1.0), (1, 1.0), (0, -1.0), (1, -1.0))
#: the faces meeting at each leg: leg k lies on faces k - 1 and k
LEG_FACES = ((3, 0), (0, 1), (1, 2), (2, 3))
#: slopes (offset per metre of height) tried for a face
SLOPES = np.arange(-0.40, 0.4001, 0.01)
#: a face may lean outwards going up by at most this slope (the body narrows upwards)
WIDEN = 0.02
#: offsets tried, this far apart (m)
OFFSET_STEP = 0.05
#: height of the slices counted by the line search (m)
COUNT_SLICE = 0.5
#: in the upper body, the u faces are fitted on the points this close to a t face (m)
CORNER = 0.5
#: the upper body's faces start at most this far inside the lower body's top, and this far outside (m)
WAIST_STEP, WAIST_OUT = 1.0, 0.2
#: the lower body's faces meet the upper body's over this height (m)
TRANSITION = 1.0
#: opposite faces are mirror images (their slopes add up to at most LEAN: a vertical axis) unless
#: fitting them apart scores this many slices more
SYMMETRY_MARGIN = 3.0
LEAN = 0.06
#: ... in the upper body, where one face of the pair is often seen in a few places only
UPPER_LEAN = 0.03
#: a point farther than this outside a face line counts against it (m)
OUTSIDE = 0.35
#: ... and costs this many slices with a point on it (a face has next to nothing outside it)
OUTSIDE_WEIGHT = 3
#: ... on the faces across the arms in the upper body, where arm chords and insulator strings leave them, this many
UPPER_OUTSIDE_WEIGHT = 1
#: a slice's extent "jumps" (the lower body ends) when it exceeds the lower body's by this much (m)
JUMP = 1.0


@dataclass
class Faces:
    """Knot heights and, per face, the offset at each knot (its signed coordinate along its axis)."""

    knots: np.ndarray  # (K,)
    values: np.ndarray  # (4, K)
    knee: float
    lower_top: float  # where the lower body ends (the first jump of the slices' extent)
    support: np.ndarray  # (4,) height slices with a point on each face

    def offset(self, face: int, z) -> np.ndarray:
        """The face's coordinate (u for faces 0 and 2, t for 1 and 3) at heights ``z`` (linear beyond the ends)."""
        return interp(np.asarray(z, dtype=np.float64), self.knots, self.values[face])

    def corner(self, leg: int, z) -> np.ndarray:
        """(len(z), 3) positions (u, t, z) of a leg."""
        z = np.atleast_1d(np.asarray(z, dtype=np.float64))
        fa, fb = LEG_FACES[leg]
        uv = {FACE_AXES[fa][0]: self.offset(fa, z), FACE_AXES[fb][0]: self.offset(fb, z)}
        return np.c_[uv[0], uv[1], z]

    def centre(self, z) -> np.ndarray:
        """(len(z), 2) plan centre (u, t) of the section."""
        z = np.atleast_1d(np.asarray(z, dtype=np.float64))
        return np.c_[0.5 * (self.offset(0, z) + self.offset(2, z)), 0.5 * (self.offset(1, z) + self.offset(3, z))]

    def half(self, z) -> np.ndarray:
        """(len(z), 2) half-widths of the section along u and t."""
        z = np.atleast_1d(np.asarray(z, dtype=np.float64))
        return np.c_[0.5 * (self.offset(0, z) - self.offset(2, z)), 0.5 * (self.offset(1, z) - self.offset(3, z))]

    def outside(self, utz: np.ndarray) -> np.ndarray:
        """(N, 2) how far each point lies beyond the section along u and t (negative: inside)."""
        c, h = self.centre(utz[:, 2]), self.half(utz[:, 2])
        return np.abs(utz[:, :2] - c) - h


def interp(z: np.ndarray, knots: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Piecewise-linear through the knots, continued linearly beyond the first and last."""
    if len(knots) == 1:
        return np.full(np.shape(z), values[0])
    out = np.interp(z, knots, values)
    s0 = (values[1] - values[0]) / (knots[1] - knots[0])
    s1 = (values[-1] - values[-2]) / (knots[-1] - knots[-2])
    out = np.where(z < knots[0], values[0] + s0 * (z - knots[0]), out)
    return np.where(z > knots[-1], values[-1] + s1 * (z - knots[-1]), out)


# ------------------------------------------------------------------------------------------ slices
def slice_extents(utz: np.ndarray, foot: float, slice_height: float) -> np.ndarray:
    """Rows (mid height, points, u low, u high, t low, t high) per slice: the 3rd / 97th percentiles."""
    sid = np.floor((utz[:, 2] - foot) / slice_height).astype(np.int64)
    rows = []
    for k in np.unique(sid):
        idx = np.flatnonzero(sid == k)
        if len(idx) < 3:
            continue
        q = np.percentile(utz[idx, :2], [3, 97], axis=0)
        rows.append((foot + (k + 0.5) * slice_height, len(idx), q[0, 0], q[1, 0], q[0, 1], q[1, 1]))
    return np.array(rows).reshape(-1, 6)


def lower_top(utz: np.ndarray, foot: float, top: float, slice_height: float) -> float:
    """The height where the lower body ends: the first slice (above a sixth of the height) whose
    extent along u or t exceeds the widest of the three slices below it by more than :data:`JUMP`."""
    rows = slice_extents(utz, foot, slice_height)
    H = top - foot
    wu, wt = rows[:, 3] - rows[:, 2], rows[:, 5] - rows[:, 4]
    for i in range(3, len(rows)):
        if rows[i, 0] < foot + H / 6:
            continue
        if wu[i] > wu[i - 3:i].max() + JUMP or wt[i] > wt[i - 3:i].max() + JUMP:
            return float(rows[i, 0] - 0.5 * slice_height)
    return float(foot + 0.6 * H)


# ------------------------------------------------------------------------------------ line search
def face_slopes(sign: float) -> np.ndarray:
    """The slopes tried for a face on the ``sign`` side: all but those widening it upwards."""
    return SLOPES[sign * SLOPES <= WIDEN + 1e-9]


def line_scores(z, v, z0, z1, sign, delta, offs, ref, weight=None) -> tuple[np.ndarray, np.ndarray]:
    """(slopes, scores (slopes, offsets)) of the lines ``v = offs + slope (z - ref)`` over the COUNT_SLICE
    slices of [z0, z1]: +1 per slice holding a point within ``delta`` of the line, ``-weight`` (default
    OUTSIDE_WEIGHT) per slice holding a point more than OUTSIDE outside it (``sign``: the outer side)."""
    slopes = face_slopes(sign)
    S = np.zeros((len(slopes), len(offs)))
    m = (z >= z0) & (z <= z1)
    if not m.any() or not len(offs):
        return slopes, S
    w = OUTSIDE_WEIGHT if weight is None else weight
    for rows, near, out in _slice_flags(z[m], v[m], z0, sign, delta, np.asarray(offs), ref, slopes):
        S[rows] = near.sum(axis=2) - w * out.sum(axis=2)
    return slopes, S


#: the line searches look at this many (slope, point, offset) triples at a time at most
TRIPLES_AT_ONCE = 1_000_000


def _slice_flags(zz, vv, z0, sign, delta, offs, ref, slopes, counts_outside=None):
    """For the lines ``v = offs + slope (z - ref)`` (every slope x offset) and the points (zz, vv), per
    COUNT_SLICE slice from ``z0`` holding a point: whether a point lies within ``delta`` of the line and
    whether one lies more than OUTSIDE outside it (``sign``: the outer side; only the points
    ``counts_outside`` marks count there, default all).  Yields (slope rows, near, out) a few slopes at a
    time, near and out (slopes, offsets, slices held) boolean; :func:`slices_held` names those slices.

    A point's signed distance beyond the line, ``sign (v - (offset + slope (z - ref)))``, falls as the
    offset grows: on evenly spaced offsets the lines it lies near are a run of a few offsets, those it lies
    outside of all offsets below one (or above one, on the minus side).  Each distance is worked out as
    written here only for the offsets about those ends (where the offsets are evenly spaced), so that the
    flags are those of every pair."""
    sid = np.floor((zz - z0) / COUNT_SLICE).astype(np.int64)
    o = np.argsort(sid, kind="stable")  # by slice: each slice's points together (the order changes no figure)
    zz, vv, sid = zz[o], vv[o], sid[o]
    starts = np.flatnonzero(np.r_[True, sid[1:] != sid[:-1]])
    counts = np.ones(len(zz), dtype=bool) if counts_outside is None else counts_outside[o]
    n_off, n_held = len(offs), len(starts)
    if n_off > 1 and (np.diff(offs) < 0).any():
        raise ValueError("the face search's offsets must be ascending")
    step = (offs[-1] - offs[0]) / (n_off - 1) if n_off > 1 else OFFSET_STEP
    even = n_off < 3 or (step > 0 and bool(np.allclose(np.diff(offs), step, rtol=0.0, atol=1e-9 * step)))
    near_span = min(n_off, int(np.ceil(2.0 * delta / step)) + 4) if even else n_off
    end_span = min(n_off, 4) if even else n_off
    dz = zz[None, :] - ref
    per = max(1, TRIPLES_AT_ONCE // max(1, len(zz) * (near_span + end_span)))
    held = np.arange(n_off)[None, :, None]
    for a in range(0, len(slopes), per):
        rows = slice(a, min(a + per, len(slopes)))
        along = slopes[rows, None] * dz  # (slopes, points)
        about = vv[None, :] - along  # where the lines through the points cross z = ref (only to place the runs)

        def beyond(first, span):
            """(offsets, signed distances beyond them) for the ``span`` offsets from ``first`` (kept in range)."""
            first = np.clip(first, 0, n_off - span)[..., None] + np.arange(span)
            return first, sign * (vv[None, :, None] - (offs[first] + along[..., None]))

        j, r = beyond(np.floor((about - delta - offs[0]) / step).astype(np.int64) - 1, near_span)
        s_i, p_i, k_i = np.nonzero(np.abs(r) < delta)
        near = np.zeros((rows.stop - rows.start, n_off, n_held), dtype=bool)
        near[s_i, j[s_i, p_i, k_i], np.searchsorted(starts, p_i, side="right") - 1] = True
        edge = about - sign * OUTSIDE  # the offset where a point passes from outside the line to inside
        j, r = beyond(np.floor((edge - offs[0]) / step).astype(np.int64) - 1, end_span)
        out_here = r > OUTSIDE
        if sign > 0:  # outside the lines of the offsets below the first it is not outside of
            first_in = np.where(counts, j[..., 0] + out_here.sum(axis=2), 0)
            out = held < np.maximum.reduceat(first_in, starts, axis=1)[:, None, :]
        else:  # outside the lines of the offsets from the first it is outside of
            first_out = np.where(counts, j[..., 0] + (~out_here).sum(axis=2), n_off)
            out = held >= np.minimum.reduceat(first_out, starts, axis=1)[:, None, :]
        yield rows, near, out


def slices_held(zz, z0) -> np.ndarray:
    """The COUNT_SLICE slices from ``z0`` holding a point of ``zz`` (ascending): the last axis of
    :func:`_slice_flags`."""
    return np.unique(np.floor((zz - z0) / COUNT_SLICE).astype(np.int64))


def side_offsets(v: np.ndarray, sign: float, side=None) -> np.ndarray:
    """Offsets tried for a face: between ``side`` (centre, outer limit), else between the middle and the
    end of the points' extent on the face's side."""
    if side is not None:
        lo, hi = sorted(side)
    else:
        p_lo, p_hi = np.percentile(v, [0.5, 99.5])
        med = 0.5 * (p_lo + p_hi)  # the middle of the extent: the median leans to the better-sampled face
        lo, hi = (med, p_hi) if sign > 0 else (p_lo, med)
    return np.arange(lo, hi + OFFSET_STEP, OFFSET_STEP)


def _outer(S: np.ndarray, offs: np.ndarray, sign: float) -> np.ndarray:
    """Scores with a tie-break towards the outer line."""
    span = max(float(np.ptp(offs)), 1e-9) if len(offs) else 1.0
    return S + 1e-3 * sign * (offs[None, :] - offs.mean()) / span


def pair_choice(Sa, slopes_a, offs_a, Sb, slopes_b, offs_b, sign_a=1.0, sign_b=-1.0, lean=None):
    """The lines of two opposite faces: ((slope a, offset a, score a), (slope b, offset b, score b)),
    mirror images (see the module doc) unless apart they score SYMMETRY_MARGIN more."""
    Ta, Tb = _outer(Sa, offs_a, sign_a), _outer(Sb, offs_b, sign_b)
    ja, jb = np.argmax(Ta, axis=1), np.argmax(Tb, axis=1)
    ra, rb = Ta[np.arange(len(slopes_a)), ja], Tb[np.arange(len(slopes_b)), jb]
    ia, ib = int(np.argmax(ra)), int(np.argmax(rb))
    free = ra[ia] + rb[ib]
    ok = np.abs(slopes_a[:, None] + slopes_b[None, :]) <= (LEAN if lean is None else lean) + 1e-9
    tot = np.where(ok, ra[:, None] + rb[None, :], -np.inf)
    sa, sb = np.unravel_index(int(np.argmax(tot)), tot.shape)
    if np.isfinite(tot[sa, sb]) and tot[sa, sb] + SYMMETRY_MARGIN > free:
        ia, ib = int(sa), int(sb)
    return ((float(slopes_a[ia]), float(offs_a[ja[ia]]), float(Sa[ia, ja[ia]])),
            (float(slopes_b[ib]), float(offs_b[jb[ib]]), float(Sb[ib, jb[ib]])))


def _support_table(z, v, z0, z1, sign, delta, free_below=None):
    """Lines on the face's side of [z0, z1]: their offsets at mid height and the cumulative scores, slice by
    slice from z0, of every (slope, offset) (see :func:`line_scores`); points below ``free_below`` never
    count against a line (bushes at the feet)."""
    m = (z >= z0) & (z <= z1)
    zz, vv = z[m], v[m]
    zm = 0.5 * (z0 + z1)
    offs = side_offsets(vv, sign)
    slopes = face_slopes(sign)
    ns = int(np.floor((z1 - z0) / COUNT_SLICE)) + 1
    near = np.zeros((len(slopes), len(offs), ns), dtype=np.int32)
    out = np.zeros_like(near)
    if len(zz):
        held = slices_held(zz, z0)
        counts = zz >= (z0 if free_below is None else free_below)
        for rows, n_flag, o_flag in _slice_flags(zz, vv, z0, sign, delta, offs, zm, slopes, counts):
            near[rows, :, held] = n_flag
            out[rows, :, held] = o_flag
    return offs, zm, slopes, np.cumsum(near - OUTSIDE_WEIGHT * out, axis=2)


def _pair_polylines(z, utz, tables, pair, foot, z_top, knee, delta):
    """Both faces of an opposite pair on [foot, knee] and, from their knee values, on [knee, z_top]:
    ((values at foot, knee, z_top), score) for each."""
    fa, fb = pair
    (axa, sga), (axb, sgb) = FACE_AXES[fa], FACE_AXES[fb]
    (oa, zm, sla, ca), (ob, _, slb, cb) = tables[fa], tables[fb]
    kb = min(max(int(np.floor((knee - foot) / COUNT_SLICE)) - 1, 0), ca.shape[2] - 1)
    (s_a, o_a, sc_a), (s_b, o_b, sc_b) = pair_choice(ca[:, :, kb], sla, oa, cb[:, :, kb], slb, ob, sga, sgb)
    rows = []
    for s, o, sc in ((s_a, o_a, sc_a), (s_b, o_b, sc_b)):
        rows.append([o + s * (foot - zm), o + s * (knee - zm), o + s * (z_top - zm), sc])
    if z_top > knee + COUNT_SLICE:
        ua = line_scores(z, utz[:, axa], knee, z_top, sga, delta, np.array([rows[0][1]]), knee)
        ub = line_scores(z, utz[:, axb], knee, z_top, sgb, delta, np.array([rows[1][1]]), knee)
        (s2a, _, u_a), (s2b, _, u_b) = pair_choice(ua[1], ua[0], np.array([rows[0][1]]),
                                                  ub[1], ub[0], np.array([rows[1][1]]), sga, sgb)
        for row, s2, u in ((rows[0], s2a, u_a), (rows[1], s2b, u_b)):
            row[2] = row[1] + s2 * (z_top - knee)
            row[3] += u
    return [((r[0], r[1], r[2]), r[3]) for r in rows]


def fit_lower(utz: np.ndarray, foot: float, z_top: float, params, ground: bool = False
              ) -> tuple[float, np.ndarray, np.ndarray]:
    """Knee and the four faces' values at (foot, knee, z_top) on the lower body's points, with their
    scores (see the module doc): for each knee height, each pair of opposite faces' best lines below it and
    from their values at the knee up to ``z_top``; the knee with the best sum over the faces, which must
    beat straight faces by two slices.  ``ground``: the cloud holds the ground, so bushes may stand at the
    feet (no point below ``params.vegetation_height`` counts against a face)."""
    z = utz[:, 2]
    delta = 0.25
    free = foot + params.vegetation_height if ground else None
    tables = [_support_table(z, utz[:, axis], foot, z_top, sign, delta, free) for axis, sign in FACE_AXES]

    def faces_at(knee):
        rows = [None] * 4
        for pair in ((0, 2), (1, 3)):
            ra, rb = _pair_polylines(z, utz, tables, pair, foot, z_top, knee, delta)
            rows[pair[0]], rows[pair[1]] = ra, rb
        return rows

    straight = faces_at(z_top)
    best = (sum(sc for _, sc in straight) + 2.0, z_top, straight)
    lo, _ = params.knee_range
    H = z_top - foot
    for knee in np.arange(foot + max(2.0, lo * H), z_top - 1.0, COUNT_SLICE):
        rows = faces_at(knee)
        total = sum(sc for _, sc in rows)
        if total > best[0]:
            best = (total, float(knee), rows)
    vals = np.array([v for v, _ in best[2]])
    support = np.array([sc for _, sc in best[2]])
    return best[1], vals, support


def fit_upper(utz: np.ndarray, z0: float, section: np.ndarray, top: float, bands, params) -> np.ndarray:
    """The four faces' values at ``z0 + TRANSITION`` and at ``top``: per pair of opposite faces the lines with
    the best scores on the points above ``z0`` inside the section at ``z0`` (``section``: the four faces'
    values there) grown by ``params.body_margin`` and outside the arm bands ``bands`` ((lo, hi) height
    ranges), each starting at ``z0`` at most WAIST_STEP inside its lower body's value and WAIST_OUT outside
    (the u faces on the points near the t faces; opposite faces' slopes add up to at most UPPER_LEAN)."""
    z = utz[:, 2]
    m = z > z0
    for lo, hi in bands:
        m &= ~((z >= lo) & (z <= hi))
    g = params.body_margin
    m &= (utz[:, 0] <= section[0] + g) & (utz[:, 0] >= section[2] - g)
    m &= (utz[:, 1] <= section[1] + g) & (utz[:, 1] >= section[3] - g)
    out = np.c_[section, section].astype(np.float64)
    z1 = z0 + TRANSITION
    for pair in ((1, 3), (0, 2)):  # the t faces first: the u faces are fitted on the points near them
        res = []
        for f in pair:
            axis, sign = FACE_AXES[f]
            sel = m
            if axis == 0:
                t_lo, t_hi = np.interp(z, [z1, top], out[3]), np.interp(z, [z1, top], out[1])
                sel = m & ((np.abs(utz[:, 1] - t_lo) < CORNER) | (np.abs(utz[:, 1] - t_hi) < CORNER))
            centre = 0.5 * (section[f] + section[(f + 2) % 4])
            inner = section[f] - sign * min(WAIST_STEP, 0.5 * abs(section[f] - centre))
            offs = side_offsets(None, sign, side=(inner, section[f] + sign * WAIST_OUT))
            slopes, S = line_scores(z[sel], utz[sel, axis], z0, top, sign, 0.25, offs, z0,
                                    UPPER_OUTSIDE_WEIGHT if axis == 0 else None)
            res.append((S, slopes, offs, sign))
        (sa, oa, _), (sb, ob, _) = pair_choice(res[0][0], res[0][1], res[0][2], res[1][0], res[1][1], res[1][2],
                                               res[0][3], res[1][3], lean=UPPER_LEAN)
        for f, s, o in ((pair[0], sa, oa), (pair[1], sb, ob)):
            if (m & (z > z0)).sum() >= 3:
                out[f] = (o + s * (z1 - z0), o + s * (top - z0))
    for a, b in ((0, 2), (1, 3)):  # never crossed: at least the narrowest section
        gap = out[a] - out[b]
        mid = 0.5 * (out[a] + out[b])
        short = gap < params.min_section
        out[a] = np.where(short, mid + params.min_section / 2, out[a])
        out[b] = np.where(short, mid - params.min_section / 2, out[b])
    return out


def fit_faces(utz: np.ndarray, foot: float, top: float, params, bands=(), ground: bool = False) -> Faces:
    """The faces of the body whose points (frame coordinates) are ``utz`` (see the module doc); ``ground``:
    the cloud holds the ground (see :func:`fit_lower`)."""
    z_top = lower_top(utz, foot, top, params.slice_height)
    low = utz[utz[:, 2] <= z_top]
    knee, vals, support = fit_lower(low, foot, z_top, params, ground)
    if top <= z_top + TRANSITION + 0.5:
        knots, values = np.array([foot, knee, max(top, z_top + 0.5)]), vals
    else:
        upper = fit_upper(utz, z_top, vals[:, 2], top, bands, params)
        knots = np.array([foot, knee, z_top, z_top + TRANSITION, top])
        values = np.c_[vals, upper]
    if knee >= knots[2] - 0.5:  # no separate knee
        keep = [k for k in range(len(knots)) if k != 1]
        knots, values = knots[keep], values[:, keep]
    return Faces(knots=knots, values=values, knee=knee, lower_top=z_top, support=support)
