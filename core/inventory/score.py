"""An inventory against a truth: matched items, recall and precision per type, the measurement errors.

:func:`match` pairs each true appliance with the nearest found one of the
same type whose RAD centre lies within ``max(0.3 m, 0.4 x its length)``
(greedily, nearest pairs first); :func:`score_inventory` counts per type and
gives, over the pairs, the RAD centre error (3-D distance), the azimuth and
tilt errors (degrees, for types with a boresight) and the size errors
(relative: the length and width of panels and radio units, a dish's
diameter, an omni's length; depth apart).
"""

from __future__ import annotations

import numpy as np

from .record import APPLIANCE_TYPES

#: the dimensions whose relative error is the "size" error, per type (indices into length, width, depth)
SIZE_DIMS = {"panel": (0, 1), "rru": (0, 1), "dish": (0,), "omni": (0,), "other": (0,)}


def _ang(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def match(truth: list, found: list) -> list[tuple[int, int]]:
    """(truth index, found index) pairs (see the module doc)."""
    cand = []
    for i, t in enumerate(truth):
        reach = max(0.3, 0.4 * t.length_m)
        for j, f in enumerate(found):
            if f.type != t.type:
                continue
            d = float(np.linalg.norm(np.subtract(f.centre, t.centre)))
            if d <= reach:
                cand.append((d, i, j))
    cand.sort()
    used_t, used_f, pairs = set(), set(), []
    for d, i, j in cand:
        if i in used_t or j in used_f:
            continue
        used_t.add(i)
        used_f.add(j)
        pairs.append((i, j))
    return pairs


def score_inventory(truth: list, found: list) -> dict:
    """Per type: counts, recall, precision, and the errors over the matched pairs (see the module doc)."""
    pairs = match(truth, found)
    out = {}
    for kind in APPLIANCE_TYPES:
        t_idx = [i for i, t in enumerate(truth) if t.type == kind]
        f_idx = [j for j, f in enumerate(found) if f.type == kind]
        if not t_idx and not f_idx:
            continue
        pp = [(i, j) for i, j in pairs if truth[i].type == kind]
        row = {"true": len(t_idx), "found": len(f_idx), "matched": len(pp),
               "recall": len(pp) / len(t_idx) if t_idx else None,
               "precision": len(pp) / len(f_idx) if f_idx else None}
        centre, az, tilt, size, depth = [], [], [], [], []
        for i, j in pp:
            t, f = truth[i], found[j]
            centre.append(float(np.linalg.norm(np.subtract(f.centre, t.centre))))
            if t.boresight is not None and f.boresight is not None and kind in ("panel", "dish", "rru"):
                az.append(_ang(f.azimuth_deg, t.azimuth_deg))
                tilt.append(abs(f.tilt_deg - t.tilt_deg))
            ts, fs = np.array(t.size), np.array(f.size)
            size.append(float(np.max(np.abs(fs[list(SIZE_DIMS[kind])] / ts[list(SIZE_DIMS[kind])] - 1))))
            if kind in ("panel", "rru", "dish"):
                depth.append(float(abs(fs[2] / ts[2] - 1)))
        for name, v in (("centre_m", centre), ("azimuth_deg", az), ("tilt_deg", tilt), ("size_rel", size),
                        ("depth_rel", depth)):
            row[f"{name}_max"] = float(np.max(v)) if v else None
            row[f"{name}_p95"] = float(np.percentile(v, 95)) if v else None
            row[f"{name}_median"] = float(np.median(v)) if v else None
        out[kind] = row
    out["_unmatched_truth"] = [truth[i].id for i in range(len(truth)) if i not in {a for a, _ in pairs}]
    out["_unmatched_found"] = [j for j in range(len(found)) if j not in {b for _, b in pairs}]
    return out
