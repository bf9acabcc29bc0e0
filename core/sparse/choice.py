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
members (what the points show that it draws).  The choice is the candidate
with the highest harmonic mean of the two (``score``); the report lists
every candidate with its figures and why it lost or won.
"""

from __future__ import annotations

import time

import numpy as np

from ..lattice import Lattice

#: candidates, in the order a tie goes to
CANDIDATES = ("framed", "traced", "structure", "voxel")
#: a candidate must beat an earlier one (in CANDIDATES order) by this much of the score to be chosen
TIE = 0.005


def _score(support: float, coverage: float) -> float:
    return 0.0 if support + coverage <= 0 else 2.0 * support * coverage / (support + coverage)


def candidate_figures(lattice: Lattice | None, pts: np.ndarray, tol: float) -> dict:
    """Support (the share of the length with a point within ``tol``), coverage (the share of ``pts`` within
    ``tol`` of a member), their harmonic mean, the members and their length."""
    from ..evidence import cloud_coverage, member_evidence

    if lattice is None or lattice.n_edges == 0:
        return {"members": 0, "length_m": 0.0, "support": 0.0, "coverage": 0.0, "score": 0.0}
    ev = member_evidence(lattice, pts, tol)
    cov = cloud_coverage(lattice, pts, tol)
    L = ev.length
    support = float((ev.support * L).sum() / max(L.sum(), 1e-12))
    coverage = float(cov["coverage"] or 0.0)
    return {"members": int(lattice.n_edges), "length_m": round(float(L.sum()), 2),
            "support": round(support, 4), "coverage": round(coverage, 4),
            "body_coverage": cov["body_coverage"], "score": round(_score(support, coverage), 4)}


def choose(candidates: dict, pts: np.ndarray, tol: float) -> tuple[str, dict]:
    """(the name of the candidate the points back best, the figures of each) -- see the module doc."""
    figures = {name: candidate_figures(lat, pts, tol) for name, lat in candidates.items()}
    best = None
    for name in CANDIDATES:
        if name not in figures or candidates.get(name) is None:
            continue
        if best is None or figures[name]["score"] > figures[best]["score"] + TIE:
            best = name
    return best, figures
