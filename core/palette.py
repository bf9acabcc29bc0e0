"""The member classes' colours: one palette for every output (the preview, the inspection's pictures, the DXF
layers, the IFC styles and Blender's materials all take their colours from here).

Each :class:`Swatch` holds the colour's name (as the documentation says it), its sRGB colour (hex) and the
AutoCAD colour index (ACI) of its DXF layer, the standard ACI nearest its hue.  Blender's materials are linear:
they take :func:`linear_rgba` of the sRGB colour.

* leg red, diagonal blue, horizontal green, plan magenta: the four structural classes.
* other: teal -- a saturated hue of its own between green and blue, so it reads over the grey-blue cloud and on a
  white background alike (grey, its colour before in the pictures, the DXF and the IFC, was the tone of the
  cloud and of the light background; Blender drew it cyan).
* arm (a pylon's cross-arms and beam): purple -- between the diagonals' blue and the plan magenta, 40 degrees of
  hue or more from every other entry.
* unclassified (a raw skeleton's beams, a member drawn by hand): charcoal, a neutral -- no class, no colour.
  It is dark, so it reads over the cloud's grey-blue and on white, as Blender draws a plain mesh's edges dark
  on its grey viewport; every saturated hue near it is a class's or the inferred orange's (it was cyan in the
  preview and the DXF, orange in the IFC and Blender, where a raw skeleton looked inferred).  In the DXF its
  ``BEAMS`` layer is grey (ACI 8), which shows on CAD's black and white screens alike.
* inferred (what the points do not back, whatever its class): orange, dashed in the pictures, half transparent
  in the IFC, on the ``_INFERRED`` layers in the DXF, and orange in Blender with the class colours and with
  the evidence colours alike.
* evidence (Blender's "Colour by Evidence": the share of a measured member's length with points near it):
  red under 50 %, pink, violet, blue, green from 90 % -- round the cool side of the colour wheel, so no bin is
  the inferred orange or near it (the ramp ran red, orange, yellow, green: its 50-70 % bin was the inferred
  orange within 3 degrees of hue, and the inferred members were violet there and orange with the class
  colours, so an orange member meant "inferred" in one view and "measured, 50-70 % backed" in the other).
"""

from __future__ import annotations

from typing import NamedTuple


class Swatch(NamedTuple):
    """One colour of the palette: its name, its sRGB hex colour, its DXF layer's AutoCAD colour index."""
    name: str
    srgb: str
    aci: int

    def rgb(self) -> tuple[float, float, float]:
        """The sRGB colour as three floats in 0..1."""
        return tuple(int(self.srgb[i:i + 2], 16) / 255.0 for i in (1, 3, 5))


#: member class -> its swatch; ``""``: unclassified
CLASS_SWATCHES = {
    "leg": Swatch("red", "#d62728", 1),
    "diagonal": Swatch("blue", "#1f5fd0", 5),
    "horizontal": Swatch("green", "#2ca02c", 3),
    "plan": Swatch("magenta", "#c71585", 6),
    "other": Swatch("teal", "#0fa3b1", 4),
    "arm": Swatch("purple", "#6a3d9a", 192),
    "": Swatch("charcoal", "#2f2f2f", 8),
}
#: the members the points do not back (:mod:`towerskel.core.evidence`), whatever their class
INFERRED = Swatch("orange", "#ff9f1c", 30)

#: Colour by Evidence: the upper bounds of a measured member's support bins (the share of its length with points
#: near it), then each bin's swatch, lowest first (no DXF layer takes them: their ACI is only the nearest hue's);
#: the inferred members stay :data:`INFERRED`
EVIDENCE_BINS = (0.5, 0.7, 0.8, 0.9)
EVIDENCE_SWATCHES = (
    Swatch("red", "#d62728", 1),  # under 50 %
    Swatch("pink", "#e7298a", 230),  # 50-70 %
    Swatch("violet", "#7b3fc4", 190),  # 70-80 %
    Swatch("blue", "#1f78d0", 150),  # 80-90 %
    Swatch("green", "#2ca02c", 3),  # 90-100 %
)


def swatch(cls: str) -> Swatch:
    """The swatch of member class ``cls``: a class outside the palette is drawn as ``other``, ``""`` unclassified."""
    return CLASS_SWATCHES.get(cls or "", CLASS_SWATCHES["other"])


def srgb_to_linear(c: float) -> float:
    """One sRGB channel (0..1) in linear light (the IEC 61966-2-1 curve Blender's colour management uses)."""
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def linear_rgba(s: Swatch, alpha: float = 1.0) -> tuple[float, float, float, float]:
    """The swatch as linear RGBA, the colour of a Blender material."""
    return (*(srgb_to_linear(c) for c in s.rgb()), float(alpha))
