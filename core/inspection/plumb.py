"""Plumb and twist of every level, with their uncertainty and the standard's limits.

* **Leg position at a level**: where the centrelines fitted in the cloud
  (:mod:`.panels`) of the panels below and above meet the level (their
  inverse-variance mean; a panel whose bow is not significant gives the ends
  of its straight fit, which are more precise).  A leg whose panels measure
  nothing there (too few points along it) has no position: the level is not
  measured (``not_measured``), never filled in from the lattice.  Without a
  cloud the positions are the lattice's own (``model``: no uncertainty, not
  a measurement), none when the lattice infers members of a leg (:func:`inferred_legs`: how many of each leg's).
* **Level centre**: the mean of the legs' positions, at levels where every
  leg is measured.  The vertical is the cloud's z axis.  The base is the
  lowest measured level (warnings when it is not the legs' foot, or the top
  measured not their top).
* **Plumb offset** of a level: its centre's horizontal offset from the base
  centre (magnitude and azimuth from north = +y), against ``height / 400``.
* **Twist** of a level: the mean rotation about the vertical of its faces'
  directions (leg ``i`` to leg ``i + 1``, in plan) from the base's faces,
  counter-clockwise seen from above positive; against 0.5 degree per 10 ft
  (from the base and from the level below) and 5 degrees overall.
* **Uncertainty** (one standard error): each leg position's error is the
  larger of the fit's standard error (cloud) and the legs' own scatter (the
  robust spread of each level point about the straight line through its
  neighbours on the leg, corrected for the neighbours' own error); a level
  centre's error is that over the square root of the number of legs, a
  twist's from the faces' lengths, plus the spread of the faces' rotations.

A status ``borderline`` means the value lies within two standard errors of
its limit; a level with a plumb error over :data:`MAX_OFFSET_SIGMA_M` or a
twist error over :data:`MAX_TWIST_SIGMA_DEG` is flagged ``precise: False``
(the summary's top is the highest precise level).
"""

from __future__ import annotations

import numpy as np

from .legs import TowerLegs
from .limits import FOOT_M, Limits
from .panels import PanelFits

_MAD = 1.4826
#: a level whose plumb offset or twist has a larger standard error than these is flagged imprecise (the summary's
#: top is the highest precise level)
MAX_OFFSET_SIGMA_M = 0.02
MAX_TWIST_SIGMA_DEG = 0.5


def _wrap_deg(a):
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


def azimuth_deg(dx, dy):
    """Azimuth from north (+y), clockwise, 0..360 degrees."""
    return np.degrees(np.arctan2(dx, dy)) % 360.0


def _consistency_sigma(pos: np.ndarray) -> np.ndarray:
    """Per leg: the robust scatter of its level points about their neighbours' chord (NaN with < 3 inner levels)."""
    L, n = pos.shape[:2]
    out = np.full(n, np.nan)
    if L < 5:
        return out
    z = pos[:, :, 2]
    w = (z[2:] - z[1:-1]) / np.maximum(z[2:] - z[:-2], 1e-12)  # weight of the point below
    pred = pos[:-2] * w[..., None] + pos[2:] * (1 - w[..., None])
    r = (pos[1:-1] - pred)[..., :2]  # horizontal deviation
    gain = np.sqrt(1 + w ** 2 + (1 - w) ** 2)  # the deviation carries the neighbours' errors too
    for i in range(n):
        out[i] = _MAD * np.median(np.abs(r[:, i] / gain[:, i, None]))
    return out


def leg_positions(lattice, legs: TowerLegs, fits: PanelFits | None):
    """(positions (L, n, 3), standard error (L, n), measured (L, n), source) of every leg at every level.

    From the cloud's panel fits where a panel below or above the level has points along the leg
    (``measured``); elsewhere the level point of the lattice (NaN error, not measured).  Without cloud fits
    every position is the lattice's own (``measured`` all False: the model's geometry)."""
    pos = np.array(legs.level_points, dtype=np.float64)
    L, n = pos.shape[:2]
    stat = np.full((L, n), np.nan)
    measured = np.zeros((L, n), dtype=bool)
    source = "lattice nodes (the model's geometry, not measured)"
    if fits is not None and fits.source == "cloud":
        start, end, s0, s1 = fits.level_points()
        acc = np.zeros((L, n, 3))
        wsum = np.zeros((L, n))
        for lev, pts, sg in ((fits.panel, start, s0), (fits.panel + 1, end, s1)):
            ok = np.isfinite(sg) & (sg > 0) & np.all(np.isfinite(pts), axis=1)
            wt = np.where(ok, 1.0 / np.where(ok, sg, 1.0) ** 2, 0.0)
            np.add.at(acc, (lev, fits.leg), np.where(ok[:, None], pts, 0.0) * wt[:, None])
            np.add.at(wsum, (lev, fits.leg), wt)
        measured = wsum > 0
        pos[measured] = acc[measured] / wsum[measured][:, None]
        stat[measured] = 1.0 / np.sqrt(wsum[measured])
        source = "cloud (leg centrelines fitted panel by panel)"
    complete = measured.all(axis=1) if fits is not None and fits.source == "cloud" else np.ones(L, dtype=bool)
    cons = np.full(n, np.nan)
    if complete.sum() >= 5:
        cons = _consistency_sigma(pos[complete])
    sig = np.where(measured, np.fmax(stat, np.broadcast_to(cons, (L, n))), np.nan)
    return pos, sig, measured, source


def _status(value: float, limit: float, sigma: float) -> str:
    if not np.isfinite(value):
        return "not measured"
    s = sigma if np.isfinite(sigma) else 0.0
    if abs(value) > limit:
        return "borderline" if abs(value) - 2 * s <= limit else "outside"
    return "borderline" if abs(value) + 2 * s > limit else "within"


def inferred_legs(lattice, legs: TowerLegs) -> dict:
    """Legs with members the lattice itself marks as not measured (``edge_attrs["origin"]`` other than
    "measured"), and legs it lacks (completed from the others, :mod:`.legs`): leg index -> the reasons, the
    first saying how many of the leg's members are inferred ("9 of 22 members inferred: template,
    unsupported"): a leg the points show in part is not an inferred leg."""
    out = {i: ["the lattice has no such leg: completed from the other three"] for i in legs.completed}
    origin = (lattice.edge_attrs or {}).get("origin")
    if origin is None:
        return out
    for i, eids in enumerate(legs.leg_edges):
        mine = [str(origin[k]) for k in eids]
        inferred = [o for o in mine if o not in ("measured", "")]
        if inferred:
            counts = {o: inferred.count(o) for o in sorted(set(inferred))}
            many = "all" if len(inferred) == len(mine) else f"{len(inferred)} of"
            out[i] = [f"{many} {len(mine)} member{'s' if len(mine) != 1 else ''} inferred: " +
                      ", ".join(f"{n} {o}" for o, n in counts.items())]
    return out


def inferred_legs_words(inferred: dict) -> str:
    """``inferred`` (:func:`inferred_legs`) in words: "leg 0: 9 of 22 members inferred: 9 template; leg 2: ..."."""
    return "; ".join(f"leg {i}: {', '.join(v)}" for i, v in inferred.items())


def _levels_table(lattice, pos, sig, limits: Limits, with_sigma: bool) -> tuple[list[dict], np.ndarray, np.ndarray]:
    """The per-level rows of plumb and twist for leg positions ``pos`` (L, n, 3) with errors ``sig``."""
    L, n = pos.shape[:2]
    centre = pos.mean(axis=1)
    if with_sigma:
        sig_c = np.sqrt(np.sum(sig ** 2, axis=1)) / n
    else:
        sig_c = np.full(L, np.nan)
        sig = np.full((L, n), np.nan)
    face = np.roll(pos, -1, axis=1)[..., :2] - pos[..., :2]  # (L, n, 2): leg i -> leg i+1
    flen = np.linalg.norm(face, axis=2)
    fang = np.degrees(np.arctan2(face[..., 1], face[..., 0]))
    d_ang = _wrap_deg(fang - fang[:1])
    twist = d_ang.mean(axis=1)
    fsig = np.degrees(np.sqrt(sig ** 2 + np.roll(sig, -1, axis=1) ** 2) / np.maximum(flen, 1e-9))  # per face, level
    fsig_rel = np.sqrt(fsig ** 2 + fsig[:1] ** 2)
    spread = d_ang.std(axis=1, ddof=1) / np.sqrt(n)
    twist_sig = np.sqrt(np.sum(fsig_rel ** 2, axis=1) / n ** 2 + spread ** 2)
    base = centre[0]
    rows = []

    def num(v):
        return float(v) if np.isfinite(v) else None

    for l in range(L):
        off = centre[l, :2] - base[:2]
        h = float(centre[l, 2] - base[2])
        mag = float(np.hypot(*off))
        s_off = float(np.hypot(sig_c[l], sig_c[0])) if l else 0.0
        lim = limits.plumb_limit(h)
        tw = float(twist[l])
        ts = float(twist_sig[l]) if l else 0.0
        tlim = limits.twist_limit(h)
        row = {"level": l, "height_m": h, "z_m": float(centre[l, 2] + lattice.offset[2]),
               "centre_x": float(centre[l, 0] + lattice.offset[0]), "centre_y": float(centre[l, 1] + lattice.offset[1]),
               "offset_x_m": float(off[0]), "offset_y_m": float(off[1]), "offset_m": mag, "offset_sigma_m": num(s_off),
               "offset_azimuth_deg": float(azimuth_deg(off[0], off[1])) if mag > 0 else None,
               "plumb_limit_m": lim, "plumb_status": _status(mag, lim, s_off) if l else "base",
               "twist_deg": tw, "twist_sigma_deg": num(ts), "twist_limit_deg": tlim,
               "twist_status": _status(tw, tlim, ts) if l else "base"}
        if l:
            dh = float(centre[l, 2] - centre[l - 1, 2])
            dtw = tw - float(twist[l - 1])
            dlim = limits.twist_limit(dh)
            row.update({"twist_from_below_deg": dtw, "twist_from_below_limit_deg": dlim,
                        "twist_from_below_status": _status(dtw, dlim, float(np.hypot(twist_sig[l], twist_sig[l - 1])))})
            row["status"] = _worst(row["plumb_status"], row["twist_status"], row["twist_from_below_status"])
        else:
            row["status"] = "base"
        rows.append(row)
    return rows, centre, sig_c


def _gap_text(legs_missing, z_lo: float, z_hi: float) -> str:
    names = ", ".join(str(i) for i in legs_missing)
    return f"leg{'s' if len(legs_missing) != 1 else ''} {names} {'have' if len(legs_missing) != 1 else 'has'} no " \
           f"points along {'them' if len(legs_missing) != 1 else 'it'} from {z_lo:.2f} to {z_hi:.2f} m"


def measure_levels(lattice, legs: TowerLegs, fits: PanelFits | None, limits: Limits) -> dict:
    """The plumb and twist section of the inspection (see the module doc).

    From the cloud: only levels where the points show every leg are measured (``levels``; the base is the
    lowest of them); the others are listed in ``not_measured`` with the legs the points do not show, and
    ``warnings`` say when the base or the top measured is not the legs' foot or top.  Without the cloud: no
    measurement (``measured`` False), the lattice's own figures under ``model`` (no uncertainty: they are
    the model's geometry), unless the lattice marks legs as inferred (then none at all)."""
    if not legs.ok:
        return {"measured": False, "reason": f"plumb and twist cannot be measured: {legs.reason}"}
    pos, sig, measured, source = leg_positions(lattice, legs, fits)
    L, n = pos.shape[:2]
    inferred = inferred_legs(lattice, legs)
    z0 = float(lattice.offset[2])
    zl = pos[:, :, 2].mean(axis=1) + z0
    from_cloud = fits is not None and fits.source == "cloud"
    out = {"legs": n, "leg_positions_from": source, "inferred_legs": {str(k): v for k, v in inferred.items()},
           "vertical": "the cloud's z axis (a cloud that is not levelled gives a false plumb)", "warnings": []}
    if not from_cloud:
        if inferred:
            out.update(measured=False, reason="plumb and twist cannot be measured: the lattice infers members of "
                                              f"its legs ({inferred_legs_words(inferred)}) and no cloud was given "
                                              "to measure them")
            return out
        rows, centre, _ = _levels_table(lattice, pos, sig, limits, with_sigma=False)
        out.update(measured=False,
                   reason="plumb and twist not measured: no cloud was given (--cloud CLOUD); the lattice's own "
                          f"geometry puts its top level {100 * rows[-1]['offset_m']:.1f} cm off the base's vertical "
                          f"and turned {rows[-1]['twist_deg']:+.2f} deg: figures of the model, not measurements, "
                          "with no uncertainty",
                   model={"levels": rows, "top": _top_summary(rows), "lean": _lean(centre, np.full(L, np.nan))})
        return out
    complete = measured.all(axis=1)
    missing = []
    for l in np.flatnonzero(~complete):
        legs_missing = [int(j) for j in np.flatnonzero(~measured[l])]
        missing.append({"level_z_m": float(zl[l]), "legs_without_points": legs_missing,
                        "inferred_by_the_lattice": [j for j in legs_missing if j in inferred]})
    out["not_measured"] = missing
    if complete.sum() < 2:
        from .panels import LEG_RADIUS_M, MIN_FIT_COVER, MIN_FIT_POINTS

        gaps = sorted({j for m in missing for j in m["legs_without_points"]})
        most = int(fits.straight.points.max()) if fits.straight is not None and len(fits.straight.points) else 0
        out.update(measured=False,
                   reason=f"plumb and twist cannot be measured: the points show every leg at {int(complete.sum())} "
                          f"of {L} levels (at least 2 are needed); leg{'s' if len(gaps) != 1 else ''} "
                          f"{', '.join(map(str, gaps))} {'have' if len(gaps) != 1 else 'has'} no points along "
                          f"{'them' if len(gaps) != 1 else 'it'} at the others (at most {most} points between the "
                          f"joints of a leg panel within {LEG_RADIUS_M:g} m of it; a leg's centreline needs "
                          f"{MIN_FIT_POINTS} along {100 * MIN_FIT_COVER:.0f} % of the panel)" +
                          (f"; of the lattice's legs, {inferred_legs_words(inferred)}" if inferred else ""))
        return out
    idx = np.flatnonzero(complete)
    rows, centre, sig_c = _levels_table(lattice, pos[idx], sig[idx], limits, with_sigma=True)
    for r, l in zip(rows, idx):
        r["level_index"] = int(l)
    warnings = out["warnings"]
    if idx[0] > 0:
        below = sorted({j for m in missing if m["level_z_m"] < zl[idx[0]] for j in m["legs_without_points"]})
        warnings.append(f"the base is measured at {zl[idx[0]]:.2f} m, {zl[idx[0]] - zl[0]:.2f} m above the legs' "
                        f"foot at {zl[0]:.2f} m: {_gap_text(below, zl[0], zl[idx[0]])}; plumb and twist are taken "
                        f"from there up")
    if idx[-1] < L - 1:
        above = sorted({j for m in missing if m["level_z_m"] > zl[idx[-1]] for j in m["legs_without_points"]})
        warnings.append(f"the top level measured is at {zl[idx[-1]]:.2f} m, {zl[-1] - zl[idx[-1]]:.2f} m below the "
                        f"legs' top at {zl[-1]:.2f} m: {_gap_text(above, zl[idx[-1]], zl[-1])}")
    inner = [m for m in missing if zl[idx[0]] < m["level_z_m"] < zl[idx[-1]]]
    if inner:
        warnings.append(f"{len(inner)} level{'s' if len(inner) != 1 else ''} between the base and the top "
                        f"{'are' if len(inner) != 1 else 'is'} not measured (a leg without points there): "
                        + ", ".join(f"{m['level_z_m']:.2f} m" for m in inner))
    need = max(n - 1, 2)  # legs a level needs (legs.py); the heights that many legs reach up and down to
    feet = sorted(float(lattice.nodes[nid, 2].min()) for nid in legs.legs if len(nid))
    tops = sorted(float(lattice.nodes[nid, 2].max()) for nid in legs.legs if len(nid))
    if len(feet) >= need:
        lo, hi = feet[need - 1] + z0, tops[len(tops) - need] + z0
        gap_m = max(1.0, 0.05 * (hi - lo))
        if zl[idx[0]] - lo > gap_m and idx[0] == 0:
            warnings.append(f"the base level is at {zl[idx[0]]:.2f} m but {need} of the lattice's legs reach down to "
                            f"{lo:.2f} m: between, fewer than {need} legs have panel points")
        if hi - zl[idx[-1]] > gap_m and idx[-1] == L - 1:
            warnings.append(f"the top level measured is at {zl[idx[-1]]:.2f} m but {need} of the lattice's legs "
                            f"reach {hi:.2f} m: between, fewer than {need} legs have panel points (legs the clean "
                            "lattice lost); plumb and twist stop there")
    vague = []
    for r in rows[1:]:
        r["precise"] = bool((r["offset_sigma_m"] or 0) <= MAX_OFFSET_SIGMA_M
                            and (r["twist_sigma_deg"] or 0) <= MAX_TWIST_SIGMA_DEG)
        if not r["precise"]:
            vague.append(r)
    rows[0]["precise"] = True
    if vague:
        warnings.append(f"{len(vague)} level{'s' if len(vague) != 1 else ''} measured imprecisely (plumb σ over "
                        f"{100 * MAX_OFFSET_SIGMA_M:g} cm or twist σ over {MAX_TWIST_SIGMA_DEG:g}°: the points there "
                        "disagree): " + ", ".join(f"{r['z_m']:.2f} m ({100 * r['offset_sigma_m']:.1f} cm, "
                                                   f"{r['twist_sigma_deg']:.2f}°)" for r in vague))
    top = next((r for r in reversed(rows) if r["precise"]), rows[-1])
    out.update(measured=True, levels=rows, lean=_lean(centre, sig_c), top=_top_summary([top]),
               leg_sigma_m=[float(v) if np.isfinite(v) else None for v in np.nanmedian(sig[idx], axis=0)])
    return out


_ORDER = ("within", "base", "borderline", "outside", "not measured")


def _worst(*states):
    return max(states, key=lambda s: _ORDER.index(s) if s in _ORDER else 0)


def _lean(centre: np.ndarray, sig_c: np.ndarray) -> dict:
    """The straight lean that best fits the level centres' offsets (through the base centre)."""
    h = centre[:, 2] - centre[0, 2]
    off = centre[:, :2] - centre[0, :2]
    hh = float((h * h).sum())
    if hh <= 0:
        return {}
    k = (h[:, None] * off).sum(axis=0) / hh
    res = off - h[:, None] * k
    dof = 2 * (len(h) - 1) - 2
    if dof >= 1:
        s = float(np.sqrt((res * res).sum() / dof / hh))
    else:  # one level above the base: the line passes through it, no residual to judge it by -- its centres' errors
        s_off = np.sqrt(np.asarray(sig_c[1:], dtype=float) ** 2 + float(sig_c[0]) ** 2)
        s = float(np.sqrt((h[1:] ** 2 * s_off ** 2).sum()) / hh) if np.all(np.isfinite(s_off)) else float("nan")
    return {"tilt_deg": float(np.degrees(np.arctan(np.hypot(*k)))),
            "tilt_sigma_deg": float(np.degrees(s)) if np.isfinite(s) else None,
            "towards_azimuth_deg": float(azimuth_deg(*k)), "offset_per_m": [float(k[0]), float(k[1])]}


def _top_summary(rows: list[dict]) -> dict:
    top = rows[-1]
    return {k: top[k] for k in ("level", "height_m", "offset_m", "offset_sigma_m", "offset_azimuth_deg",
                                "plumb_limit_m", "plumb_status", "twist_deg", "twist_sigma_deg", "twist_status")}


def twist_per_10ft(rows: list[dict]) -> list[float]:
    """Twist from the level below per 10 ft of height, per level above the base."""
    return [r["twist_from_below_deg"] * 10 * FOOT_M / max(r["height_m"] - p["height_m"], 1e-9)
            for p, r in zip(rows[:-1], rows[1:])]
