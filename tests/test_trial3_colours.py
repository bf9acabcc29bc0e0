"""Blender's Colour by Evidence against the inferred orange (the third user trial's leftover: "the evidence colour
and the inferred colour were both orange")."""

from __future__ import annotations

import colorsys
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

#: the colours the Tubes group's Set Material nodes give with Colour by Evidence on (codes 1..6, read from real
#: Blender, the bpy module, in its own process) and with the class colours (the inferred members')
_BLENDER = r"""
import json
import bpy
from towerskel.towerskel_addon import display
g = display.tubes_group()
used = {n.inputs["Material"].default_value.name for n in g.nodes if n.bl_idname == "GeometryNodeSetMaterial"}
out = {}
for code in range(1, display.INFERRED_CODE + 1):
    mat = display.evidence_material(code)
    assert mat.name in used, (mat.name, used)
    out[display.EVIDENCE_NAMES[code - 1]] = list(mat.diffuse_color)[:3]
out["inferred (class colours)"] = list(display.inferred_class_material().diffuse_color)[:3]
print("COLOURS " + json.dumps(out))
"""


def _to_srgb(linear):
    c = np.asarray(linear, dtype=np.float64)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


def _hue_apart(a, b) -> float:
    ha, hb = colorsys.rgb_to_hsv(*a)[0], colorsys.rgb_to_hsv(*b)[0]
    return abs((ha - hb + 0.5) % 1.0 - 0.5) * 360


def test_no_evidence_bin_is_the_inferred_orange_and_inferred_is_orange_in_both_views():
    """With Colour by Evidence the 50-70 % bin was (0.95, 0.3, 0.0) linear, the inferred orange within 2 degrees
    of hue, while the inferred members were violet in that view and orange with the class colours: an orange
    member meant 'inferred' in one view and 'measured, 50-70 % backed' in the other."""
    from towerskel.core.palette import EVIDENCE_SWATCHES, INFERRED

    run = subprocess.run([sys.executable, "-c", _BLENDER], cwd=ROOT, capture_output=True, text=True, timeout=120)
    line = next((x for x in run.stdout.splitlines() if x.startswith("COLOURS ")), None)
    assert run.returncode == 0 and line, run.stderr[-2000:]
    got = {k: _to_srgb(v) for k, v in json.loads(line[len("COLOURS "):]).items()}
    orange = np.asarray(INFERRED.rgb())
    # the inferred members: the palette's orange in both views
    for key in ("inferred", "inferred (class colours)"):
        assert np.abs(got[key] - orange).max() < 1e-6, (key, got[key])
    bins = [got[k] for k in got if k.startswith("support")]
    assert len(bins) == len(EVIDENCE_SWATCHES) == 5
    for s, rgb in zip(EVIDENCE_SWATCHES, bins):  # Blender draws the palette's ramp
        assert np.abs(rgb - np.asarray(s.rgb())).max() < 1e-6, (s, rgb)
    for i, a in enumerate(bins):
        assert _hue_apart(a, orange) >= 30, (i, _hue_apart(a, orange))  # no bin near the inferred orange
        for b in bins[i + 1:]:
            assert _hue_apart(a, b) >= 30, (a, b)  # the bins apart from each other
