"""How the two diagonals of an X panel meet where they cross: the generator's variety of crossings.

By default (:class:`.tower.TowerSpec` with every ``crossing_*`` share 0) both diagonals' axes lie in the
face plane and cross exactly.  Real towers differ, panel by panel:

* **back to back**: the diagonals are angles bolted back to back at the crossing, one on the outer side
  of the face, one on the inner side, each with its outstanding flange pointing away from the other.
  Their in-face flanges touch (with a packing gap between them), so their axes (the angles' centroids,
  a quarter of the width from the back of a flange, see :func:`.members.profile_uv`) pass each other
  ``(w_a + w_b) / 4 + packing`` out of the face plane, on either side of it by half that: 3-10 cm for
  angles of 50-150 mm.  Each diagonal is straight and shifted parallel to the face plane over its whole
  length (at a leg it is bolted on that side of the leg's flange, within the leg's own width);
* **split**: one diagonal is continuous and the other is cut at the crossing, its halves coplanar with
  the continuous one and ending at its edge (half its width across it, plus a clearance);
* **through**: a horizontal through the crossing (leg to leg at the crossing's height, the legs jointed
  there), or a redundant member through it (from the middle of the panel's lower horizontal to the
  middle of its upper one, which the symmetric trapezoid's crossing lies on).

The truth keeps its meaning: the crossing is one joint of the four diagonal halves (and of the member
through it), at the midpoint of the two axes' closest approach -- the face-plane crossing of the leg
corners' diagonals, since the two axes are shifted by equal and opposite amounts.  The truth members
run joint to joint; where a member's axis stands off the line between its joints (shifted, or cut short
of the crossing), ``meta["member_end_offset"]`` holds the offset of its axis at each end, which the
cloud sampler applies (:func:`.members.member_geometry`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..errors import ParameterError

#: The TowerSpec fields that shape the crossings (the truth, not the cloud).
CROSSING_FIELDS = ("crossing_back_to_back", "crossing_packing", "crossing_split", "crossing_horizontal",
                   "crossing_redundant", "crossing_seed")

#: Mixed into the crossing seed, so the crossings' draws are their own stream.
_CROSSING_STREAM = 0x63726F7373

#: Clearance between the cut end of a split diagonal and the continuous one's edge (m).
SPLIT_CLEARANCE = 0.01


class PanelCrossing(NamedTuple):
    """How one X panel's diagonals meet: ``kind`` "plane" | "back-to-back" | "split"; ``through`` "" |
    "horizontal" | "redundant"; ``packing`` (m, back to back); ``continuous`` 0 (the diagonal from the
    panel's lower left corner) or 1 (from its lower right corner), for a split panel."""

    kind: str
    through: str
    packing: float
    continuous: int


PLANE = PanelCrossing("plane", "", 0.0, 0)


def check_crossing_options(spec) -> None:
    """The crossing fields of ``spec`` in range (one-line errors naming the field)."""
    for name in ("crossing_back_to_back", "crossing_split", "crossing_horizontal", "crossing_redundant"):
        v = getattr(spec, name)
        if not 0.0 <= v <= 1.0:
            raise ParameterError(f"{name} must lie in [0, 1] (a share of the X panels), got {v}")
    if spec.crossing_back_to_back + spec.crossing_split > 1.0 + 1e-12:
        raise ParameterError("crossing_back_to_back + crossing_split must be at most 1 (a panel is one or the other)")
    if spec.crossing_horizontal + spec.crossing_redundant > 1.0 + 1e-12:
        raise ParameterError("crossing_horizontal + crossing_redundant must be at most 1 (one member through a "
                             "crossing)")
    lo, hi = spec.crossing_packing
    if not 0.0 <= lo <= hi <= 0.1:
        raise ParameterError(f"crossing_packing is a range (low, high) within [0, 0.1] m, got {spec.crossing_packing}")
    if isinstance(spec.crossing_seed, bool) or int(spec.crossing_seed) != spec.crossing_seed or spec.crossing_seed < 0:
        raise ParameterError(f"crossing_seed must be a whole number >= 0, got {spec.crossing_seed!r}")


def has_variety(spec) -> bool:
    """Whether any X panel of ``spec`` may differ from the plain in-plane crossing."""
    return any(getattr(spec, name) > 0 for name in ("crossing_back_to_back", "crossing_split", "crossing_horizontal",
                                                   "crossing_redundant"))


def crossing_layout(spec, n_levels: int, n_faces: int) -> dict:
    """``{(level, face): PanelCrossing}`` for every panel (drawn from ``crossing_seed``; every panel
    draws the same four numbers whatever its bracing, so one panel's bracing does not move the
    others' crossings).  Empty when the spec asks for no variety."""
    if not has_variety(spec):
        return {}
    rng = np.random.default_rng([int(spec.crossing_seed), _CROSSING_STREAM])
    u = rng.random((n_levels, n_faces, 4))
    lo, hi = spec.crossing_packing
    out = {}
    for j in range(n_levels):
        for f in range(n_faces):
            a, b, c, d = u[j, f]
            if a < spec.crossing_split:
                kind = "split"
            elif a < spec.crossing_split + spec.crossing_back_to_back:
                kind = "back-to-back"
            else:
                kind = "plane"
            if b < spec.crossing_horizontal:
                through = "horizontal"
            elif b < spec.crossing_horizontal + spec.crossing_redundant:
                through = "redundant"
            else:
                through = ""
            out[(j, f)] = PanelCrossing(kind, through, float(lo + (hi - lo) * c), int(d < 0.5))
    return out


def outward_normal(BL, BR, TL, TR) -> np.ndarray:
    """Unit normal of the face through its four corners, pointing away from the tower's axis."""
    n = np.cross(BR - BL, TL - BL) + np.cross(TR - TL, TR - BR)
    n /= max(np.linalg.norm(n), 1e-12)
    centre = 0.25 * (BL + BR + TL + TR)
    return n if n[0] * centre[0] + n[1] * centre[1] >= 0 else -n


def _unit(v) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-12)


def back_to_back(normal, width_a: float, width_b: float, packing: float):
    """The two diagonals bolted back to back: ``(shift_a, shift_b)``, the shifts of their axes.

    Diagonal a lies on the outer side (shifted along ``normal``), b on the inner side; each angle's
    outstanding flange points away from the other (:func:`flange_hint`), so their in-face flanges, whose
    backs lie a quarter of the width from the axis, touch across the packing gap."""
    sep = 0.25 * (width_a + width_b) + packing
    return 0.5 * sep * normal, -0.5 * sep * normal


def flange_hint(side, axis) -> np.ndarray:
    """The ``uhint`` that turns an angle's outstanding flange towards ``side`` (a unit vector across the
    member): the section's v axis is ``axis x u`` (:func:`.members.member_geometry`), and with
    ``u = side x axis`` it is ``side``, the outstanding flange of :func:`.members.profile_uv`."""
    return np.cross(side, _unit(axis))


def split_trim(dir_cont, dir_split, width_cont: float) -> float:
    """How far short of the crossing (along it) a split diagonal's half ends: at the continuous one's
    edge, half its width across it, plus :data:`SPLIT_CLEARANCE`."""
    s = math.sqrt(max(1.0 - float(_unit(dir_cont) @ _unit(dir_split)) ** 2, 1e-6))
    return 0.5 * width_cont / s + SPLIT_CLEARANCE
