"""Wires drawn as members: conductors along the line and insulator strings hanging from the arms, taken out.

A scan's pylon class holds some wire points (deliveries label a few metres of
conductor beside the pylon, and the insulator strings, as pylon), and a
lattice made from the points draws them as members.  They are no members of
the lattice; in the pylon's frame (:mod:`.frame`: arms along u, the line
along t), with the body's section from the structure fit's legs (else the lattice's own):

* a **conductor** (or earth wire) member runs within :data:`WIRE_ANGLE` of the line
  direction, within :data:`FLAT_ANGLE` of level, with an end beyond the body's depth
  along the line by :data:`BEYOND_M`;
* an **insulator** member (a string, or one leg of a V string) is steep (over
  :data:`STEEP_ANGLE`), no longer than :data:`STRING_M`, outside the body's width along
  the arms by :data:`OUTSIDE_M`, no leg, and its lower end is free: no other member
  meets it there but wires (a string hangs from its arm; a brace of a wine glass's or a V
  body's upper legs, outside the lower body's width, that the trace lost at its upper end
  stays -- in a part of the lattice holding no leg, apart from the body, either end free
  will do; a V's other string meeting it at its foot does not hold it there when a wire
  meets it there too; found by turns, so a V's two strings free each other, and the
  level stub of conductor at a string's foot -- along the line, outside the body's width --
  frees the string above it; an arm's tip, joined to its chords at both ends, stays).

When the structure fit did not hold (no ``body``: the cloud is no pylon -- a crane, a mast),
nothing is a wire unless the lattice has a **conductor**: a run of conductor members
leaving the structure (its outer end meets nothing but wires: a conductor leaves the
scan, a truss's chord -- a crane's jib -- ends in its braces), :data:`CONDUCTOR_M` long
at least, rising outward by no more than :data:`RISE` of its length or :data:`RISE_M` (a
conductor sags away from its clamp), no lower than :data:`LOW_SHARE` of the lattice's
legs' height above their foot (conductors hang from the arms).  Members ending in the air
alone make no insulator strings.  A pylon's class holds no more of its conductors than
the stubs at its insulators' feet (a metre or two: the AHN pylon's V strings), so a
fitted pylon needs none.

Each insulator's upper end is an attachment point; the report lists them
(global coordinates) with the members and length taken out.
"""

from __future__ import annotations

import math

import numpy as np

from ..lattice import Lattice

WIRE_ANGLE, FLAT_ANGLE, STEEP_ANGLE = 25.0, 12.0, 40.0
BEYOND_M, OUTSIDE_M, STRING_M = 1.0, 0.5, 7.0
#: a conductor's run of members beyond the body is this long at least (m)
CONDUCTOR_M = 3.0
#: a conductor rises outward by at most this share of its run's length, or this much (m; the points' scatter)
RISE, RISE_M = 0.05, 0.3
#: a conductor runs no lower than this share of the body's height above the body's foot
LOW_SHARE = 0.25


def _section(utz: np.ndarray, edges: np.ndarray, legs: np.ndarray, z: np.ndarray):
    """(centre (len(z), 2), half-extent (len(z), 2)) of the legs' section at heights z, held beyond their ends."""
    a, b = utz[edges[legs, 0]], utz[edges[legs, 1]]
    lo = np.minimum(a[:, 2], b[:, 2])
    hi = np.maximum(a[:, 2], b[:, 2])
    zz = np.clip(z, lo.min(), hi.max())
    cen = np.zeros((len(z), 2))
    half = np.zeros((len(z), 2))
    for i, h in enumerate(zz):
        on = (lo <= h + 1e-9) & (hi >= h - 1e-9) & (hi - lo > 1e-9)
        if not on.any():
            on = np.abs(0.5 * (lo + hi) - h) == np.abs(0.5 * (lo + hi) - h).min()
        f = np.clip((h - a[on, 2]) / np.maximum(b[on, 2] - a[on, 2], 1e-9), 0, 1)
        p = a[on, :2] + f[:, None] * (b[on, :2] - a[on, :2])
        lo_p, hi_p = p.min(axis=0), p.max(axis=0)
        cen[i], half[i] = 0.5 * (lo_p + hi_p), 0.5 * (hi_p - lo_p)
    return cen, half


def wire_mask(lat: Lattice, angle: float, body: Lattice | None = None) -> np.ndarray:
    """True for the edges of ``lat`` that are wires (module doc); ``angle``: the plan angle of the arms' axis u
    (radians from x, :class:`.frame.Frame`); ``body``: the lattice whose ``leg`` members give the body's section
    (the structure fit's, in ``lat``'s frame; None: ``lat``'s own legs)."""
    n = lat.n_edges
    out = np.zeros(n, dtype=bool)
    cls = np.asarray(lat.edge_class, dtype=object)
    ref = lat if body is None else body
    ref_legs = np.flatnonzero(np.asarray(ref.edge_class, dtype=object) == "leg")
    if n == 0 or len(ref_legs) < 2:
        return out
    c, s = math.cos(angle), math.sin(angle)

    def frame(P):
        return np.c_[P[:, 0] * c + P[:, 1] * s, -P[:, 0] * s + P[:, 1] * c, P[:, 2]]

    utz = frame(lat.nodes)
    ref_utz = frame(ref.nodes + (ref.offset - lat.offset))
    A, B = utz[lat.edges[:, 0]], utz[lat.edges[:, 1]]
    d = B - A
    L = np.linalg.norm(d, axis=1)
    u = d / np.maximum(L, 1e-12)[:, None]
    flat = np.abs(u[:, 2]) < math.sin(math.radians(FLAT_ANGLE))
    plan = np.hypot(u[:, 0], u[:, 1])
    along_t = np.abs(u[:, 1]) > math.cos(math.radians(WIRE_ANGLE)) * np.maximum(plan, 1e-12)
    cen_a, half_a = _section(ref_utz, ref.edges, ref_legs, A[:, 2])
    cen_b, half_b = _section(ref_utz, ref.edges, ref_legs, B[:, 2])
    beyond_t = np.maximum(np.abs(A[:, 1] - cen_a[:, 1]) - half_a[:, 1],
                          np.abs(B[:, 1] - cen_b[:, 1]) - half_b[:, 1]) > BEYOND_M
    out_u = np.minimum(np.abs(A[:, 0] - cen_a[:, 0]) - half_a[:, 0],
                       np.abs(B[:, 0] - cen_b[:, 0]) - half_b[:, 0]) > OUTSIDE_M
    not_leg = cls != "leg"
    lo_z, hi_z = float(ref_utz[ref.edges[ref_legs]][..., 2].min()), float(ref_utz[ref.edges[ref_legs]][..., 2].max())
    high = np.minimum(A[:, 2], B[:, 2]) >= lo_z + LOW_SHARE * (hi_z - lo_z)
    out[:] = flat & along_t & beyond_t & not_leg
    if body is None:  # no pylon: wires only along a conductor that leaves the structure
        out[:] = _conductors(lat.edges, A, B, L, out & high, 0.5 * (cen_a[:, 1] + cen_b[:, 1]), CONDUCTOR_M)
        if not out.any():
            return out
    steep = np.abs(u[:, 2]) > math.sin(math.radians(STEEP_ANGLE))
    # beyond the body's width along the arms: insulator strings (steep) and the stubs of conductor at their feet
    # (level, along the line) -- wires when one of their ends is free: nothing but wires meets it there
    cand = out_u & not_leg & (L <= STRING_M) & ~out & (steep | (flat & along_t))
    inc: dict[int, list[int]] = {}
    for k, (a, b) in enumerate(lat.edges.tolist()):
        inc.setdefault(a, []).append(k)
        inc.setdefault(b, []).append(k)
    # a string hangs from its arm: a steep one is free at its lower end (a brace of a wine glass's or a
    # V body's upper legs, outside the lower body's width, may end free upwards where the trace lost it)
    lower = np.where(A[:, 2] <= B[:, 2], lat.edges[:, 0], lat.edges[:, 1])
    from ..components import component_labels  # a part holding no leg hangs apart from the body: either end

    part = component_labels(lat.n_nodes, lat.edges)[lat.edges[:, 0]]
    on_body = np.isin(part, part[cls == "leg"])
    changed = True
    while changed:  # freed by turns: a stub frees the string above it, a V's two strings each other
        changed = False
        for k in np.flatnonzero(cand & ~out):
            for end in (lower[k],) if steep[k] and on_body[k] else lat.edges[k]:
                others = [j for j in inc[int(end)] if j != k]
                # a V's other string meets this one at its foot: freed together, by the stub there
                rest = [j for j in others if not (steep[k] and cand[j] and steep[j] and lower[j] == end)]
                if all(out[j] for j in rest) and (not others or any(out[j] for j in rest)):
                    out[k] = True
                    changed = True
                    break
    return out


def _conductors(edges: np.ndarray, A: np.ndarray, B: np.ndarray, L: np.ndarray, cand: np.ndarray,
                t_mid: np.ndarray, min_length: float) -> np.ndarray:
    """Of the candidate conductor members ``cand`` (frame ends ``A``, ``B``; ``t_mid``: the body's centre along
    the line at them), those of conductors: each connected run of candidates whose outer end (the node
    farthest from the body along the line) meets nothing but candidates, ``min_length`` long at least, rising
    outward by at most :data:`RISE` of its length or :data:`RISE_M` (module doc)."""
    from ..components import component_labels

    out = np.zeros(len(edges), dtype=bool)
    idx = np.flatnonzero(cand)
    if not len(idx):
        return out
    n_nodes = int(edges.max()) + 1
    deg_all = np.bincount(edges.ravel(), minlength=n_nodes)
    deg_cand = np.bincount(edges[idx].ravel(), minlength=n_nodes)
    lab = component_labels(n_nodes, edges[idx])[edges[idx, 0]]
    for g in np.unique(lab):
        run = idx[lab == g]
        if L[run].sum() < min_length:
            continue
        ends = np.r_[edges[run, 0], edges[run, 1]]
        P = np.r_[A[run], B[run]]
        dt = np.abs(P[:, 1] - np.r_[t_mid[run], t_mid[run]])
        outer, inner = int(np.argmax(dt)), int(np.argmin(dt))
        if deg_all[ends[outer]] != deg_cand[ends[outer]]:
            continue  # its outer end meets members that are no conductors: a truss's chord, not a wire
        if P[outer, 2] - P[inner, 2] > max(RISE * float(L[run].sum()), RISE_M):
            continue  # rises away from the structure: no sagging wire
        out[run] = True
    return out


def drop_wire_members(lat: Lattice, angle: float, body: Lattice | None = None) -> tuple[Lattice, dict]:
    """``lat`` without its wire members (:func:`wire_mask`; ``body``: whose legs give the body's section) and
    what was taken out."""
    mask = wire_mask(lat, angle, body)
    if not mask.any():
        return lat, {"members": 0, "length_m": 0.0, "attachments": []}
    L = lat.edge_lengths()
    steep = np.abs((lat.nodes[lat.edges[:, 1]] - lat.nodes[lat.edges[:, 0]])[:, 2]) > \
        math.sin(math.radians(STEEP_ANGLE)) * np.maximum(L, 1e-12)
    tops = []
    for k in np.flatnonzero(mask & steep):
        a, b = lat.edges[k]
        top = a if lat.nodes[a, 2] >= lat.nodes[b, 2] else b
        tops.append((lat.nodes[top] + lat.offset).round(3).tolist())
    kept = lat.select_edges(~mask)
    return kept, {"members": int(mask.sum()), "length_m": round(float(L[mask].sum()), 2),
                  "attachments": [list(t) for t in {tuple(t) for t in tops}]}
