"""Level of detail of a survey after the U.S. GSA BIM Guide for 3D Imaging (Series 03).

==========  ===========  ==================  =====================
Level       tolerance    artefact size       typical use
==========  ===========  ==================  =====================
Level 1     ±51 mm       152 mm × 152 mm     master planning
Level 2     ±13 mm       25 mm × 25 mm       programme / design
Level 3     ±6 mm        13 mm × 13 mm       design, renovation
Level 4     ±3 mm        13 mm × 13 mm       historic documentation
==========  ===========  ==================  =====================

A survey *meets* a level when its RMSE is within that level's tolerance
(``rmse <= tolerance``; the strictest such level is reported).  It is *not
far from* the next stricter level when its RMSE exceeds that level's
tolerance by at most :data:`NEAR_FACTOR` − 1 = 25 % (``rmse <= 1.25 *
tolerance``), i.e. a modest improvement (more GCPs, better targets) would
reach it.  The RMSE compared is the 3-D (total) RMSE of the check points
unless the caller chooses another.  The artefact size is the smallest
feature the level requires to be recognisable; the cloud's point spacing
must resolve it (not checked here).
"""

from __future__ import annotations

import math

#: (level, tolerance in metres, artefact side in metres), strictest first.
GSA_LEVELS = (
    (4, 0.003, 0.013),
    (3, 0.006, 0.013),
    (2, 0.013, 0.025),
    (1, 0.051, 0.152),
)

#: "Not far from" a level = RMSE at most this factor times its tolerance.
NEAR_FACTOR = 1.25


def level_table() -> list[dict]:
    return [{"level": lv, "tolerance_mm": tol * 1000.0, "artefact_mm": f"{art * 1000:.0f} x {art * 1000:.0f}"}
            for lv, tol, art in GSA_LEVELS]


def classify_lod(rmse_m: float) -> dict:
    """Which GSA level an RMSE (metres) meets, and which stricter level it is not far from.

    Returns ``{"rmse_mm", "level" (int or None), "tolerance_mm", "artefact_mm",
    "near_level" (int or None), "near_excess_pct", "text"}``.
    """
    out = {"rmse_mm": rmse_m * 1000.0 if math.isfinite(rmse_m) else float("nan"), "level": None,
           "tolerance_mm": None, "artefact_mm": None, "near_level": None, "near_excess_pct": None}
    if not math.isfinite(rmse_m) or rmse_m < 0:
        out["text"] = "no RMSE to classify"
        return out
    met = next(((lv, tol, art) for lv, tol, art in GSA_LEVELS if rmse_m <= tol), None)
    if met:
        out.update(level=met[0], tolerance_mm=met[1] * 1000.0, artefact_mm=met[2] * 1000.0)
    stricter = [(lv, tol, art) for lv, tol, art in GSA_LEVELS if rmse_m > tol]
    nxt = stricter[-1] if stricter else None  # the loosest level not met = the next stricter one
    if nxt and rmse_m <= NEAR_FACTOR * nxt[1]:
        out.update(near_level=nxt[0], near_excess_pct=(rmse_m / nxt[1] - 1.0) * 100.0)
    mm = rmse_m * 1000.0
    if met:
        text = f"RMSE {mm:.1f} mm meets GSA Level {met[0]} (±{met[1] * 1000:.0f} mm)"
    else:
        text = f"RMSE {mm:.1f} mm meets no GSA level (Level 1 needs ±51 mm)"
    if out["near_level"] is not None:
        text += f"; not far from Level {nxt[0]} (±{nxt[1] * 1000:.0f} mm, {out['near_excess_pct']:.0f} % over)"
    out["text"] = text
    return out
