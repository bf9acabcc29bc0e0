"""Panels side by side in a noisy cloud: their fronts seen whole, their backs in fragments only (3 cm
noise, the search assuming 1.5 cm; on the generated towers the backs blur with the pipes and brackets behind them,
here two bands of each back are seen).  Each panel is a box of its front and
the nearest plane of the fragments behind it (:func:`faces.partial_boxes`), its boresight within 2 degrees, its
length and width measured within 15 %; without that rule no pair of opposite faces makes a box of them.  (The
measured boresight, turned by the front plane fitted in a window of the assumed noise, strays 1-2.5 degrees here:
docs/benchmarks.md, "Noisy panels' azimuth".)  Fast: points sampled on box and pipe
surfaces, no tower."""

from __future__ import annotations

import numpy as np

from towerskel.core.inventory import faces as F
from towerskel.core.inventory import measure as M
from towerskel.core.inventory.voxels import voxelize

ASSUMED = 0.015  # the noise the search assumes
NOISE = 0.03  # the cloud's
RHO = 3000.0  # points per square metre, as on the towers' appliances at 2 M points
CUBE = 0.042  # the face search's cube in such a cloud (0.75 x the segmentation's 5.7 cm)


def _rect(rng, centre, u, v, hu, hv, rho):
    n = max(int(rho * 4 * hu * hv), 1)
    s = rng.uniform(-1, 1, (n, 2))
    return centre + np.outer(s[:, 0] * hu, u) + np.outer(s[:, 1] * hv, v)


def _panel_row(seed, azimuth_deg=20.0, n=3, back_share=0.45, width=0.35, depth=0.15, length=2.0, gap=0.25):
    """``n`` panels side by side facing ``azimuth_deg`` (from +y towards +x), their backs seen in two
    bands only (``back_share`` of their length each), jittered by :data:`NOISE`.  Returns the points,
    the boresight and the panels' centres."""
    rng = np.random.default_rng(seed)
    a = np.radians(azimuth_deg)
    b = np.array([np.sin(a), np.cos(a), 0.0])  # boresight
    up = np.array([0.0, 0.0, 1.0])
    w = np.cross(b, up)
    pts, centres = [], []
    for i in range(n):
        c = (i - (n - 1) / 2) * (width + gap) * w + np.array([0.0, 0.0, 30.0])
        centres.append(c)
        hl, hw, hd = length / 2, width / 2, depth / 2
        pts.append(_rect(rng, c + hd * b, up, w, hl, hw, RHO))  # the front
        for s in (-1, 1):  # the sides, facing the next panels closely: barely seen
            pts.append(_rect(rng, c + s * hw * w, up, b, hl, hd, 0.3 * RHO))
            pts.append(_rect(rng, c + s * hl * up, w, b, hw, hd, RHO))  # the ends
        back = _rect(rng, c - hd * b, up, w, hl, hw, RHO)
        t = np.abs((back - c) @ up) / hl  # seen in two bands only
        keep = (t >= 0.15) & (t <= 0.15 + back_share)
        pts.append(back[keep])
    p = np.vstack(pts)
    return p + rng.normal(0, NOISE, p.shape), b, np.array(centres)


def _boxes(p):
    vx = voxelize(p, CUBE)
    return [b for b, _ in F.face_boxes(vx.centre, vx.count, CUBE, noise=ASSUMED)]


def _panel_boxes(boxes, centres):
    """Per panel, the box about its centre (within 10 cm) that is panel-sized (1.6-2.4 m long, 0.25-0.5 m wide)."""
    out = []
    for c in centres:
        got = [b for b in boxes if np.linalg.norm(b.centre - c) <= 0.1 and 1.6 <= 2 * b.half.max() <= 2.4
               and 0.25 <= 2 * np.sort(b.half)[1] <= 0.5]
        out.append(got[0] if got else None)
    return out


def test_noisy_panels_side_by_side_each_a_box_within_2_degrees(monkeypatch):
    for seed in range(3):
        p, bore, centres = _panel_row(seed, azimuth_deg=15.0 + 50 * seed)
        found = _panel_boxes(_boxes(p), centres)
        assert all(b is not None for b in found), (seed, found)
        for b in found:
            assert np.degrees(np.arccos(min(1.0, abs(float(b.axes[2] @ bore))))) <= 2.0, seed
            own = p[np.all(np.abs((p - b.centre) @ b.axes.T) <= b.half + 0.04, axis=1)]
            m = M.measure_box(own, b, ASSUMED, bore)
            assert abs(m.size[0] - 2.0) <= 0.3 and abs(m.size[1] - 0.35) <= 0.06, (seed, m.size)  # within 15 %
        with monkeypatch.context() as mp:  # without the rule: no box of them
            mp.setattr(F, "partial_boxes", lambda *a, **k: [])
            assert sum(b is not None for b in _panel_boxes(_boxes(p), centres)) == 0, seed
