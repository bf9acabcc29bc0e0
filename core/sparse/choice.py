"""The lattice of a sparse cloud: the candidate the points back best.

A cloud whose points do not sample the members across their width (UAV and
airborne laser scans, :mod:`towerskel.core.autoparams`' sparse regime) can
be turned into a lattice three ways, each best on some scans:

* ``traced`` -- the members traced as lines of points (:mod:`towerskel.core.clean.trace`):
  member-true wherever members are sampled along their length (UAV LiDAR,
  0.1-0.3 m between points); on an airborne scan that sees a member in a few
  points it finds pieces;
* ``structure`` -- a four-legged pylon's structure fitted to the points
  (:mod:`.fit`): legs, faces, arms and the braces the points support;
  it holds where a scan sees a member in a few points only, but draws
  what a panel's corners allow (horizontals at the levels it found,
  diagonals corner to corner), not what a UAV scan shows;
* ``voxel`` -- the clean lattice of the voxels' skeleton (the job made it already).

Each candidate is measured on the same points (those fitted: a classified
cloud's pylon class, the ground left out) with the evidence of
:mod:`towerskel.core.evidence`: ``support`` -- the share of its length that
has a point within the tolerance (what it draws that the points show), and
``coverage`` -- the share of the points within the tolerance of one of its
members (what the points show that it draws).  Their harmonic mean is the
candidate's ``score``.

A pylon's lattice has its four legs: when the structure fit holds, only the
candidates whose four longest leg walks each span :data:`FOUR_LEGS` of the
fitted body's height at least are compared (all, when none does).
The choice is the candidate with the highest score -- but on a scan the traced
members explain less than :data:`TRACED_COVERAGE` of (an airborne scan: members
seen in a few points each), a candidate with the pylon's frame (``framed``,
``structure``) unless the traced members beat it by :data:`FRAME_MARGIN`: their
lattice is then in pieces; and ``framed`` only when it beats the structure fit by
as much and covers more of the points (it adds to the fit what the points show:
a framed lattice that draws less than the fit of what they show has only
dropped the fit's braces, not found the scan's).  The report lists every candidate with its figures,
and for a pylon ``legs``: how far its four legs run (the shortest of its four
longest leg walks, :func:`towerskel.core.sparse.targets.leg_walks`, as a share of
its legs' height span, at least :data:`HALF_BODY` of the fitted body's).
"""

from __future__ import annotations

import time

import numpy as np

from ..lattice import Lattice

#: candidates, in the order a tie goes to
CANDIDATES = ("traced", "framed", "structure", "voxel")
#: a candidate must beat an earlier one (in CANDIDATES order) by this much of the score to be chosen
TIE = 0.005
#: the members traced in the points explain at least this share of them: the scan samples members along their
#: length, and the traced lattice is the one to beat (no frame is added to it: the ``framed`` candidate is not made)
TRACED_COVERAGE = 0.8
#: on a scan they explain less of, a lattice with the pylon's frame (``framed``, ``structure``) is chosen unless
#: the traced members beat the best of them by this much of the score: a sparse scan's traced members are pieces;
#: and the framed lattice must beat the structure fit by as much (at 10-20 pulses per square metre its traced
#: members are pieces too, at 40 they add what the fit's model misses)
FRAME_MARGIN = 0.05
#: a pylon's lattice has four legs: four leg walks each spanning this share of the fitted body's height at least
#: (a lattice without them is chosen only when no candidate has them)
FOUR_LEGS = 0.25
#: the legs' figure is measured against the height span of a candidate's leg members, at least this share of the
#: fitted body's (a head above the legs -- a cat-head's columns, a wine-glass's or a delta's -- has none of them)
HALF_BODY = 0.5


def _score(support: float, coverage: float) -> float:
    return 0.0 if support + coverage <= 0 else 2.0 * support * coverage / (support + coverage)


def candidate_figures(lattice: Lattice | None, pts: np.ndarray, tol: float, body_height: float | None = None) -> dict:
    """Support (the share of the length with a point within ``tol``), coverage (the share of ``pts`` within
    ``tol`` of a member), their harmonic mean, the members and their length; with ``body_height`` (a pylon's),
    ``legs``: the shortest of its four longest leg walks as a share of it (0 with fewer than four legs)."""
    from ..evidence import cloud_coverage, member_evidence
    from .targets import leg_walks

    if lattice is None or lattice.n_edges == 0:
        return {"members": 0, "length_m": 0.0, "support": 0.0, "coverage": 0.0, "score": 0.0, "legs": 0.0}
    ev = member_evidence(lattice, pts, tol)
    cov = cloud_coverage(lattice, pts, tol)
    L = ev.length
    support = float((ev.support * L).sum() / max(L.sum(), 1e-12))
    coverage = float(cov["coverage"] or 0.0)
    out = {"members": int(lattice.n_edges), "length_m": round(float(L.sum()), 2),
           "support": round(support, 4), "coverage": round(coverage, 4),
           "body_coverage": cov["body_coverage"], "score": round(_score(support, coverage), 4)}
    if body_height:
        walks = sorted(leg_walks(lattice), reverse=True)[:4]
        legs = np.array([c == "leg" for c in lattice.edge_class])
        z = lattice.nodes[lattice.edges[legs]][..., 2] if legs.any() else np.zeros((0, 2))
        span = max(float(np.ptp(z)) if len(z) else 0.0, HALF_BODY * body_height)
        out["legs"] = round(min(walks) / span, 3) if len(walks) == 4 else 0.0
        out["four_legs"] = _four_legs(walks, body_height)
    return out


def _four_legs(walks, body_height: float) -> bool:
    return len(walks) >= 4 and sorted(walks, reverse=True)[3] >= FOUR_LEGS * body_height


def has_four_legs(lattice: Lattice | None, body_height: float) -> bool:
    """Whether ``lattice`` has a pylon's four legs: four leg walks each spanning :data:`FOUR_LEGS` of
    ``body_height`` at least."""
    from .targets import leg_walks

    return lattice is not None and lattice.n_edges > 0 and _four_legs(leg_walks(lattice), body_height)


def framed_needed(explained: float, traced: Lattice | None, body_height: float) -> bool:
    """Whether the ``framed`` candidate is made (it costs seconds on a real tower): on a scan whose traced members
    explain less than :data:`TRACED_COVERAGE` of the points (``explained``), or whose traced lattice lacks a
    pylon's four legs (:func:`has_four_legs` of ``body_height``) -- ``traced`` as the choice judges it, its
    joints fitted and its braces found (:func:`towerskel.core.sparse.member_true`): those steps move and split
    its leg members, and a lattice that had four legs as traced may have lost them (the framed lattice is then
    the only one with four)."""
    return explained < TRACED_COVERAGE or not has_four_legs(traced, body_height)


def choose(candidates: dict, pts: np.ndarray, tol: float, body_height: float | None = None) -> tuple[str, dict]:
    """(the name of the candidate the points back best, the figures of each) -- see the module doc;
    ``body_height``: the pylon's (for the legs' figure), None: not a pylon."""
    figures = {name: candidate_figures(lat, pts, tol, body_height) for name, lat in candidates.items()}
    names = [n for n in CANDIDATES if n in figures and candidates.get(n) is not None]
    if body_height and any(figures[n].get("four_legs") for n in names):
        names = [n for n in names if figures[n].get("four_legs")]  # a pylon's lattice has its four legs
    best = None
    for name in names:
        if best is None or figures[name]["score"] > figures[best]["score"] + TIE:
            best = name
    if best == "framed" and "structure" in names and \
            (figures["framed"]["score"] < figures["structure"]["score"] + FRAME_MARGIN or
             figures["framed"]["coverage"] <= figures["structure"]["coverage"]):
        best = "structure"  # the traced members add to the fit only what the points show plainly
    framed = [n for n in ("framed", "structure") if n in names]
    if best == "traced" and framed and figures["traced"]["coverage"] < TRACED_COVERAGE:
        alt = max(framed, key=lambda n: figures[n]["score"])
        if figures["traced"]["score"] < figures[alt]["score"] + FRAME_MARGIN:
            best = alt
    return best, figures
