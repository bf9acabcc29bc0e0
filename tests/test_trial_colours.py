"""One colour per member class in every output a user compares: the DXF layers, the preview and the inspection's
pictures, the IFC and Blender (the brief's "compare colours")."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

#: what Blender draws: the materials the Tubes group's Set Material nodes give, by class code, and the inferred
#: members' (read from real Blender, the bpy module, in its own process)
_BLENDER = r"""
import json
import bpy
from towerskel.towerskel_addon import display
g = display.tubes_group()
used = {n.inputs["Material"].default_value.name for n in g.nodes if n.bl_idname == "GeometryNodeSetMaterial"}
out = {}
for cls in display.CLASS_CODES:
    mat = display.class_material(cls)
    assert mat.name in used, (mat.name, used)
    out[cls] = list(mat.diffuse_color)[:3]
assert display.INFERRED_CLASS_MATERIAL in used, used
out["inferred"] = list(display.inferred_class_material().diffuse_color)[:3]
out["cloud"] = list(display.CLOUD_COLOR)[:3]
print("COLOURS " + json.dumps(out))
"""


def _hex(c: str):
    return [int(c[i:i + 2], 16) / 255 for i in (1, 3, 5)]


def _to_srgb(linear):
    c = np.asarray(linear, dtype=np.float64)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


def _luminance(srgb) -> float:
    c = np.asarray(srgb, dtype=np.float64)
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return float(lin @ [0.2126, 0.7152, 0.0722])


def _contrast(a, b) -> float:
    la, lb = sorted((_luminance(a), _luminance(b)))
    return (lb + 0.05) / (la + 0.05)


def _blender_colours() -> dict:
    """Blender's colours (sRGB) of every class, unclassified ("") and the inferred members, and its cloud's."""
    import json
    import subprocess
    import sys

    run = subprocess.run([sys.executable, "-c", _BLENDER], cwd=ROOT, capture_output=True, text=True, timeout=120)
    line = next((x for x in run.stdout.splitlines() if x.startswith("COLOURS ")), None)
    assert run.returncode == 0 and line, run.stderr[-2000:]
    return {k: _to_srgb(v) for k, v in json.loads(line[len("COLOURS "):]).items()}


def _palette() -> dict:
    from towerskel.core.palette import CLASS_SWATCHES, INFERRED

    return {**CLASS_SWATCHES, "inferred": INFERRED}


def _nearest_hue(rgb, palette: dict) -> str:
    """The palette entry of the hue nearest ``rgb``'s (sRGB 0..1): a grey's is the palette's neutral."""
    import colorsys

    h, s, _ = colorsys.rgb_to_hsv(*rgb[:3])
    hsv = {k: colorsys.rgb_to_hsv(*sw.rgb()) for k, sw in palette.items()}
    if s < 0.1:
        return min(hsv, key=lambda k: hsv[k][1])
    return min((k for k in hsv if hsv[k][1] >= 0.1), key=lambda k: abs((h - hsv[k][0] + 0.5) % 1.0 - 0.5))


def test_every_output_draws_a_class_in_one_colour():
    """The DXF put diagonals on green (ACI 3) and horizontals on blue (ACI 5), and the preview drew them so, while
    Blender, the IFC and the inspection report drew diagonals blue and horizontals green: a modeller exporting
    from Blender saw the colours of the two classes swapped in CAD.  Then 'other' was grey in the pictures, the
    DXF and the IFC but cyan in Blender, and an unclassified member cyan in the pictures and the DXF but orange
    in the IFC and Blender, beside the inferred orange: a raw skeleton or a member drawn by hand looked inferred.
    Every class, unclassified and the inferred members now take one colour of core/palette.py in every output."""
    from ezdxf.colors import aci2rgb

    from towerskel.core.export import dxf, ifc
    from towerskel.core.inspection.plots import CLASS_COLOURS as INSPECTION, INFERRED_COLOUR as INSPECTION_INF
    from towerskel.core.lattice import MEMBER_CLASSES
    from towerskel.core.plots.canvas import CLASS_COLOURS as PREVIEW
    from towerskel.core.plots.preview import INFERRED_COLOUR as PREVIEW_INF

    pal = _palette()
    assert set(pal) == set(MEMBER_CLASSES) | {"", "inferred"}
    blender = _blender_colours()
    layer = {cls: dxf.LAYER_COLOURS[dxf.class_layer(cls)] for cls in MEMBER_CLASSES + ("",)}
    layer["inferred"] = dxf.INFERRED_COLOUR
    for key, want in pal.items():
        got = {"preview": _hex(PREVIEW_INF if key == "inferred" else PREVIEW[key]),
               "inspection": _hex(INSPECTION_INF if key == "inferred" else INSPECTION[key]),
               "ifc": ifc.INFERRED_COLOUR if key == "inferred" else ifc.COLOURS[key],
               "blender": blender[key]}
        for where, rgb in got.items():  # the palette's colour itself (Blender's through its linear light)
            assert np.abs(np.asarray(rgb) - want.rgb()).max() < 1e-6, (key, where, rgb, want)
        # the DXF keeps an ACI of the palette's hue: no other entry's hue is nearer the ACI colour's
        aci = [v / 255 for v in aci2rgb(layer[key])]
        assert layer[key] == want.aci and _nearest_hue(aci, pal) == key, (key, layer[key], _nearest_hue(aci, pal))
    # a class outside the palette: drawn as other in the preview, Blender and the DXF
    assert dxf.OTHER_CLASS_COLOUR == pal["other"].aci


def test_other_unclassified_and_inferred_are_told_apart_and_visible():
    """Other, unclassified and inferred differ from each other and from the four structural classes, and read
    in Blender on the white background and over the dark cloud (a grey 'other' was the cloud's own tone)."""
    import colorsys

    pal = _palette()
    cloud = _blender_colours()["cloud"]
    hue = {k: colorsys.rgb_to_hsv(*s.rgb()) for k, s in pal.items()}
    for a in ("other", "", "inferred"):
        for b in pal:
            if a == b:
                continue
            (ha, sa, va), (hb, sb, vb) = hue[a], hue[b]
            apart = abs((ha - hb + 0.5) % 1.0 - 0.5) * 360
            # two saturated colours 30 degrees of hue apart, or a neutral beside a saturated colour
            assert (min(sa, sb) > 0.5 and apart >= 30) or (min(sa, sb) < 0.1 < max(sa, sb) - 0.5), (a, b, apart)
        rgb = pal[a].rgb()
        assert _contrast(rgb, (1.0, 1.0, 1.0)) >= 2.0, (a, _contrast(rgb, (1.0, 1.0, 1.0)))  # on white
        # over the cloud: by its saturation (the cloud is grey-blue) or by its lightness
        assert hue[a][1] > 0.5 or _contrast(rgb, cloud) >= 3.0, (a, _contrast(rgb, cloud))
    for a in ("other", ""):  # the two members drawn as measured: at least 3:1 on white
        assert _contrast(pal[a].rgb(), (1.0, 1.0, 1.0)) >= 3.0, a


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
