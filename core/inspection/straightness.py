"""Leg straightness: the bow of every leg panel and the largest per leg.

The bow of a panel is the rise at mid-panel of its fitted centreline over
the straight line between where that centreline meets the panel's two
levels (``s`` of :mod:`.panels`), with its standard error, its direction (as
an azimuth from north of its horizontal part, and its outward part: along
the horizontal from the tower's centre to the leg) and the panel length
over the bow ("L/bow"); ``significant`` when it exceeds three standard
errors and :data:`BOW_NOISE_M` (the statistical error leaves out blobs of
matching noise, which make a straight panel read up to about 2.4 cm).  From the cloud, a panel without points along it
(fewer than :data:`.panels.MIN_FIT_POINTS`, or not along its length) is
"not measured".  Without the cloud the lattice's own vertices give the
model's bow (``model``: its geometry, not a measurement; ``measured``
False), and none when the lattice marks the leg as inferred.
"""

from __future__ import annotations

import numpy as np

from .legs import TowerLegs
from .panels import PanelFits
from .plumb import azimuth_deg

#: a bow below this is within what straight panels of generated clouds read (docs/inspection.md: up to 2.4 cm
#: from blobs of matching noise and uneven sampling): reported, flagged not significant
BOW_NOISE_M = 0.025


def measure_straightness(lattice, legs: TowerLegs, fits: PanelFits | None) -> dict:
    if not legs.ok or fits is None:
        return {"measured": False, "reason": f"leg straightness cannot be measured: {legs.reason or 'no legs'}"}
    rows, per_leg = _bow_rows(lattice, legs, fits)
    if fits.source != "cloud":
        from .plumb import inferred_legs

        inferred = inferred_legs(lattice, legs)
        rows = [r for r in rows if r["leg"] not in inferred]
        per_leg = [x for x in per_leg if x["leg"] not in inferred]
        why = (f"; legs {', '.join(map(str, inferred))} have members the lattice infers: no bow of them at all"
               if inferred else "")
        return {"measured": False, "from": fits.source,
                "reason": "leg straightness not measured: no cloud was given (--cloud CLOUD)" + why,
                "model": {"panels": rows, "legs": per_leg,
                          "note": "the lattice's own vertices: the model's geometry, not a measurement"}}
    measured = any(r["measured"] for r in rows)
    return {"measured": measured, "from": fits.source, "panels": rows, "legs": per_leg,
            "not_measured": sum(1 for r in rows if not r["measured"]),
            "reason": "" if measured else "leg straightness cannot be measured: no leg panel has points along it"}


def _bow_rows(lattice, legs: TowerLegs, fits: PanelFits):
    bow = fits.bow
    s = fits.coef[:, 2]
    ss = fits.sigma[:, 2]
    mag = np.linalg.norm(s, axis=1)
    with np.errstate(invalid="ignore"):
        big = np.fmax(ss[:, 0], ss[:, 1])
        sig = np.where(mag > 0, np.sqrt(((s * ss) ** 2).sum(axis=1)) / np.maximum(mag, 1e-12), big)
    centre = legs.level_points.mean(axis=1)  # (L, 3) level centres
    mid = 0.5 * (fits.A + fits.B)
    c_mid = 0.5 * (centre[fits.panel] + centre[fits.panel + 1])
    out_dir = mid[:, :2] - c_mid[:, :2]
    out_dir /= np.maximum(np.linalg.norm(out_dir, axis=1), 1e-12)[:, None]
    length = np.linalg.norm(fits.B - fits.A, axis=1)
    z0 = lattice.offset[2]
    rows = []
    for p in range(len(fits.A)):
        ok = bool(np.isfinite(mag[p]))
        row = {"leg": int(fits.leg[p]), "panel": int(fits.panel[p]),
               "z_from_m": float(fits.A[p, 2] + z0), "z_to_m": float(fits.B[p, 2] + z0), "length_m": float(length[p]),
               "measured": ok, "points": int(fits.points[p])}
        if ok:
            horiz = bow[p, :2]
            sg = float(sig[p]) if np.isfinite(sig[p]) else 0.0
            row["significant"] = bool(mag[p] > max(3 * sg, BOW_NOISE_M))
            row.update({"bow_m": float(mag[p]), "bow_sigma_m": float(sig[p]) if np.isfinite(sig[p]) else None,
                        "bow_outward_m": float(horiz @ out_dir[p]),
                        "bow_azimuth_deg": float(azimuth_deg(*horiz)) if np.hypot(*horiz) > 0 else None,
                        "length_over_bow": float(length[p] / mag[p]) if mag[p] > 0 else None,
                        "rms_m": float(fits.rms[p]) if np.isfinite(fits.rms[p]) else None})
        rows.append(row)
    per_leg = []
    for i in range(legs.n_legs):
        mine = [r for r in rows if r["leg"] == i and r["measured"]]
        if mine:
            worst = max(mine, key=lambda r: r["bow_m"])
            per_leg.append({"leg": i, "max_bow_m": worst["bow_m"], "max_bow_sigma_m": worst["bow_sigma_m"],
                            "panel": worst["panel"], "length_over_bow": worst["length_over_bow"]})
        else:
            per_leg.append({"leg": i, "max_bow_m": None, "panel": None})
    return rows, per_leg
