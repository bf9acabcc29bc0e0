"""Find and measure the appliances in a tower's cloud: the inventory's search.

For the points no structural member explains (:mod:`.segment`):

1. **Body clusters**: touching cubes whose neighbourhood is a surface;
2. in each cluster, **boxes of opposite faces** (:mod:`.faces`): a panel or a
   radio unit among the others on its mount; the cluster's points inside a
   box are that box's;
3. what is left of the cluster is cut at the **valleys of its projections**
   (:func:`.segment.split_projections`) and each part's box kept when it
   covers its surface (:func:`.shapes.box_fill`); an upright part whose
   section **steps from a pipe's to a body's** is first cut there
   (:func:`.segment.cut_at_step`: a radio unit behind its panel, in one
   piece with its pipe) when the body's part measures as a radio unit;
4. a cluster that is round and flat as a whole is a **dish**;
5. **omni antennas** are straight vertical rods (:mod:`.segment`'s rod cubes)
   of at least :data:`OMNI_MIN_LENGTH_M`, outside the lattice, free at both
   ends (no points go on along the axis beyond them), carrying nothing (no
   body within :data:`OMNI_CLEAR_M` of the axis): a pipe mount carries its
   panels, the antenna pole and the handrail posts are held at their ends;
6. every item is **measured again** on the whole cloud's points inside its
   box (:mod:`.measure`) and **typed** by its shape and size
   (:func:`classify_box`), and is two faces apart (:func:`_one_layer`: a
   ladder blurred by the noise into one sheet is none); a panel or radio
   unit whose centre lies inside a larger one's box is a piece of it,
   dropped (:func:`_outside_others`); one appliance found twice (same type,
   facing the same way, centres closer than half its width) is one item
   (:func:`one_per_appliance`).

Returns the items in the lattice's local frame, with their points and a
confidence from them; :mod:`.inventory` turns them into records.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .body import TowerBody
from .faces import face_boxes, inside
from .measure import measure_box, measure_cylinder, measure_dish
from .segment import (body_cubes, candidates, clusters, cube_size, cut_at_step, section_runs, split_projections,
                      surface_density)
from .shapes import Box, box_fill, fit_box, frame, robust_box, squared_to_outline
from .voxels import components_26, voxelize

#: cubes of the face search (m)
FACE_CUBE_M = 0.03
#: a part left by the faces is kept when its box's surface is covered this much
MIN_PART_FILL = 0.55
#: panels: at least this long, this much longer than wide; radio units shorter and squarer
PANEL_MIN_LENGTH_M = 0.85
PANEL_MIN_ASPECT = 2.4
RRU_MIN_LENGTH_M = 0.25
#: a panel's length lies within this of the vertical (mechanical down-tilts are a few degrees)
PANEL_MAX_TILT_DEG = 25.0
BOX_MIN_WIDTH_M = 0.2  # panels and radio units are 0.26 m wide and more; pipes, rails and arms narrower
#: dishes: diameters (m) and flatness
DISH_SIZE_M = (0.25, 2.5)
#: a dish stands at least this far outside the legs' outline (m): it is mounted off the lattice
DISH_MIN_OUT_M = 0.15
#: omni antennas
OMNI_MIN_LENGTH_M = 0.8
OMNI_MAX_DIAMETER_M = 0.22
OMNI_CLEAR_M = 0.2
#: a rod with this many body cubes beside it carries something (a clamp or an arm's junction has fewer)
OMNI_CARRY_CUBES = 30
OMNI_MAX_LEAN_DEG = 15.0
OMNI_JOIN_GAP_M = 0.5
#: a rod end is free when fewer points than this share of its own per-metre count lie beyond it
FREE_END_SHARE = 0.15
FREE_END_REACH_M = (0.06, 0.35)


@dataclass
class Found:
    kind: str  # panel, rru, dish, omni, other
    centre: np.ndarray  # local
    axes: np.ndarray  # rows: length (up), width, depth (boresight)
    size: np.ndarray  # length, width, depth
    points: int
    fill: float
    faces: int
    residual: float = float("nan")
    radome: bool | None = None
    extra: dict = field(default_factory=dict)


def _outward(body: TowerBody, p: np.ndarray) -> np.ndarray:
    c = body.centre_at(float(p[2]))
    d = p[:2] - (c if c is not None else np.zeros(2))
    n = np.linalg.norm(d)
    return np.r_[d / n, 0.0] if n > 1e-6 else np.array([1.0, 0.0, 0.0])


def classify_box(size: np.ndarray) -> str | None:
    """The type of a box of ``size`` (length >= width >= depth expected): panel, rru, or None."""
    L, W, D = size
    if W < BOX_MIN_WIDTH_M or D < 0.04 or L > 3.2:
        return None
    if L >= PANEL_MIN_LENGTH_M and L / W >= PANEL_MIN_ASPECT and W <= 0.65 and D <= 0.4:
        return "panel"
    if RRU_MIN_LENGTH_M <= L < PANEL_MIN_LENGTH_M + 0.05 and L / W < PANEL_MIN_ASPECT and D >= 0.06 and W <= 0.6:
        return "rru"
    return None


def _sorted_box(b: Box) -> Box:
    o = np.argsort(-b.half)
    axes = b.axes[o]
    if np.linalg.det(axes) < 0:
        axes[1] = -axes[1]
    return Box(b.centre, axes, b.half[o])


def _dish_like(p: np.ndarray):
    """(axis, extents) when the points are round and flat as a whole and cover their disc (a dish), else None."""
    if len(p) < 100:
        return None
    c = p.mean(axis=0)
    vals, vecs = np.linalg.eigh(np.cov((p - c).T))
    axes = vecs[:, ::-1].T
    q = (p - c) @ axes.T
    ext = np.percentile(q, 99, axis=0) - np.percentile(q, 1, axis=0)
    a, b, d = ext
    if not (DISH_SIZE_M[0] <= a <= DISH_SIZE_M[1]) or a / max(b, 1e-6) > 1.3 or d > 0.75 * b:
        return None
    # round outline: the corners of the a x b square stay empty (a disc fills pi/4 of it) ...
    u, v = q[:, 0] / (a / 2), q[:, 1] / (b / 2)
    corner = (np.abs(u) > 0.75) & (np.abs(v) > 0.75)
    if corner.mean() > 0.03:
        return None
    if abs(axes[2][2]) > np.sin(np.radians(DISH_MAX_ELEVATION_DEG)):  # a dish looks at the horizon, a floor up
        return None
    # ... and the disc is covered (a dish's face or bowl, not a ring of rods or a junction)
    cell = max(0.03, a / 25)
    rr = np.hypot(u, v)
    inner = rr <= 0.85
    cells = np.unique(np.floor(q[inner, :2] / cell).astype(np.int64), axis=0)
    expect = np.pi * (0.85 * a / 2) * (0.85 * b / 2) / (cell * cell)
    if len(cells) < DISH_COVER * expect:
        return None
    # ... evenly, as a disc does: its points spread over every direction from its centre, a quarter of them
    # within half its radius (rods crossing at a junction fill a few directions, most points near the centre)
    ang = np.arctan2(v, u)
    secid = np.floor((ang + np.pi) / (2 * np.pi) * 12).astype(np.int64) % 12
    sec = np.bincount(secid, minlength=12)
    if sec.min() < 0.4 * sec.mean():
        return None
    # round, whichever way the axes fall: the outline's reach is the same in every direction (a square of
    # panels side by side reaches 1.4 x farther into its corners)
    reach = np.array([np.percentile(rr[secid == k], 98) for k in range(12)])
    if reach.max() > DISH_ROUND * reach.min():
        return None
    if not (0.12 <= np.mean(rr <= 0.5) <= 0.4):
        return None
    return axes[2], ext


def _disc_core(p: np.ndarray, noise: float):
    """(points mask, dish shape) of a round flat part about the cluster's thinnest axis: the points within
    1.15 x the radius at which they stop surrounding that axis (:func:`.measure._disc_radius`; a pipe beyond
    the rim left out) and within 0.6 x that radius of their median depth; None when that is no dish."""
    from .measure import _disc_radius, _radial

    from .measure import point_normals

    if len(p) < 100:
        return None
    c = np.median(p, axis=0)
    vals, vecs = np.linalg.eigh(np.cov((p - c).T))
    tries = [(c, vecs[:, 0])]
    # ... or about the face the most points turn to (a radome's cover, a dish's front), centred on its points:
    # with its mount's pipe and arm in the cluster its thinnest axis need not be the dish's
    nrm, plan = point_normals(p)
    w = np.maximum(plan, 0.0)
    T = (w[:, None, None] * nrm[:, :, None] * nrm[:, None, :]).sum(axis=0)
    n1 = np.linalg.eigh(T)[1][:, -1]
    on = np.abs(nrm @ n1) > 0.9
    if on.sum() >= 50:
        tries.append((np.median(p[on], axis=0), n1))
    for c, b in tries:
        if abs(b[2]) > np.sin(np.radians(DISH_MAX_ELEVATION_DEG)):
            continue
        z, r = _radial(p, c, b)
        R = _disc_radius(p, c, b, r, noise)
        if not (DISH_SIZE_M[0] / 2 <= R <= DISH_SIZE_M[1] / 2):
            continue
        core = (r <= 1.15 * R + 2 * noise) & (np.abs(z - np.median(z[r <= R])) <= max(0.6 * R, 0.1))
        if not (100 <= core.sum() < len(p)):
            continue
        dl = _dish_like(p[core])
        if dl is not None:
            return core, dl
    return None


def _disc_off_pipes(p: np.ndarray, noise: float):
    """:func:`_disc_core` of a small cluster's points off its vertical pipes (:func:`.segment.find_pipes`: points
    within a pipe's radius, 2.5 noise sigmas and 1 cm of its axis left out), the mask given on ``p``: a small dish
    (0.3-0.6 m) on its pipe mount, whose pipe reaches its rim's height and beyond, is no disc as a whole, and the
    face the most points turn to may be the pipe's; off the pipe the dish and its stubs fall apart."""
    from .segment import find_pipes

    if len(p) < 200 or np.max(p.max(axis=0) - p.min(axis=0)) > DISH_PIPE_CLUSTER_M:
        return None
    keep = np.ones(len(p), dtype=bool)
    pipes = find_pipes(p)
    for xy, r, zlo, zhi in pipes:
        keep &= ~((np.hypot(*(p[:, :2] - xy).T) <= r + 2.5 * noise + 0.01) & (p[:, 2] >= zlo - 0.05)
                  & (p[:, 2] <= zhi + 0.05))
    if not pipes or keep.sum() < 100:
        return None
    found = _disc_core(p[keep], noise)
    if found is None:
        return None
    core = np.zeros(len(p), dtype=bool)
    core[np.flatnonzero(keep)[found[0]]] = True
    return core, found[1]


#: clusters at most this large in every direction (m) are searched for a dish off their pipes: a small dish, its
#: pipe (1-1.4 m) and the stubs to the leg
DISH_PIPE_CLUSTER_M = 2.0


#: a dish's points cover this share of its disc's cells
DISH_COVER = 0.75
#: a dish's outline reaches out equally in every direction, within this ratio
DISH_ROUND = 1.2
#: a dish's boresight lies within this of the horizontal (microwave links run to other masts)
DISH_MAX_ELEVATION_DEG = 30.0


def _cluster_items(cp: np.ndarray, rho: float, noise: float, body: TowerBody,
                   face_cube: float = FACE_CUBE_M) -> list[tuple[str, np.ndarray, Box]]:
    """(kind guess, the points, first box) of every item in one cluster's points ``cp``."""
    out = []
    dl = _dish_like(cp)
    if dl is not None:
        out.append(("dish", cp, Box(cp.mean(axis=0), np.eye(3), dl[1] / 2)))
        return out
    # a dish with its pipe mount in one cluster: the disc about its axis (the pipe beyond the rim cut off) ...
    found = _disc_core(cp, noise)
    if found is None:
        found = _disc_off_pipes(cp, noise)
    if found is not None:
        core, dl = found
        out.append(("dish", cp[core], Box(cp[core].mean(axis=0), np.eye(3), dl[1] / 2)))
        cp = cp[~core]
        if len(cp) < 60:
            return out
    # ... or cut at the projections' valleys, the dish among the parts
    parts = split_projections(cp, rho)
    if len(parts) > 1:
        dish = np.zeros(len(cp), dtype=bool)
        for s in parts:
            dl = _dish_like(cp[s])
            if dl is not None:
                out.append(("dish", cp[s], Box(cp[s].mean(axis=0), np.eye(3), dl[1] / 2)))
                dish[s] = True
        if dish.any():
            cp = cp[~dish]
            if len(cp) < 60:
                return out
    cell = max(0.04, face_cube)
    vx = voxelize(cp, face_cube)
    taken = np.zeros(len(cp), dtype=bool)
    for b, _ in face_boxes(vx.centre, vx.count, face_cube, noise=noise):
        b = _sorted_box(b)
        m = inside(cp, b, 0.03) & ~taken
        if m.sum() < 50:
            continue
        taken |= inside(cp, b, 0.05)
        out.append(("box", cp[m], b))
    rest = cp[~taken]
    if len(rest) >= 60:
        for s in split_projections(rest, rho):
            p = rest[s]
            if len(p) < 60:
                continue
            dl = _dish_like(p)
            if dl is not None:
                out.append(("dish", p, Box(p.mean(axis=0), np.eye(3), dl[1] / 2)))
                continue
            # a radio unit in one piece with the pipe it stands on: cut where they meet, when its part measures so
            cut = cut_at_step(p)
            if cut is not None:
                unit, axes, pipe = cut
                ubox = fit_box(p[unit], np.ones(len(unit)), axes, 0.02)
                m = measure_box(p[unit], ubox, noise, _outward(body, ubox.centre))
                if _cut_kind(m.size) == "rru" and m.depth_faces and m.faces >= PIECE_RRU_FACES \
                        and not _in_line(m.centre, [r[2] for r in out if r[0] == "box"]):
                    out.append(("cut", p[unit], ubox))
                else:
                    cut = None
            for q in ([p] if cut is None else [p[c] for c in pipe if len(c) >= 60]):
                box, keep = robust_box(q)
                out.append(("piece", q[keep], _sorted_box(box)))
    return out


#: a body cut off its pipe whose centre lies within this (m) of a face box's section, along its length, is a part
#: of that box's item (a panel's end the faces did not box), not a radio unit: one behind its panel stands its pipe
#: and brackets behind the panel's back
CUT_IN_LINE_M = 0.05


def _in_line(c: np.ndarray, boxes: list) -> bool:
    """Whether point ``c`` lies on the line of one of ``boxes``: within its width and depth (plus
    :data:`CUT_IN_LINE_M`) across its length axis, anywhere along it."""
    for b in boxes:
        q = np.abs((np.asarray(c) - b.centre) @ b.axes.T)
        if q[1] <= b.half[1] + CUT_IN_LINE_M and q[2] <= b.half[2] + CUT_IN_LINE_M:
            return True
    return False


def _filled(raw: list, cell: float, noise: float = 0.015, body: TowerBody | None = None,
            sections: bool = True) -> list:
    """The raw items, pieces kept only when their box's surface is covered (:data:`MIN_PART_FILL`): the box
    measured from its faces (:func:`.measure.measure_box`), so that the pipe or the brackets behind a panel
    do not make it a deep, half-empty box -- nor the pipe behind a radio unit below its panel, with the bracket
    between them (a piece 0.25-0.29 m deep for a 0.12-0.16 m unit): a radio unit's box is
    kept so when its depth and one more axis were measured between two of its own faces
    (:data:`PIECE_RRU_FACES`).  A piece whose width points away from the tower more than its depth is measured
    turned so that its depth does first, and kept so as a panel only (:func:`_piece_frames`).  A piece refused so is
    cut where its section narrows (:func:`_section_parts`: a unit below its panel with the pipe and bracket up to the
    panel in its piece, 0.73 m long for 0.45 m) and its bodies judged alone, once (``sections``)."""
    out = []
    for item in raw:
        kind, p, box = item[:3]
        if kind == "piece":
            v = voxelize(p, cell)
            w = max(1.0, 0.3 * float(np.median(v.count)))
            fill = box_fill(v.centre, v.count, box, w, cell)
            if fill < MIN_PART_FILL and len(p) >= 50:
                outward = None if body is None else _outward(body, box.centre)
                for guess in _piece_frames(box, outward):
                    m = measure_box(p, guess, noise, outward)
                    mb = Box(m.centre, m.axes, m.size / 2)
                    k = classify_box(m.size)
                    if guess is not box and k != "panel":
                        continue  # turned, only a panel (a unit so could be a panel's end with its pipe behind)
                    if (k == "panel" or (k == "rru" and m.depth_faces and m.faces >= PIECE_RRU_FACES)) \
                            and box_fill(v.centre, v.count, mb, w, cell) >= MIN_PART_FILL:
                        fill, box = MIN_PART_FILL, mb
                        break
            if fill < MIN_PART_FILL:
                if len(item) > 3:  # a join that makes no box is undone: its members judged one by one
                    out += _filled(item[3], cell, noise, body)
                elif sections:  # a body and its pipe, clamp or bracket beyond its end: each body judged alone
                    out += _filled(_section_parts(p, item[2]), cell, noise, body, sections=False)
                continue
            kind = "box" if sections else "section"
        out.append((kind, p, box))
    return out


#: a run of slices cut off by :func:`.segment.section_runs` is judged as an item of its own when this long (m): a
#: radio unit's length and more; a refused piece's runs only up to a unit's length (:data:`SECTION_MAX_PIECE_M`): the
#: rest of a panel's piece cut so is no panel of its own (in noise, a 1.34 m "panel" off a 2.6 m panel's pipe)
SECTION_MIN_RUN_M = RRU_MIN_LENGTH_M + 0.05
SECTION_MAX_PIECE_M = PANEL_MIN_LENGTH_M + 0.05
#: ... and a radio unit so cut off is this wide (m: a platform's rail or grating cut off its posts measures 0.21 m),
#: its depth and one more axis measured between two faces (:data:`PIECE_RRU_FACES`, as a body cut off its pipe)
SECTION_MIN_WIDTH_M = 0.25


def _section_parts(p: np.ndarray, box: Box) -> list:
    """The pieces (raw items) of points ``p`` in ``box``'s frame cut where its section narrows to a pipe's, a clamp's
    or a bracket's (:func:`.segment.section_runs`), each run :data:`SECTION_MIN_RUN_M` to :data:`SECTION_MAX_PIECE_M`
    long (a radio unit's); none when it does not narrow so."""
    runs = section_runs(p, box.centre, box.axes)
    out = []
    for r in runs or []:
        q = p[r]
        if len(q) < 50 or not SECTION_MIN_RUN_M <= float(np.ptp((q - box.centre) @ box.axes[0])) <= SECTION_MAX_PIECE_M:
            continue
        b, keep = robust_box(q)
        out.append(("piece", q[keep], _sorted_box(b)))
    return out


def _piece_frames(box: Box, outward: np.ndarray | None) -> list[Box]:
    """The frames a half-empty piece's box is measured in from its faces (:func:`_filled`), in turn: when its width
    axis points away from the tower (``outward``) more than its depth axis does, first turned about its length so
    that its depth does (kept so only as a panel), then its own.  Panels and radio units radiate away from the
    tower: a platform's panel in one piece with its pipe and the radio unit behind (1.15 x 0.48 x 0.33 m for a
    1.0 x 0.26 x 0.1 m panel) is deeper, panel to unit, than the panel is wide, and its own frame takes that depth
    for its width."""
    a = box.axes
    if outward is None or abs(a[2] @ outward) >= abs(a[1] @ outward):
        return [box]
    turned = Box(box.centre, np.stack([a[0], a[2], np.cross(a[0], a[2])]), box.half[[0, 2, 1]])
    return [turned, box]


#: a half-empty piece measured as a radio unit from its faces (:func:`_filled`) has this many axes measured
#: between two faces, its depth one of them: the units with their pipe in the piece have 2-3, the fragments of
#: panels and platform parts in noisy clouds that also measure so have one.  (A unit with its pipe in front of
#: it -- behind its panel -- is not kept so: the pipe's front is taken for the unit's.)
PIECE_RRU_FACES = 2


#: pieces of one item cut by an occlusion (or a mount crossing it) are joined: lined up within this (deg) ...
JOIN_ANGLE_DEG = 12.0
#: ... on one line (m) ...
JOIN_OFFSET_M = 0.08
#: ... their ends at most this far apart (m), their sections alike and the whole at most a panel's length
JOIN_GAP_M = 0.5
#: ... their sections within this ratio (a radio unit below a panel on the same pipe is of another section)
JOIN_ALIKE = 0.85


def join_pieces(raw: list) -> list:
    """Box pieces of one item joined (see :data:`JOIN_ANGLE_DEG` and the following): for a pair, the shorter
    piece's points are taken in the longer one's frame -- on its axis, its ends at most :data:`JOIN_GAP_M` from
    the longer one's, as wide as it, lined up with it when itself elongated -- and neither end between them a
    cap (a radio unit below a panel ends there; a panel cut by an occlusion does not).  Joined pieces are
    judged again as one against the rest until nothing more joins: a panel cut in three by occlusions (a sparse
    cloud) has a middle piece squarish, its axis anywhere, that its end pieces need to join through."""
    fresh = None
    while True:
        out, joined = _join_once(raw, fresh)
        if not joined:
            return out
        raw, fresh = out, joined


def _join_once(raw: list, fresh: set | None = None) -> tuple[list, set]:
    """One pass of :func:`join_pieces` over the pairs of ``raw`` (only those with an item of ``fresh``, the pieces
    just joined, when given: the others were judged before, alike), and the indexes in its output of the joins."""
    boxes = [i for i, r in enumerate(raw) if r[0] in ("box", "piece")]
    parent = list(range(len(raw)))

    def root(i):
        while parent[i] != i:
            i = parent[i]
        return i

    cos = np.cos(np.radians(JOIN_ANGLE_DEG))
    for x in range(len(boxes)):
        for y in range(x + 1, len(boxes)):
            i, j = boxes[x], boxes[y]
            if fresh is not None and i not in fresh and j not in fresh:
                continue
            if raw[j][2].half[0] > raw[i][2].half[0]:
                i, j = j, i
            a, b = raw[i][2], raw[j][2]  # a the longer
            if np.linalg.norm(b.centre - a.centre) > a.half[0] + b.half[0] + JOIN_GAP_M + 0.5:
                continue
            q = (raw[j][1] - a.centre) @ a.axes.T
            lo, hi = np.percentile(q, 2, axis=0), np.percentile(q, 98, axis=0)
            mid = 0.5 * (lo + hi)
            side = max(abs(float(mid[1])), 0.4 * abs(float(mid[2])))  # across: on the line; in depth: looser
            gap = float(max(lo[0] - a.half[0], -a.half[0] - hi[0]))
            wa, wb = _spread_across(raw[i][1], a), 0.5 * (hi[1] - lo[1])
            alike = min(wa, wb) >= JOIN_ALIKE * max(wa, wb)
            lined = b.half[0] < 1.5 * b.half[1] or abs(a.axes[0] @ b.axes[0]) >= cos
            total = max(hi[0], a.half[0]) - min(lo[0], -a.half[0])
            if not (side <= JOIN_OFFSET_M and gap <= JOIN_GAP_M and alike and lined and total <= 3.0):
                continue
            if raw[i][0] == raw[j][0] == "box" and not _flush(a, b):
                continue
            d = b.centre - a.centre
            if _capped(raw[i][1], a, d) or _capped(raw[j][1], Box(a.centre + mid @ a.axes, a.axes,
                                                                  0.5 * (hi - lo)), -d):
                continue
            parent[root(j)] = root(i)
    groups: dict[int, list[int]] = {}
    for i in range(len(raw)):
        groups.setdefault(root(i), []).append(i)
    out, joined = [], set()
    for members in groups.values():
        if len(members) == 1:
            out.append(raw[members[0]])
            continue
        p = np.vstack([raw[i][1] for i in members])
        box, keep = robust_box(p)
        joined.add(len(out))
        out.append(("piece", p[keep], _sorted_box(box), [raw[i] for i in members]))
    return out, joined


def _spread_across(p: np.ndarray, box: Box) -> float:
    """Half the spread (2nd to 98th percentile) of points ``p`` across ``box``'s width axis: the section
    :func:`join_pieces` compares two pieces by, taken the same way for both (a box of opposite faces
    (:mod:`.faces`) is the faces' inner part, 0.2 m of a 0.3 m panel, while the points spread over all of it)."""
    t = (p - box.centre) @ box.axes[1]
    lo, hi = np.percentile(t, [2, 98])
    return 0.5 * float(hi - lo)


#: two boxes of opposite faces are pieces of one item only when their faces lie in the same planes within this (m)
JOIN_FLUSH_M = 0.02


def _flush(a: Box, b: Box) -> bool:
    """Whether boxes ``a`` and ``b`` (each of two opposite faces, :mod:`.faces`) have their front and their back in
    the same planes (:data:`JOIN_FLUSH_M`): the two halves of a panel an occlusion or a crossing mount cut have;
    a radio unit below a panel on the same pipe stands off it by its own bracket, or is of another depth."""
    n = a.axes[2]
    if abs(n @ b.axes[2]) < np.cos(np.radians(JOIN_ANGLE_DEG)):
        return False
    off = float((b.centre - a.centre) @ n)
    return max(abs(off + b.half[2] - a.half[2]), abs(off - b.half[2] + a.half[2])) <= JOIN_FLUSH_M


def _capped(p: np.ndarray, box: Box, towards: np.ndarray) -> bool:
    """Whether the end of ``box`` facing ``towards`` is a face (an end cap: the item ends there) rather than
    a cut (an occlusion: the surface just stops): most points of its last few centimetres turned along its axis."""
    from .measure import point_normals

    u = box.axes[0] if box.axes[0] @ towards > 0 else -box.axes[0]
    t = (p - box.centre) @ u
    end = t >= np.percentile(t, 99) - 0.04
    if end.sum() < 15:
        return False
    nrm, _ = point_normals(p)  # of the whole piece: its sides stay sides at the end
    return float(np.mean(np.abs(nrm[end] @ u) > 0.8)) >= 0.4


def _refine_points(xyz: np.ndarray, zorder, box: Box, margin: float) -> np.ndarray:
    """The points of the whole cloud (local) inside ``box`` grown by ``margin``."""
    r = float(np.linalg.norm(box.half)) + margin
    zs, order = zorder.about(box.centre, r) if isinstance(zorder, _LazyOrder) else zorder
    a, b = np.searchsorted(zs, [box.centre[2] - r, box.centre[2] + r])
    p = xyz[order[a:b]]
    p = p[np.all(np.abs(p[:, :2] - box.centre[:2]) <= r, axis=1)]
    return p[inside(p, box, margin)]


class _LazyOrder:
    """:func:`_zorder` of ``p``, taken the first time it is unpacked (``zs, order = lazy``): the whole cloud's
    height order costs about 1 s at 6.2 M points, and only an omni antenna's rod that passed every other test
    needs it -- and only about the rod: :meth:`about` gives, for a cube it is asked about, the height order
    of the points in a box :data:`CROP_M` larger (made once, kept while the rod's cubes stay inside it): the
    same points in the same order as the whole cloud's order gives for that cube."""

    def __init__(self, p: np.ndarray):
        self.p, self.value, self.crop = p, None, None

    def __iter__(self):
        if self.value is None:
            self.value = _zorder(self.p)
        return iter(self.value)

    def about(self, centre: np.ndarray, r: float):
        """(heights sorted, their points' indexes in ``p``) of the points in a box about the cube ``centre`` +- ``r``
        that holds it: what :func:`_refine_points` takes from the whole order, restricted to the box (the stable
        order of a subset in index order is the whole stable order's on it)."""
        if self.value is not None:
            return self.value
        lo, hi = np.asarray(centre, dtype=np.float64) - r, np.asarray(centre, dtype=np.float64) + r
        c = self.crop
        if c is None or np.any(lo - CROP_SAFE_M < c[0]) or np.any(hi + CROP_SAFE_M > c[1]):
            clo, chi = lo - CROP_M, hi + CROP_M
            x, y, z = self.p[:, 0], self.p[:, 1], self.p[:, 2]
            idx = np.flatnonzero((z >= clo[2]) & (z <= chi[2]) & (x >= clo[0]) & (x <= chi[0]) & (y >= clo[1])
                                 & (y <= chi[1]))
            zs, sub = _zorder(self.p[idx])
            self.crop = c = (clo, chi, zs, idx[sub])
        return c[2], c[3]


#: the box about a rod whose points :meth:`_LazyOrder.about` sorts reaches this far beyond the first cube asked
#: (a rod grows at most 2 m along its axis, :func:`_grow_rod`); a cube within CROP_SAFE_M of its side is not in it
CROP_M = 2.5
CROP_SAFE_M = 0.01


def _zorder(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(the heights sorted, the stable order that sorts them).  The order is numpy's quicksort's with the
    points of equal heights put back in their index order -- the stable sort's order exactly, in 0.7 s
    instead of 1.8 s for 6.2 M heights (the stable sort itself when more than 1 % of them tie: coordinates
    quantised by the file)."""
    z = p[:, 2]
    order = np.argsort(z, kind="quicksort")
    zs = z[order]
    tie = zs[1:] == zs[:-1]
    n_tie = int(np.count_nonzero(tie))
    if n_tie > len(z) // 100 or (len(zs) and np.isnan(zs[-1])):
        order = np.argsort(z, kind="stable")
        return z[order], order
    if n_tie:
        at = np.zeros(len(z), dtype=bool)  # the places in a run of equal heights
        at[1:] |= tie
        at[:-1] |= tie
        run = np.cumsum(np.r_[True, ~tie])  # each place's run of equal heights
        idx = np.flatnonzero(at)
        sub = order[idx]
        order[idx] = sub[np.lexsort((sub, run[idx]))]
    return zs, order


def detect(xyz: np.ndarray, lattice, widths=None, noise: float | None = None, max_points: int = 3_000_000) -> dict:
    """The appliances in cloud ``xyz`` (local, the lattice's frame) of the tower ``lattice``: see the module doc.

    Returns ``dict(items=[Found], body=TowerBody, noise=sigma, candidates=n, seconds=...)``."""
    import time

    t0 = time.perf_counter()
    seconds = {}
    body = TowerBody(lattice, widths)
    base_z = body.z0 if np.isfinite(body.z0) else float(lattice.nodes[:, 2].min())
    pts, _ = candidates(xyz, body, base_z, max_points=max_points)
    seconds["candidates"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    items: list[Found] = []
    if len(pts) < 100:
        return {"items": items, "body": body, "noise": noise or 0.015, "candidates": len(pts), "seconds": seconds}
    cube = cube_size(pts)
    fine, is_body, rod = body_cubes(pts, cube)
    groups = clusters(fine, is_body)
    seconds["cubes"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    sigma = float(noise) if noise else 0.015
    cube_cluster = np.full(len(fine), -1, dtype=np.int64)
    for k, g in enumerate(groups):
        cube_cluster[g] = k
    pc = cube_cluster[fine.of_point]
    order = np.argsort(pc, kind="stable")
    starts = np.searchsorted(pc[order], np.arange(len(groups) + 1))
    zorder = _zorder(pts)  # the candidates, to measure items on
    raw = []
    for k, g in enumerate(groups):
        cp = pts[order[starts[k]:starts[k + 1]]]
        rho = surface_density(fine, g)
        raw += _cluster_items(cp, rho, sigma, body, 0.75 * cube)
    raw = _filled(join_pieces(raw), max(0.04, 0.75 * cube), sigma, body)
    seconds["segment"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    for kind, p, box in raw:
        items += _measure_all(kind, p, box, pts, zorder, sigma, body, max(0.04, cube))
    items = one_per_appliance(_outside_others(items))
    seconds["measure"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    items += find_omnis(pts, fine, rod, is_body, body, xyz, _LazyOrder(xyz),  # sorted only if a rod needs it
                        sigma)
    seconds["omni"] = time.perf_counter() - t0
    return {"items": items, "body": body, "noise": sigma, "candidates": len(pts), "seconds": seconds,
            "base_z": base_z, "cube_m": cube}


def _measure(kind: str, p: np.ndarray, box: Box, xyz, zorder, sigma: float, body: TowerBody,
             cell: float = 0.04) -> Found | None:
    outward = _outward(body, box.centre)
    if kind == "dish":
        full = p
        if body.outside(box.centre[None])[0] < DISH_MIN_OUT_M:  # in the lattice's face: a joint, not a dish
            return None
        dl = _dish_like(full)
        axis = dl[0] if dl is not None else frame(p, np.ones(len(p)))[1][2]
        centre, b, D, depth, radome = measure_dish(full, axis, sigma, outward)
        if not (DISH_SIZE_M[0] <= D <= DISH_SIZE_M[1]):
            return None
        z = np.array([0.0, 0.0, 1.0])
        up = z - (z @ b) * b
        up = up / np.linalg.norm(up) if np.linalg.norm(up) > 1e-6 else np.array([1.0, 0.0, 0.0])
        axes = np.stack([up, np.cross(b, up), b])
        return Found("dish", centre, axes, np.array([D, D, depth]), len(full), 1.0, 3, radome=radome)
    cut = kind == "cut"  # a body cut off the pipe it stands on: its own points (the pipe's beside it left out)
    section = kind == "section"  # a body cut off a refused piece where its section narrows (_section_parts)
    typed = _cut_kind if cut else classify_box
    full = p if cut else _refine_points(xyz, zorder, box, 0.04)
    if len(full) < 50:
        full = p
    m = measure_box(full, box, sigma, outward)
    kind = typed(m.size)
    # its boresight more across than away from the tower: panels and radio units radiate away from it (noise or the
    # pipe behind made the width thinnest); a cut's frame is its pipe's
    if not cut and abs(m.axes[2] @ outward) < abs(m.axes[1] @ outward):
        a = m.axes
        turned = Box(m.centre, np.stack([a[0], a[2], np.cross(a[0], a[2])]), m.size[[0, 2, 1]] / 2)
        m2 = measure_box(full, turned, sigma, outward)
        k2 = classify_box(m2.size)
        if k2 is not None:
            m, kind = m2, k2
    v = voxelize(full, cell)
    fill = _cut_judged(m, kind, v, cell) if cut else _judged(m, kind, v, cell)
    if fill is None and not cut and m.size[0] < SQUARE_TO_OUTLINE * m.size[1]:
        # a box about as long as wide, refused: turned about its boresight onto its outline and measured again
        turned = squared_to_outline(full, Box(m.centre, m.axes, m.size / 2))
        if turned is not None:
            m2 = measure_box(full, turned, sigma, outward)
            k2 = classify_box(m2.size)
            fill2 = _judged(m2, k2, v, cell)
            if fill2 is not None:
                m, kind, fill = m2, k2, fill2
    if fill is None or (section and (m.size[1] < SECTION_MIN_WIDTH_M or not m.depth_faces
                                     or m.faces < PIECE_RRU_FACES)):
        return None
    if kind == "rru":
        dish = _dish_about(m, xyz, zorder, sigma, body, cell)
        if dish is not None:
            return dish
    if _one_layer(_refine_points(xyz, zorder, Box(m.centre, m.axes, m.size / 2), 0.02), m):
        return None
    return Found(kind, m.centre, m.axes, m.size, m.points, fill, m.faces, m.residual)


def _measure_all(kind: str, p: np.ndarray, box: Box, xyz, zorder, sigma: float, body: TowerBody,
                 cell: float = 0.04) -> list[Found]:
    """The items measured from one raw item (:func:`_measure`): a panel whose points, along its measured box, narrow
    to a pipe's, a clamp's or a bracket's section between two bodies (:func:`.segment.section_runs`) is a panel and
    the radio unit below (or above) it on one pipe measured as one (2.0-2.6 m for a 1.4-2.0 m panel): each body is
    measured and judged alone, kept so when one of them is a panel, the others below it and not of its section
    (:func:`_one_body`)."""
    f = _measure(kind, p, box, xyz, zorder, sigma, body, cell)
    if f is None or f.kind != "panel":
        return [] if f is None else [f]
    full = _refine_points(xyz, zorder, Box(f.centre, f.axes, f.size / 2), 0.02)
    runs = section_runs(full, np.asarray(f.centre), np.asarray(f.axes))
    if runs is None or len(runs) < 2:
        return [f]
    parts = []
    for r in runs:
        q = full[r]
        t = (q - f.centre) @ f.axes[0]
        if len(q) < 50 or float(np.ptp(t)) < SECTION_MIN_RUN_M:
            continue
        half = np.array([0.5 * float(np.ptp(t)), 0.5 * f.size[1], 0.5 * f.size[2]])
        g = _measure("box", q, Box(f.centre + 0.5 * float(t.min() + t.max()) * f.axes[0], f.axes, half), xyz,
                     zorder, sigma, body, cell)
        if g is not None:
            parts.append(g)
    panels = [g for g in parts if g.kind == "panel"]
    if not panels or _one_body(parts):
        return [f]
    # the other bodies hang below the panel (a unit with its jumpers up to it): a panel's top end parted from the
    # rest by an occlusion is no unit
    low = min(float(g.centre[2] - 0.5 * g.size[0] * abs(g.axes[0][2])) for g in panels)
    if any(g.kind != "panel" and float(g.centre[2]) > low for g in parts):
        return [f]
    return parts


def _one_body(parts: list[Found]) -> bool:
    """Whether measured ``parts`` along one box are of one body: every two as wide (:data:`JOIN_ALIKE`) with their
    fronts and backs in the same planes (:data:`JOIN_FLUSH_M`) -- a long panel whose middle an arm or a platform's
    rail hid, its pipe seen there -- where a radio unit on its own bracket stands off its panel, or is of another
    section."""
    for a, b in zip(parts[:-1], parts[1:]):
        if min(a.size[1], b.size[1]) < JOIN_ALIKE * max(a.size[1], b.size[1]) \
                or not _flush(Box(a.centre, a.axes, a.size / 2), Box(b.centre, b.axes, b.size / 2)):
            return False
    return True


#: the points of a panel's or a radio unit's box spread in depth over at least this many times its front face's
#: residual (the RMS distance of the front's points to its plane): one face blurred by the noise spreads as its own
#: scatter -- a ladder's rails and rungs, a strip of a member's flange, in 3 cm noise 1.12-1.38 times; panels whose
#: back the noise hid, measured 6-7 cm deep, 1.47 and more (the middle of the two)
LAYER_SPREAD = 1.45


def _one_layer(p: np.ndarray, m) -> bool:
    """Whether the points ``p`` of measured box ``m`` (those inside it, 2 cm grown) are one face blurred by the noise,
    not two faces apart: their spread in depth under :data:`LAYER_SPREAD` x the front face's residual."""
    if not np.isfinite(m.residual) or m.residual <= 0 or len(p) < 30:
        return False
    return float(np.std((p - m.centre) @ m.axes[2])) < LAYER_SPREAD * float(m.residual)


#: a body cut off its pipe (:func:`.segment.cut_at_step`) seen along the pipe over at least this share of its width
#: is typed as though as long as wide: a radio unit behind its panel shows its top part only (the lower part hidden
#: by the panel and the platform), and a unit is longer than wide
CUT_SEEN_SHARE = 0.6


def _cut_kind(size: np.ndarray) -> str | None:
    """The type of a body cut off its pipe, measured ``size`` (along the pipe, across, depth): a radio unit or
    None (see :data:`CUT_SEEN_SHARE`)."""
    L, W, D = size
    if CUT_SEEN_SHARE * W <= L < W:
        L = W
    return "rru" if classify_box(np.array([L, W, D])) == "rru" else None


#: a body cut off its pipe is a radio unit when its depth and one more axis were measured between two of its own faces
#: (:data:`PIECE_RRU_FACES`) and its box's surface is covered this much: behind its panel, the panel, the pipe and the
#: arm or the platform hide parts of every face of it (a unit on the pole's arm measured within 2 cm and 1 cm covered
#: 0.47 of its box)
CUT_MIN_FILL = 0.45


def _cut_judged(m, kind: str | None, v, cell: float) -> float | None:
    """The fill of measured box ``m`` of a body cut off its pipe (:func:`.segment.cut_at_step`), the cubes ``v`` of its
    points, or None when it is no radio unit (see :data:`CUT_MIN_FILL`)."""
    if kind != "rru" or not m.depth_faces or m.faces < PIECE_RRU_FACES:
        return None
    if abs(float(m.axes[2][2])) > np.sin(np.radians(RRU_MAX_ELEVATION_DEG)):
        return None
    fill = box_fill(v.centre, v.count, Box(m.centre, m.axes, m.size / 2), max(1.0, 0.3 * float(np.median(v.count))),
                    cell)
    return fill if fill >= CUT_MIN_FILL else None


#: a radio unit's measured box is looked at as a dish over this many times its length about its centre (across its
#: boresight; in depth 5 cm beyond its faces)
RRU_DISH_REACH = 0.75
#: ... the disc's axis within this of the box's boresight (deg)
RRU_DISH_AXIS_DEG = 20.0
#: ... when the box is at most this many times longer than wide: the faces' box of a disc is about as long as wide
#: (0.50-0.52 x 0.47-0.49 m of a 0.6 m radome dish; two radio units side by side in one box, 0.68 x 0.5 m, and the
#: panels' backs about them made a 0.76 m "dish")
RRU_DISH_SQUARE = 1.25


def _dish_about(m, xyz, zorder, sigma: float, body: TowerBody, cell: float) -> Found | None:
    """The dish of a box measured as a radio unit, when the points about it are one (None when not): a radome dish's
    cover and the back of its shroud are two opposite faces, and with its pipe and bracket in its cluster no disc as
    a whole, so the faces' box comes out a squarish 'unit' (a 0.6 m radome dish as 0.52 x 0.48 x 0.22 m, its
    centre 10-13 cm off the dish's).  The points within :data:`RRU_DISH_REACH` x its length of its centre across its
    boresight (5 cm beyond its faces in depth: the pipe 12 cm behind a dish's back stays out) are a round, flat,
    covered disc (:func:`_dish_like`, or :func:`_disc_core` of them) about an axis along the box's boresight, the box
    about as long as wide (:data:`RRU_DISH_SQUARE`); a radio unit seen along its boresight is a rectangle, its corners
    full."""
    s = float(m.size[0])
    if s > RRU_DISH_SQUARE * float(m.size[1]):
        return None
    probe = Box(np.asarray(m.centre), np.asarray(m.axes), np.array([RRU_DISH_REACH * s, RRU_DISH_REACH * s,
                                                                    0.5 * float(m.size[2]) + 0.05]))
    q = _refine_points(xyz, zorder, probe, 0.0)
    dl = _dish_like(q)
    if dl is None:
        found = _disc_core(q, sigma)  # the bracket or a stub within reach left out
        if found is None:
            return None
        q, dl = q[found[0]], found[1]
    axis, ext = dl
    if abs(float(axis @ m.axes[2])) < np.cos(np.radians(RRU_DISH_AXIS_DEG)):
        return None
    return _measure("dish", q, Box(q.mean(axis=0), np.eye(3), ext / 2), xyz, zorder, sigma, body, cell)


def _outside_others(items: list[Found]) -> list[Found]:
    """The measured items less each panel or radio unit whose centre lies inside a larger one's measured box: two
    appliances do not fill the same space, so it is a piece of that one measured on its own (a slice of a panel's
    end that a sparse cloud's occlusion cut off in depth); a radio unit behind or below its panel lies outside it.
    Less also each panel behind another one's back, inside its outline and facing the same way
    (:data:`BEHIND_M`): a panel radiates through its front, so that is its pipe and brackets measured apart."""
    boxed = [k for k, f in enumerate(items) if f.kind in ("panel", "rru")]
    drop = set()
    for k in boxed:
        f = items[k]
        for j in boxed:
            g = items[j]
            if j != k and np.prod(g.size) > np.prod(f.size) \
                    and inside(np.asarray(f.centre)[None], Box(g.centre, g.axes, g.size / 2), 0.0)[0]:
                drop.add(k)
                break
    panels = [k for k in boxed if items[k].kind == "panel" and k not in drop]
    cos = np.cos(np.radians(BEHIND_ANGLE_DEG))
    for k in panels:
        f = items[k]
        for j in panels:
            g = items[j]
            if j == k or j in drop or abs(float(f.axes[2] @ g.axes[2])) < cos:
                continue
            q = (np.asarray(f.centre) - g.centre) @ g.axes.T
            if abs(q[0]) <= g.size[0] / 2 and abs(q[1]) <= g.size[1] / 2 and -BEHIND_M <= q[2] < -g.size[2] / 2:
                drop.add(k)
                break
    return [f for k, f in enumerate(items) if k not in drop]


def one_per_appliance(items: list[Found]) -> list[Found]:
    """The items less each one found again: two items of the same type facing the same way (boresights within
    :data:`SAME_FACING_DEG`) whose centres lie closer than :data:`SAME_CENTRE_SHARE` x the narrower one's width are
    one appliance measured twice (a radome dish found as a disc and again as a box of its cover and shroud's back,
    the centres 0.13 m apart); the one on more points is kept.  Two real ones side by side do not overlap: their
    centres lie at least the narrower one's width apart.  Omnis (no boresight) are joined in :func:`find_omnis`."""
    cos = np.cos(np.radians(SAME_FACING_DEG))
    order = sorted(range(len(items)), key=lambda k: -items[k].points)
    kept: list[int] = []
    for k in order:
        f = items[k]
        if f.kind != "omni" and any(
                g.kind == f.kind and float(f.axes[2] @ g.axes[2]) >= cos
                and np.linalg.norm(np.asarray(f.centre) - g.centre) < SAME_CENTRE_SHARE * min(f.size[1], g.size[1])
                for g in (items[j] for j in kept)):
            continue
        kept.append(k)
    return [items[k] for k in sorted(kept)]


#: one appliance found twice (:func:`one_per_appliance`): centres closer than this share of the narrower one's width,
#: boresights within this angle (deg)
SAME_CENTRE_SHARE = 0.5
SAME_FACING_DEG = 30.0


#: a panel radiates through its front: a panel whose centre lies behind another's back (within this, m), inside its
#: outline seen along its boresight and facing the same way (within :data:`BEHIND_ANGLE_DEG`) is its pipe and brackets
#: (or its back) measured apart
BEHIND_M = 0.5
BEHIND_ANGLE_DEG = 30.0


#: a measured box refused whose length is under this many times its width is turned onto its outline
#: (:func:`.shapes.squared_to_outline`) and judged again
SQUARE_TO_OUTLINE = 1.6


def _judged(m, kind: str | None, v, cell: float) -> float | None:
    """The fill of measured box ``m`` of type ``kind`` (the cubes ``v`` of its points), or None when it is no
    panel or radio unit."""
    if kind is None:
        return None
    if kind == "panel" and abs(m.axes[0][2]) < np.cos(np.radians(PANEL_MAX_TILT_DEG)):
        return None  # a panel hangs upright (down-tilted a few degrees): a long flat box lying is an arm
    fill = box_fill(v.centre, v.count, Box(m.centre, m.axes, m.size / 2), max(1.0, 0.3 * float(np.median(v.count))),
                    cell)
    if fill < MIN_ITEM_FILL:
        return None  # a frame of pipes, stubs and brackets: its box's faces mostly empty
    if kind == "rru" and (fill < MIN_RRU_FILL or m.faces < RRU_MIN_FACES):
        return None  # a short box has no length to tell it by: a clamp, a junction or a stub of pipe
    if kind == "rru" and abs(float(m.axes[2][2])) > np.sin(np.radians(RRU_MAX_ELEVATION_DEG)):
        return None  # a radio unit's front and back stand upright: a box looking up or down is a slab (a platform's)
    return fill


#: a measured panel or radio unit covers at least this share of its box's surface
MIN_ITEM_FILL = 0.6
#: a radio unit (a closed box, too short to be told by its length) covers more of its box, and has at least
#: one axis measured between two faces (:func:`.measure.measure_box`): the clamps, arm junctions and pipe
#: stubs that make short boxes cover 0.6-0.75 of theirs with no two opposite faces seen
MIN_RRU_FILL = 0.7
RRU_MIN_FACES = 1
#: a radio unit's boresight (its depth axis) lies within this of the horizontal (deg): its front and back, the
#: cooling fins on them, stand upright on its pipe or bracket; the slabs of a platform's floor and grating that make
#: flat boxes in noisy clouds look up (86-87 degrees)
RRU_MAX_ELEVATION_DEG = 30.0


def find_omnis(pts, fine, rod, is_body, body: TowerBody, xyz, zorder, sigma: float) -> list[Found]:
    """Omni antennas among the rods (see the module doc)."""
    rc = np.flatnonzero(rod & (fine.count >= 2))
    if len(rc) < 10:
        return []
    lab = components_26(fine.ijk[rc])
    segs = []
    for k in np.flatnonzero(np.bincount(lab) >= 6):
        ids = rc[lab == k]
        c = fine.centre[ids]
        w = fine.count[ids]
        m = (w[:, None] * c).sum(axis=0) / w.sum()
        vals, vecs = np.linalg.eigh(np.cov((c - m).T, aweights=w))
        a = vecs[:, 2] if vecs[2, 2] >= 0 else -vecs[:, 2]
        if np.degrees(np.arccos(min(1.0, abs(a[2])))) > OMNI_MAX_LEAN_DEG:
            continue
        t = (c - m) @ a
        segs.append([m, a, float(t.min()), float(t.max()), ids])
    # pieces of one rod (cut by a clamp or an arm) joined: on one line, gaps up to OMNI_JOIN_GAP_M
    segs.sort(key=lambda s: s[0][2] + s[2])
    merged = []
    for s in segs:
        for g in merged:
            d = s[0] - g[0]
            off = np.linalg.norm(d - (d @ g[1]) * g[1])
            lo, hi = d @ g[1] + s[2], d @ g[1] + s[3]
            if off <= 0.05 and lo - g[3] <= OMNI_JOIN_GAP_M and hi - g[2] >= -OMNI_JOIN_GAP_M:
                g[2], g[3] = min(g[2], lo), max(g[3], hi)
                g[4] = np.r_[g[4], s[4]]
                break
        else:
            merged.append(list(s))
    body_c = fine.centre[is_body]
    from scipy.spatial import cKDTree

    body_tree = cKDTree(body_c) if len(body_c) else None
    out = []
    for m, a, lo, hi, ids in merged:
        if hi - lo < OMNI_MIN_LENGTH_M:
            continue
        mid = m + 0.5 * (lo + hi) * a
        if body.outside(mid[None])[0] < 0.15:
            continue
        # the rod's points: candidate points near its line
        rel = pts - m
        t = rel @ a
        r = np.linalg.norm(rel - np.outer(t, a), axis=1)
        on = (r <= OMNI_MAX_DIAMETER_M / 2 + 2 * sigma) & (t >= lo - 0.1) & (t <= hi + 0.1)
        if on.sum() < 40:
            continue
        centre, axis, length, dia = measure_cylinder(pts[on], sigma)
        if dia > OMNI_MAX_DIAMETER_M or length < OMNI_MIN_LENGTH_M:
            continue
        if not _round_section(pts[on], centre, axis):
            continue
        if body_tree is not None:  # carrying nothing: no body cube beside the rod (its own cubes apart)
            probe = np.linspace(centre - 0.5 * length * axis, centre + 0.5 * length * axis, max(int(length / 0.1), 2))
            near = body_tree.query_ball_point(probe, dia / 2 + OMNI_CLEAR_M)
            ids_near = np.unique(np.concatenate([np.asarray(x, dtype=np.int64) for x in near]))
            if len(ids_near):
                q = body_c[ids_near] - centre
                tq = q @ axis
                rq = np.linalg.norm(q - np.outer(tq, axis), axis=1)
                if np.sum((rq > dia / 2 + 0.07) & (np.abs(tq) <= 0.5 * length)) >= OMNI_CARRY_CUBES:
                    continue
        frame_ax = np.stack([axis, *_perp(axis)])
        centre, length = _grow_rod(xyz, zorder, centre, frame_ax, length, dia, sigma)
        own = _refine_points(xyz, zorder, Box(centre, frame_ax, np.array([0.5 * length, dia / 2 + 0.04,
                                                                           dia / 2 + 0.04])), 0.0)
        per_m = len(own) / max(length, 0.1)
        bottom = centre - 0.5 * length * axis
        if np.isfinite(body.top()) and abs(bottom[2] - body.top()) <= 0.4 \
                and body.outside(np.r_[bottom[:2], body.top() - 0.1][None])[0] <= 0.1:
            continue  # standing on the tower's top inside its outline: the antenna pole, a mount
        free = True
        for end in (-1, 1):
            tip = centre + end * 0.5 * length * axis
            if _attached(xyz, zorder, tip, axis, dia, sigma, per_m):
                free = False
        if not free:
            continue
        up = axis
        w_ax, d_ax = _perp(axis)
        out.append(Found("omni", centre, np.stack([up, w_ax, d_ax]), np.array([length, dia, dia]), int(on.sum()),
                         1.0, 0))
    return out


def _round_section(p: np.ndarray, centre: np.ndarray, axis: np.ndarray) -> bool:
    """Whether the points' section across ``axis`` is round (its two principal spreads within 1.5 x): a radome,
    not a narrow panel or a pipe with its panel's edge."""
    q = p - centre
    q = q - np.outer(q @ axis, axis)
    vals = np.linalg.eigvalsh(np.cov(q.T))[1:]
    return bool(vals[1] <= OMNI_ROUND ** 2 * max(vals[0], 1e-12))


#: an omni's section: its principal spreads within this ratio
OMNI_ROUND = 1.5
#: a rod's end is attached when this many points (per metre of the rod's own) lie within ATTACH_M of its tip
#: off its own line
ATTACH_M = 0.15
ATTACH_SHARE = 0.15


def _attached(xyz, zorder, tip, axis, dia, sigma, per_m) -> bool:
    """Whether something holds the rod at ``tip``: points within :data:`ATTACH_M` of it that are not on the rod's
    own line (a rail or a beam at a handrail post's end; the tower under the antenna pole)."""
    frame_ax = np.stack([axis, *_perp(axis)])
    near = _refine_points(xyz, zorder, Box(tip, frame_ax, np.full(3, ATTACH_M)), 0.0)
    if not len(near):
        return False
    q = near - tip
    d = np.linalg.norm(q, axis=1)
    off = np.linalg.norm(q - np.outer(q @ axis, axis), axis=1)
    other = (d <= ATTACH_M) & (off > dia / 2 + 2.5 * sigma + 0.01)
    return bool(other.sum() > ATTACH_SHARE * per_m * ATTACH_M)


def _grow_rod(xyz, zorder, centre, frame_ax, length, dia, sigma, step: float = 0.05, max_gap: int = 8):
    """(centre, length) of a rod grown along its axis through the cloud while its section goes on (points within
    its radius plus two noise sigmas of the axis, a stretch of ``step`` at a time, gaps of ``max_gap`` steps
    bridged: an occlusion gap): the part of an omni below the clamp of its arm, cut off by the junction, joins
    it.  Each end is then moved back by half a step (a step is taken when it holds part of the rod)."""
    axis = frame_ax[0]
    half = np.array([0.0, dia / 2 + 2 * sigma, dia / 2 + 2 * sigma])
    lo, hi = -0.5 * length, 0.5 * length
    probe = _refine_points(xyz, zorder, Box(centre, frame_ax, np.array([0.5 * length, half[1], half[2]])), 0.0)
    per_step = len(probe) / max(length / step, 1.0)
    for sign in (-1, 1):
        end, gap = (hi if sign > 0 else lo), 0
        for _ in range(40):  # at most 2 m
            mid = centre + axis * (end + sign * step * (gap + 0.5))
            n = len(_refine_points(xyz, zorder, Box(mid, frame_ax, np.array([0.5 * step, half[1], half[2]])), 0.0))
            if n >= 0.3 * per_step:
                end += sign * step * (gap + 1)
                gap = 0
            else:
                gap += 1
                if gap > max_gap:
                    break
        if sign > 0:
            hi = end if end == 0.5 * length else end - 0.5 * step
        else:
            lo = end if end == -0.5 * length else end + 0.5 * step
    return centre + axis * 0.5 * (lo + hi), hi - lo


def _perp(a: np.ndarray):
    u = np.cross(a, [0.0, 0.0, 1.0]) if abs(a[2]) < 0.99 else np.cross(a, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    return u, np.cross(a, u)
