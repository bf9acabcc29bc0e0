"""One colour per member class in every output a user compares: the DXF layers, the preview and the inspection's
pictures, the IFC and Blender (the brief's "compare colours")."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: AutoCAD colour index -> its hue's name (the ACI colours the DXF uses)
ACI = {1: "red", 3: "green", 5: "blue", 6: "magenta"}


def _hue(rgb) -> str:
    r, g, b = (float(x) for x in rgb[:3])
    if r > 0.5 and b > 0.5 and g < 0.4:
        return "magenta"
    return ("red", "green", "blue")[int(np.argmax([r, g, b]))]


def _hex(c: str):
    return [int(c[i:i + 2], 16) / 255 for i in (1, 3, 5)]


def _blender_colours() -> dict:
    """towerskel_addon/display.py's CLASS_COLORS, read without bpy."""
    tree = ast.parse((ROOT / "towerskel_addon" / "display.py").read_text())
    node = next(n for n in tree.body if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "CLASS_COLORS")
    return ast.literal_eval(node.value)


def test_every_output_draws_a_class_in_one_hue():
    """The DXF put diagonals on green (ACI 3) and horizontals on blue (ACI 5), and the preview drew them so, while
    Blender, the IFC and the inspection report drew diagonals blue and horizontals green: a modeller exporting
    from Blender saw the colours of the two classes swapped in CAD."""
    from towerskel.core.export.dxf import LAYER_COLOURS
    from towerskel.core.export.ifc import COLOURS as IFC
    from towerskel.core.inspection.plots import CLASS_COLOURS as INSPECTION
    from towerskel.core.plots.canvas import CLASS_COLOURS as PREVIEW

    blender = _blender_colours()
    for cls in ("leg", "diagonal", "horizontal", "plan"):
        want = ACI[LAYER_COLOURS[f"BEAMS_{cls.upper()}"]]
        got = {"preview": _hue(_hex(PREVIEW[cls])), "inspection": _hue(_hex(INSPECTION[cls])),
               "ifc": _hue(IFC[cls]), "blender": _hue(blender[cls])}
        assert set(got.values()) == {want}, (cls, want, got)
