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


def test_compare_change_layers_match_the_report_and_blender():
    """compare's change DXF drew re-aimed appliances amber (ACI 40) and re-tilted ones yellow (ACI 50), where
    compare.html and Blender's 'TowerSkel changes' draw them pink and teal."""
    from ezdxf.colors import aci2rgb

    from towerskel.core.compare.outputs import APPLIANCE_LAYERS, CHANGE_LAYERS
    from towerskel.core.compare.report_html import CHANGE_COLOURS

    import colorsys

    def near(a, b):  # the same hue within 40 degrees
        ha, hb = colorsys.rgb_to_hsv(*a)[0] * 360, colorsys.rgb_to_hsv(*b)[0] * 360
        return abs((ha - hb + 180) % 360 - 180) < 40

    tree = ast.parse((ROOT / "towerskel_addon" / "compare_ops.py").read_text())
    styles = {n.targets[0].id: ast.literal_eval(n.value) for n in tree.body if isinstance(n, ast.Assign)
              and getattr(n.targets[0], "id", "") in ("MEMBER_STYLE", "APPLIANCE_STYLE")}
    blender = {**{k: v[0] for k, v in styles["MEMBER_STYLE"].items()}, **styles["APPLIANCE_STYLE"]}
    for kind, (_, aci) in list(CHANGE_LAYERS.items()) + list(APPLIANCE_LAYERS.items()):
        if kind in ("", "not measured"):
            continue
        rgb = [v / 255 for v in aci2rgb(aci)]
        assert near(rgb, _hex(CHANGE_COLOURS[kind])), (kind, aci, CHANGE_COLOURS[kind])
        assert near(list(blender[kind][:3]), _hex(CHANGE_COLOURS[kind])), (kind, blender[kind])
