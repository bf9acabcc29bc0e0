"""Member cross-sections estimated from a measured width: equal angles and tubes.

A cloud gives a member's outer width (and whether it looks like an angle or
a tube), not its wall thickness.  :func:`section_for` turns a width into a
section by documented rules:

* the width is rounded to whole millimetres (at least :data:`MIN_WIDTH_MM`);
* an **equal angle** ``L b x b x t`` gets ``t = b / 10`` (the middle of the
  EN 10056-1 range for each leg size: L60x60x6, L100x100x10, L120x120x12),
  at least 3 mm;
* a **tube** (circular hollow section) ``CHS D x t`` gets ``t = D / 20``
  (EN 10219 tower tubes: 114.3 x 5.6, 168.3 x 8), at least 2 mm.

These are estimates for a first model, not catalogue sections: an engineer
replaces them by the real ones.  Section properties (thin-walled formulas,
no root radius) are about centroidal axes; an angle's two axes parallel to
its legs have the same second moment ``I`` and its product of inertia is left
out (a frame model with ``Iy = Iz = I``: the principal-axis bending of single
angles is not modelled).  Units are metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: section kinds
ANGLE, TUBE = "angle", "tube"
KINDS = (ANGLE, TUBE)

#: Width and kind of a member the cloud does not measure (too few points), by class.
CLASS_DEFAULTS = {
    "leg": (0.10, ANGLE),
    "diagonal": (0.06, ANGLE),
    "horizontal": (0.07, ANGLE),
    "plan": (0.05, ANGLE),
    "other": (0.06, TUBE),
    "arm": (0.07, ANGLE),  # a cross-arm's chords and web: angles, as the body's horizontals
    "": (0.06, ANGLE),
}

MIN_WIDTH_MM = 20
MIN_ANGLE_THICKNESS_MM = 3
MIN_TUBE_THICKNESS_MM = 2


@dataclass(frozen=True)
class Section:
    """One cross-section: ``kind`` (angle | tube), outer ``width`` (leg length or diameter) and wall ``thickness``, m."""

    kind: str
    width: float
    thickness: float

    @property
    def name(self) -> str:
        b, t = round(self.width * 1000), round(self.thickness * 1000)
        return f"L{b}x{b}x{t}" if self.kind == ANGLE else f"CHS{b}x{t}"

    @property
    def area(self) -> float:
        """Cross-section area, m²."""
        b, t = self.width, self.thickness
        if self.kind == ANGLE:
            return t * (2.0 * b - t)
        return math.pi * (b * b - (b - 2.0 * t) ** 2) / 4.0

    @property
    def centroid(self) -> float:
        """Angle: distance of the centroid from the outer face of each leg (the heel); tube: 0."""
        b, t = self.width, self.thickness
        if self.kind == ANGLE:
            return (b * b + b * t - t * t) / (2.0 * (2.0 * b - t))
        return 0.0

    @property
    def inertia(self) -> float:
        """Second moment of area about a centroidal axis (parallel to a leg for an angle), m⁴."""
        b, t = self.width, self.thickness
        if self.kind == ANGLE:
            e = self.centroid
            return (t * (b - e) ** 3 + b * e ** 3 - (b - t) * (e - t) ** 3) / 3.0
        return math.pi * (b ** 4 - (b - 2.0 * t) ** 4) / 64.0

    @property
    def torsion(self) -> float:
        """Torsion constant, m⁴ (an open thin-walled angle: sum of b t³ / 3; a tube: the polar moment 2 I)."""
        b, t = self.width, self.thickness
        if self.kind == ANGLE:
            return (2.0 * b - t) * t ** 3 / 3.0
        return 2.0 * self.inertia

    def as_dict(self) -> dict:
        return {"name": self.name, "kind": self.kind, "width_m": self.width, "thickness_m": self.thickness,
                "area_m2": self.area, "inertia_m4": self.inertia, "torsion_m4": self.torsion}


@dataclass(frozen=True)
class PrismaticSection:
    """A section given by its properties alone (read back from a STAAD ``PRIS`` line, or made by hand)."""

    name: str
    area: float  # m²
    inertia: float  # m⁴, about both axes
    torsion: float  # m⁴
    kind: str = "prismatic"
    width: float = float("nan")
    thickness: float = float("nan")

    def as_dict(self) -> dict:
        return {"name": self.name, "kind": self.kind, "area_m2": self.area, "inertia_m4": self.inertia,
                "torsion_m4": self.torsion}


def section_for(width: float, kind: str) -> Section:
    """The estimated section of a member ``width`` metres wide (see the module doc for the rules)."""
    if kind not in KINDS:
        raise ValueError(f"section kind must be one of {KINDS}, not {kind!r}")
    b_mm = max(MIN_WIDTH_MM, int(round(float(width) * 1000.0))) if math.isfinite(width) else MIN_WIDTH_MM
    if kind == ANGLE:
        t_mm = max(MIN_ANGLE_THICKNESS_MM, int(round(b_mm / 10.0)))
    else:
        t_mm = max(MIN_TUBE_THICKNESS_MM, int(round(b_mm / 20.0)))
    return Section(kind, b_mm / 1000.0, t_mm / 1000.0)


def default_size(cls: str) -> tuple[float, str]:
    """(width m, kind) assumed for a member of class ``cls`` that was not measured."""
    return CLASS_DEFAULTS.get(cls, CLASS_DEFAULTS[""])
