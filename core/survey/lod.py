"""Level of detail of a survey after the U.S. GSA BIM Guide for 3D Imaging (Series 03).

==========  ===========  ==================  =====================
Level       tolerance    artefact size       typical use
==========  ===========  ==================  =====================
Level 1     ±51 mm       152 mm × 152 mm     master planning
Level 2     ±13 mm       25 mm × 25 mm       programme / design
Level 3     ±6 mm        13 mm × 13 mm       design, renovation
Level 4     ±3 mm        13 mm × 13 mm       historic documentation
==========  ===========  ==================  =====================

A survey *meets* a level when its error at 95 % confidence is within that
level's tolerance (the strictest such level is reported): a tolerance of
±13 mm is read as "95 % of the points within 13 mm", not "RMSE 13 mm" (with
equal errors on three axes, an RMSE of 13 mm leaves about a third of the
points beyond 13 mm).  :func:`judge_level` states the statistic it used:

* the 95 % radius of the 3-D normal error whose covariance is the check
  points' second moments (its principal axes need not be equal nor lie on
  x, y, z: a survey is usually worse in height): the radius ``r`` with
  ``P(|e| <= r) = 0.95`` for ``|e|^2 = sum l_i z_i^2`` (``l_i`` the
  eigenvalues, ``z_i`` standard normal), computed exactly by Imhof's
  integral (:func:`radius_95`).  With equal axes it is
  ``sqrt(chi2_3(0.95) / 3) = 1.6140`` x RMSE_3D; with one axis dominant it
  tends to 1.96 x that axis' RMSE (2.3 / 2.3 / 7.0 mm: 14.1 mm, where the
  equal-axes factor said 12.5 mm);
* the empirical 95th percentile of the 3-D errors, used as well from
  :data:`MIN_POINTS_PERCENTILE` points on; the larger of the two decides;

with its uncertainty: a 90 % interval of the radius from the chi-square
distribution of the variances (effective degrees of freedom
``n (sum l)^2 / sum l^2``).  A level is claimed only from at least
:data:`MIN_POINTS_LEVEL` check points (the NSSDA's minimum for a 95 %
statement, FGDC-STD-007.3-1998); from fewer the figure is given with its
interval and no level.  When the interval's upper end passes the level's
tolerance the text says the level is not shown with confidence.  The
lenient reading (RMSE against the tolerance) is given beside it.  It is *not
far from* the next stricter level when its RMSE exceeds that level's
tolerance by at most :data:`NEAR_FACTOR` − 1 = 25 % (``rmse <= 1.25 *
tolerance``), i.e. a modest improvement (more GCPs, better targets) would
reach it.  The RMSE compared is the 3-D (total) RMSE of the check points
unless the caller chooses another.  The artefact size is the smallest
feature the level requires to be recognisable; the cloud's point spacing
must resolve it (not checked here).
"""

from __future__ import annotations

import functools
import math

import numpy as np

#: (level, tolerance in metres, artefact side in metres), strictest first.
GSA_LEVELS = (
    (4, 0.003, 0.013),
    (3, 0.006, 0.013),
    (2, 0.013, 0.025),
    (1, 0.051, 0.152),
)

#: "Not far from" a level = RMSE at most this factor times its tolerance.
NEAR_FACTOR = 1.25

#: The 95 % radius of a 3-D error with equal axis variances, as a multiple of the 3-D RMSE:
#: sqrt(chi2.ppf(0.95, 3) / 3).
FACTOR_95_3D = 1.6140

#: From this many points on, the empirical 95th percentile is also used.
MIN_POINTS_PERCENTILE = 20

#: A level is claimed from this many check points or more (NSSDA, FGDC-STD-007.3-1998: at least 20 for a 95 %
#: accuracy statement).
MIN_POINTS_LEVEL = 20

#: The two-sided confidence of the interval given for the 95 % radius.
INTERVAL = 0.90


def _cdf_weighted_chi2(q: float, lam) -> float:
    """P(sum lam_i z_i^2 <= q) for three standard normal z_i: with z = rho w (rho ~ chi_3, w uniform on the
    sphere, independent) it is the sphere's mean of chi2_3.cdf(q / (w' diag(lam) w)), integrated by Gauss-Legendre
    in cos(theta) and evenly in the azimuth (smooth: converged to about 1e-12)."""
    from scipy.special import erf

    lam = np.zeros(3) + np.asarray(list(lam) + [0.0] * (3 - len(lam)), dtype=np.float64)[:3]
    if q <= 0:
        return 0.0
    w, wx, wy, wz = _sphere_nodes()
    s = lam[0] * wx + lam[1] * wy + lam[2] * wz
    t = np.where(s > 0, q / np.where(s > 0, s, 1.0), np.inf)
    with np.errstate(invalid="ignore", over="ignore"):  # chi2_3's cdf: erf(sqrt(t/2)) - sqrt(2t/pi) exp(-t/2)
        f = np.where(np.isfinite(t), erf(np.sqrt(t / 2)) - np.sqrt(2 * t / np.pi) * np.exp(-t / 2), 1.0)
    return float(np.clip((w * f).sum(), 0.0, 1.0))


_NODES_THETA, _NODES_PHI = 64, 128


@functools.lru_cache(maxsize=1)
def _sphere_nodes():
    """Quadrature of the unit sphere's mean: weights and the squared direction cosines of its nodes."""
    ct, w = np.polynomial.legendre.leggauss(_NODES_THETA)
    phi = (np.arange(_NODES_PHI) + 0.5) * (2 * np.pi / _NODES_PHI)
    st = np.sqrt(1 - ct * ct)[:, None]
    weights = np.broadcast_to(w[:, None] / (2 * _NODES_PHI), (_NODES_THETA, _NODES_PHI))
    return weights, (st * np.cos(phi)) ** 2, (st * np.sin(phi)) ** 2, np.broadcast_to((ct * ct)[:, None], weights.shape)


def radius_95(variances, p: float = 0.95) -> float:
    """The radius holding share ``p`` of a 3-D normal error of zero mean with principal ``variances`` (m^2)."""
    from scipy.optimize import brentq
    from scipy.stats import chi2

    lam = np.sort(np.clip(np.asarray(variances, dtype=np.float64).ravel(), 0.0, None))[::-1]
    top = float(lam[0]) if len(lam) else 0.0
    if top <= 0:
        return 0.0
    rel = lam / top
    if np.allclose(rel, rel[0]):
        return float(np.sqrt(top * chi2.ppf(p, int(np.sum(rel > 0)))))
    lo, hi = chi2.ppf(p, 1) * rel[0] * 0.5, chi2.ppf(p, len(rel)) * rel.sum() * 2.0
    q = brentq(lambda x: _cdf_weighted_chi2(x, rel) - p, lo, hi, xtol=1e-10)
    return float(np.sqrt(q * top))


def radius_interval(variances, n: int, confidence: float = INTERVAL) -> tuple[float, float, float]:
    """(low, high, effective degrees of freedom) of the 95 % radius estimated from ``n`` points: the variances'
    common scale from its chi-square distribution (Satterthwaite's degrees of freedom)."""
    from scipy.stats import chi2

    lam = np.clip(np.asarray(variances, dtype=np.float64).ravel(), 0.0, None)
    r = radius_95(lam)
    if n < 1 or r <= 0:
        return r, r, 0.0
    nu = n * lam.sum() ** 2 / max((lam ** 2).sum(), 1e-300)
    a = (1 - confidence) / 2
    return r * float(np.sqrt(nu / chi2.ppf(1 - a, nu))), r * float(np.sqrt(nu / chi2.ppf(a, nu))), float(nu)


def level_table() -> list[dict]:
    return [{"level": lv, "tolerance_mm": tol * 1000.0, "artefact_mm": f"{art * 1000:.0f} x {art * 1000:.0f}"}
            for lv, tol, art in GSA_LEVELS]


def classify_lod(rmse_m: float, what: str = "RMSE") -> dict:
    """Which GSA level an error (metres; ``what`` names the statistic) meets, and which stricter level it is not far from.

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
        text = f"{what} {mm:.1f} mm meets GSA Level {met[0]} (±{met[1] * 1000:.0f} mm)"
    else:
        text = f"{what} {mm:.1f} mm meets no GSA level (Level 1 needs ±51 mm)"
    if out["near_level"] is not None:
        text += f"; not far from Level {nxt[0]} (±{nxt[1] * 1000:.0f} mm, {out['near_excess_pct']:.0f} % over)"
    out["text"] = text
    return out


def judge_level(residuals_m, basis: str = "check points") -> dict:
    """The GSA level of 3-D residuals (n, 3) in metres, judged at 95 % confidence (see module docstring).

    Returns :func:`classify_lod` of the deciding 95 % value (no level from fewer than
    :data:`MIN_POINTS_LEVEL` points) plus ``statistic`` (which one decided), ``confidence`` 0.95,
    ``value_mm``, ``interval_mm`` (90 % interval of the radius), ``axes_mm`` (the error ellipsoid's
    principal RMSEs), ``rmse_mm``, ``radius_95_mm`` (from the ellipsoid), ``rmse_x_factor_mm`` (the
    equal-axes reading, for comparison), ``p95_mm`` (None under :data:`MIN_POINTS_PERCENTILE` points),
    ``share_beyond_tolerance``, ``lenient`` (:func:`classify_lod` of the RMSE), ``too_few`` and ``text``.
    """
    r = np.asarray(residuals_m, dtype=np.float64).reshape(-1, 3)
    n = len(r)
    if n == 0:
        out = classify_lod(float("nan"))
        out.update(statistic=None, confidence=0.95, value_mm=None, rmse_mm=None, rmse_x_factor_mm=None,
                   radius_95_mm=None, interval_mm=None, axes_mm=None, p95_mm=None, share_beyond_tolerance=None,
                   lenient=None, count=0, too_few=True)
        return out
    d = np.sqrt((r * r).sum(axis=1))
    rmse = float(np.sqrt((d * d).mean()))
    lam = np.clip(np.linalg.eigvalsh(r.T @ r / n), 0.0, None)[::-1]
    ellipsoid = radius_95(lam)
    lo, hi, nu = radius_interval(lam, n)
    by_factor = FACTOR_95_3D * rmse
    p95 = float(np.percentile(d, 95)) if n >= MIN_POINTS_PERCENTILE else None
    axes = ", ".join(f"{np.sqrt(v) * 1000:.1f}" for v in lam)
    if p95 is not None and p95 > ellipsoid:
        value, stat = p95, f"empirical 95th percentile of the 3-D error ({n} {basis})"
    else:
        value, stat = ellipsoid, (f"95 % radius of the error ellipsoid, axes {axes} mm ({n} {basis}; "
                                  f"90 % interval {lo * 1000:.1f}-{hi * 1000:.1f} mm)")
    out = classify_lod(value, what="95 % 3-D error")
    lenient = classify_lod(rmse, what="RMSE")
    too_few = n < MIN_POINTS_LEVEL
    tol = out["tolerance_mm"] if out["tolerance_mm"] else GSA_LEVELS[-1][1] * 1000.0
    beyond = float((d * 1000.0 > tol).mean())
    tol_l = lenient["tolerance_mm"] if lenient["tolerance_mm"] else tol
    beyond_l = float((d * 1000.0 > tol_l).mean())
    would = out["level"]
    out.update(statistic=stat, confidence=0.95, value_mm=value * 1000.0, rmse_mm=rmse * 1000.0,
               radius_95_mm=ellipsoid * 1000.0, interval_mm=[lo * 1000.0, hi * 1000.0],
               axes_mm=[float(np.sqrt(v) * 1000) for v in lam], rmse_x_factor_mm=by_factor * 1000.0,
               p95_mm=None if p95 is None else p95 * 1000.0, share_beyond_tolerance=beyond, lenient=lenient,
               count=n, too_few=too_few, dof=nu)
    if too_few:
        lv = f"Level {would}" if would else "no level"
        out.update(level=None, near_level=None, tolerance_mm=None, artefact_mm=None, near_excess_pct=None,
                   would_be_level=would)
        out["text"] = (f"no level claimed: {n} {basis} (a level at 95 % needs at least {MIN_POINTS_LEVEL}, NSSDA); "
                       f"their 95 % 3-D error is {value * 1000:.1f} mm (90 % interval {lo * 1000:.1f}-"
                       f"{hi * 1000:.1f} mm), which would be {lv} [{stat}]")
        return out
    text = out["text"] + f" [{stat}]"
    if would and hi * 1000.0 > out["tolerance_mm"]:
        text += (f"; not shown with confidence: the interval reaches {hi * 1000:.1f} mm, over the "
                 f"±{out['tolerance_mm']:.0f} mm tolerance")
    if lenient["level"] != out["level"]:
        lv = f"Level {lenient['level']}" if lenient["level"] else "no level"
        text += (f"; the lenient reading (RMSE {rmse * 1000:.1f} mm against the tolerance) would claim {lv}, "
                 f"with {beyond_l * 100:.0f} % of the points beyond ±{tol_l:.0f} mm")
    out["text"] = text
    return out
