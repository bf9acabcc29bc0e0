"""Display sizes of tubes, node spheres and points chosen from the tower (no bpy: plain numbers).

At whole-tower framing a pixel of a 1080-pixel-high picture or viewport is
about ``H / 1000`` of a tower ``H`` metres tall (3.5 cm for a 35 m tower), so a
fixed 1.5 cm tube is under a pixel there and a fixed 1 cm point a fraction of
one.  The sizes therefore scale with the tower:

* **tube radius** ``H / 700`` (a 35 m tower: 5 cm; 20 m: 2.9 cm; 60 m: 8.6 cm):
  1.4 pixels at whole-tower framing, the thinnest tube that still reads as a
  line in its class colour (the batch render's floor is 1.5 pixels);
  clipped to 5 mm .. 25 cm;
* **node radius** ``1.8 x`` the tube radius, so the dark joint spheres show
  where members meet;
* **point radius** ``max(spacing / 2, H / 3500)``: at least half the point
  spacing (neighbouring points touch: a sparse airborne pylon stays a
  visible set of points), and at least a third of a pixel at whole-tower
  framing so a dense cloud shows before the first run; clipped to 0.5 mm .. 10 cm.

Close up, the points of a member would still cover a tube inside it; the
lattice objects are therefore drawn *in front* of the cloud (Blender's
Object › Viewport Display › In Front, honoured by the viewport and the
Workbench render), so members stay visible over the points at any zoom.
"""

from __future__ import annotations

import numpy as np

TUBE_PER_HEIGHT = 1.0 / 700.0
TUBE_LIMITS = (0.005, 0.25)
NODE_PER_TUBE = 1.8
POINT_PER_SPACING = 0.5
POINT_PER_HEIGHT = 1.0 / 3500.0
POINT_LIMITS = (0.0005, 0.1)
#: a raw skeleton drawn beside the clean lattice of the same cloud: this share of the sizes
RAW_BESIDE_CLEAN = 0.5


def tower_height(xyz: np.ndarray) -> float:
    """The z extent of the points (metres); the largest extent when the cloud is flat in z."""
    from ..core.voxels import min_max  # the core's fast bounds (a 6 M-point cloud in tens of ms)

    xyz = np.asarray(xyz)
    if len(xyz) == 0:
        return 0.0
    lo, hi = min_max(xyz)
    ext = hi - lo
    return float(ext[2] if ext[2] > 0.05 * ext.max() else ext.max())


def display_sizes(height: float, spacing: float | None = None) -> dict:
    """``{"tube_radius", "node_radius", "point_radius"}`` in metres for a tower ``height`` m tall whose
    points are ``spacing`` m apart (None: not measured)."""
    h = float(height) if height and np.isfinite(height) and height > 0 else 35.0
    tube = float(np.clip(h * TUBE_PER_HEIGHT, *TUBE_LIMITS))
    point = h * POINT_PER_HEIGHT
    if spacing is not None and np.isfinite(spacing) and spacing > 0:
        point = max(point, POINT_PER_SPACING * float(spacing))
    return {"tube_radius": tube, "node_radius": NODE_PER_TUBE * tube,
            "point_radius": float(np.clip(point, *POINT_LIMITS))}


def measured_spacing(xyz: np.ndarray) -> float | None:
    """The median nearest-neighbour spacing of the points (the automatic parameters' measurement), or
    None when it cannot be measured here (too few points, scipy not loadable)."""
    if len(xyz) < 10:
        return None
    try:
        from ..core.autoparams import measure_spacing
    except ImportError:
        return None
    try:
        # a smaller subset than the automatic parameters' (display needs no precision): ~0.05 s for 6 M points
        s = measure_spacing(np.asarray(xyz, dtype=np.float64), sample=50_000, queries=5000)
    except Exception:  # a degenerate cloud: the sizes fall back to the height alone
        return None
    return float(s) if np.isfinite(s) and s > 0 else None
