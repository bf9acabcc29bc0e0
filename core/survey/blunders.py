"""Robust similarity fit: the mirror test, a consensus step and a statistical blunder test.

Order of the work in :func:`fit_robust`:

1. **Mirror test**, before anything is rejected.  The best proper fit
   (rotation) and the best improper one (rotation + reflection) of all the
   GCPs are compared by their median residual; when the improper one is
   four times better the points are a mirror image and the fit is refused
   with a message naming the cloud axis whose negation (or the pair of axes
   whose swap) fits with the smallest rotation.  A rejection loop would
   otherwise throw out good points until three remain (three points always
   fit some rotation).
2. **Consensus** (minimal-sample RANSAC).  Every triple of GCPs (all of them
   up to :data:`MAX_SAMPLES`, else that many drawn with a fixed seed) gives a
   similarity; each proposes the candidate sets of its ``m`` closest points,
   for ``m`` from ``n - cap`` to ``n``.  Unlike a leave-one-out residual, a
   triple of good points is not pulled by the blunder, so the right set is
   among the candidates even with four or five GCPs.
3. **Test** (data snooping, sigma0-relative).  A candidate set is *consistent*
   when every point in it passes the externally studentized 3-D outlier test
   (:func:`.adjustment.point_tests`) and every point left out fails its
   prediction test, at the per-point level ``alpha / n`` (Bonferroni: the
   chance that a blunder-free set of GCPs loses a point is about ``alpha``),
   and when a point to be left out also misses by more than ``min_blunder``
   metres (a floor against rejecting millimetres when sigma0 is tiny).  The
   largest consistent set wins (ties: the smallest sum of squares).
4. **Cap.**  At most ``max(1, floor(max_reject * n))`` GCPs are rejected (none
   below 4).  When no consistent set respects the cap, the most consistent
   set at the cap is used and a warning says the cap was reached.

The final transform is the plain least-squares fit of the kept points, with
its :class:`.adjustment.ErrorBudget`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from ..errors import ParameterError, TowerSkelError
from .adjustment import GEOMETRY_REFUSE, ErrorBudget, _quad, design, error_budget, point_tests
from .similarity import Similarity, fit_similarity

#: Triples tried exhaustively up to this many, else this many drawn (fixed seed).
MAX_SAMPLES = 2000
#: Hypotheses kept for proposing candidate sets when there are many.
TOP_HYPOTHESES = 60
#: Default family-wise significance of the blunder test.
ALPHA = 0.1
#: Default cap on the share of GCPs rejected.
MAX_REJECT = 0.25
#: The improper fit must be this many times better (median residual) to call the points a mirror.
MIRROR_RATIO = 4.0

_FLIPS = (("X negated", np.diag([-1.0, 1.0, 1.0])), ("Y negated", np.diag([1.0, -1.0, 1.0])),
          ("Z negated", np.diag([1.0, 1.0, -1.0])),
          ("X and Y swapped", np.array([[0.0, 1, 0], [1, 0, 0], [0, 0, 1]])),
          ("Y and Z swapped", np.array([[1.0, 0, 0], [0, 0, 1], [0, 1, 0]])),
          ("X and Z swapped", np.array([[0.0, 0, 1], [0, 1, 0], [1, 0, 0]])))


@dataclass
class GeorefResult:
    """A robust similarity fit and the book-keeping a surveyor wants to see."""

    transform: Similarity
    used: np.ndarray  # (N,) bool over the GCPs given: used in the final fit
    excluded: list[dict]  # [{"id", "row", "loo_residual_m", "statistic", "p_value", ...}], worst first
    residuals: np.ndarray  # (N, 3) transformed measured - surveyed, all GCPs given
    loo_residuals: np.ndarray  # (N,) norm of each GCP's discrepancy from the fit of the others
    threshold: float | None  # min_blunder floor (m); None: nothing rejected
    warnings: list[str] = field(default_factory=list)
    budget: ErrorBudget | None = None
    tests: dict | None = None  # point_tests of the final fit over all GCPs
    alpha: float = ALPHA
    max_reject: float = MAX_REJECT
    cap: int = 0
    consensus: dict = field(default_factory=dict)


# ----------------------------------------------------------------- batched fits
def batched_fit(src: np.ndarray, dst: np.ndarray, masks: np.ndarray, fix_scale: float | None = None) -> dict:
    """Least-squares similarities of the point subsets ``masks`` (k, n) at once (Umeyama, vectorized)."""
    w = np.asarray(masks, dtype=np.float64)
    m = w.sum(axis=1)
    cs = (w @ src) / m[:, None]
    cd = (w @ dst) / m[:, None]
    a = src[None] - cs[:, None]
    b = dst[None] - cd[:, None]
    cov = np.einsum("kn,kni,knj->kij", w, b, a)
    u, sv, vt = np.linalg.svd(cov)
    d = np.sign(np.linalg.det(u) * np.linalg.det(vt))
    d[d == 0] = 1.0
    r = np.einsum("kij,kj,kjl->kil", u, np.stack([np.ones_like(d), np.ones_like(d), d], 1), vt)
    if fix_scale is not None:
        s = np.full(len(w), float(fix_scale))
    else:
        var = np.einsum("kn,kni,kni->k", w, a, a)
        s = (sv[:, 0] + sv[:, 1] + d * sv[:, 2]) / var
    lever = s[:, None, None] * np.einsum("kij,knj->kni", r, a)
    v = lever + cd[:, None] - dst[None]
    return {"rotation": r, "scale": s, "src_centre": cs, "dst_centre": cd, "lever": lever, "v": v, "m": m}


def batched_tests(fit: dict, masks: np.ndarray, fix_scale: bool, sigma: float | None) -> dict:
    """The per-point tests of :func:`.adjustment.point_tests` for every subset fit of :func:`batched_fit`."""
    from scipy.stats import chi2, f as fdist

    used = np.asarray(masks, dtype=bool)
    w = used.astype(np.float64)
    a = design(fit["lever"].reshape(-1, 3)).reshape(used.shape + (3, 7))
    nm = np.einsum("kn,knai,knaj->kij", w, a, a)
    if fix_scale:
        nm[:, 6, :] = 0.0
        nm[:, :, 6] = 0.0
        nm[:, 6, 6] = 1.0
    ninv = np.linalg.inv(nm)
    if fix_scale:
        ninv[:, 6, :] = 0.0
        ninv[:, :, 6] = 0.0
    h = np.einsum("knai,kij,knbj->knab", a, ninv, a)
    eye = np.eye(3)
    q = np.where(used[..., None, None], eye - h, eye + h)
    v = fit["v"]
    quad, rank, back = _quad(q, v)
    omega = np.einsum("kn,kni,kni->k", w, v, v)
    r = 3 * fit["m"] - (6 if fix_scale else 7)
    rank1 = np.maximum(rank, 1)
    p = np.full(used.shape, np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        if sigma:
            p = chi2.sf(quad / sigma ** 2, rank1)
        else:
            rest = r[:, None] - rank
            s2_in = (omega[:, None] - quad) / rest
            f_in = (quad / rank1) / s2_in
            ok_in = used & (rest >= 1) & (rank >= 1) & (s2_in > 0)
            f_out = (quad / rank1) / (omega[:, None] / r[:, None])
            ok_out = ~used & (r[:, None] >= 1) & (omega[:, None] > 0)
            p = np.where(ok_in, fdist.sf(np.where(ok_in, f_in, 0.0), rank1, np.where(ok_in, rest, 1)), p)
            p = np.where(ok_out, fdist.sf(np.where(ok_out, f_out, 0.0), rank1, np.where(r[:, None] >= 1, r[:, None], 1)), p)
    loo = np.where(used[..., None], back, v)
    return {"p": p, "loo": np.sqrt((loo * loo).sum(-1)), "omega": omega, "dof": r}


# ----------------------------------------------------------------- mirror
def _improper_median(src: np.ndarray, dst: np.ndarray) -> tuple[float, float]:
    """Median residual of the best proper and of the best improper (mirroring) orthogonal fit."""
    a = src - src.mean(axis=0)
    b = dst - dst.mean(axis=0)
    u, sv, vt = np.linalg.svd(b.T @ a)
    det = np.sign(np.linalg.det(u) * np.linalg.det(vt)) or 1.0
    var = float((a * a).sum())
    out = []
    for sign in (det, -det):  # diag(1, 1, sign) gives det(R) = det * sign: proper for sign = det
        d = np.array([1.0, 1.0, sign])
        r = (u * d) @ vt
        s = float((sv * d).sum() / var)
        res = s * a @ r.T - b
        out.append(float(np.median(np.sqrt((res * res).sum(axis=1)))))
    return out[0], out[1]


def mirror_test(src: np.ndarray, dst: np.ndarray, ids=None) -> dict | None:
    """``None``, or what explains a mirror image: ``{"axis", "median_m", "proper_median_m", "rotation_deg"}``."""
    if len(src) < 4:
        return None
    proper, improper = _improper_median(src, dst)
    if not (improper * MIRROR_RATIO < proper):
        return None
    best = None
    for name, flip in _FLIPS:
        t = fit_similarity(src @ flip.T, dst)
        angle = t.rotation_angle_axis()[0]
        if best is None or angle < best["rotation_deg"] - 1e-9:
            best = {"axis": name, "rotation_deg": angle, "median_m": improper, "proper_median_m": proper}
    return best


def mirror_message(m: dict, n: int) -> str:
    return (f"the measured points are a mirror image of the surveyed ones: with the cloud's {m['axis']} all {n} "
            f"GCPs fit (median residual {m['median_m'] * 100:.2f} cm, then a rotation of {m['rotation_deg']:.1f}°), "
            f"while the best rotation misses by {m['proper_median_m']:.3g} m (median); no rotation fits a mirror "
            "image and nothing was rejected: flip that axis of the cloud (or fix the survey's axis order, e.g. "
            "E/N swapped) and solve again")


# ----------------------------------------------------------------- consensus
def _triples(n: int, rng) -> np.ndarray:
    total = math.comb(n, 3)
    if total <= MAX_SAMPLES:
        return np.array(list(combinations(range(n), 3)), dtype=np.int64)
    draws = np.array([rng.choice(n, 3, replace=False) for _ in range(MAX_SAMPLES)])
    return np.unique(np.sort(draws, axis=1), axis=0)


def _well_shaped(src: np.ndarray, tri: np.ndarray) -> np.ndarray:
    p = src[tri]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area2 = np.linalg.norm(np.cross(e1, e2), axis=1)
    edge = np.max([np.linalg.norm(e1, axis=1), np.linalg.norm(e2, axis=1),
                   np.linalg.norm(p[:, 2] - p[:, 1], axis=1)], axis=0)
    return area2 > 1e-3 * edge * edge


def reject_cap(n: int, max_reject: float) -> int:
    """How many of ``n`` GCPs may be rejected: ``max(1, floor(max_reject n))``, none below 4, never below 3 kept."""
    if n < 4:
        return 0
    return int(min(max(1, math.floor(max_reject * n + 1e-9)), n - 3))


def candidate_sets(src: np.ndarray, dst: np.ndarray, cap: int, fix_scale: float | None, seed: int = 0) -> np.ndarray:
    """Boolean masks (k, n) of the subsets worth testing: all points, and each hypothesis' closest points."""
    n = len(src)
    masks = [np.ones(n, dtype=bool)]
    if cap == 0:
        return np.array(masks)
    rng = np.random.default_rng(seed)
    tri = _triples(n, rng)
    tri = tri[_well_shaped(src, tri)]
    if len(tri):
        hm = np.zeros((len(tri), n), dtype=bool)
        np.put_along_axis(hm, tri, True, axis=1)
        fit = batched_fit(src, dst, hm, fix_scale)
        res = np.sqrt((fit["v"] ** 2).sum(-1))
        order = np.argsort(res, axis=1, kind="stable")
        if len(tri) > TOP_HYPOTHESES:
            score = np.take_along_axis(res, order[:, n - cap - 1:n - cap], axis=1)[:, 0]
            keep = np.argsort(score, kind="stable")[:TOP_HYPOTHESES]
            order = order[keep]
        for m in range(max(3, n - cap), n):
            sub = np.zeros((len(order), n), dtype=bool)
            np.put_along_axis(sub, order[:, :m], True, axis=1)
            masks.extend(sub)
    return np.unique(np.array(masks), axis=0)


def choose_set(src: np.ndarray, dst: np.ndarray, masks: np.ndarray, alpha_point: float, floor: float, cap: int,
               fix_scale: float | None, sigma: float | None) -> tuple[np.ndarray, bool, int]:
    """The largest consistent candidate (see module docstring); (mask, consistent?, number of candidates)."""
    fit = batched_fit(src, dst, masks, fix_scale)
    t = batched_tests(fit, masks, fix_scale is not None, sigma)
    n = masks.shape[1]
    rejectable = (t["p"] < alpha_point) & (t["loo"] > floor)
    inside_ok = ~(rejectable & masks).any(axis=1)
    outside_ok = (rejectable | masks).all(axis=1)
    lever = fit["lever"]  # centred on each subset's own centroid
    sq = np.einsum("kn,kni,kni->k", masks.astype(float), lever, lever)
    nt = sq[:, None, None] * np.eye(3) - np.einsum("kn,kni,knj->kij", masks.astype(float), lever, lever)
    lam = np.linalg.eigvalsh(nt)
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = np.where(lam[:, 0] > lam[:, 2] * 1e-24, np.sqrt(lam[:, 2] / np.maximum(lam[:, 0], 1e-300)), np.inf)
    sane = (cond < GEOMETRY_REFUSE) & (masks.sum(axis=1) >= 3) & (n - masks.sum(axis=1) <= cap)
    valid = inside_ok & outside_ok & sane
    size = masks.sum(axis=1)
    if valid.any():
        idx = np.flatnonzero(valid)
        best = idx[np.lexsort((t["omega"][idx], -size[idx]))[0]]
        return masks[best], True, len(masks)
    at_cap = np.flatnonzero(sane & (size == n - cap))
    if len(at_cap) == 0:
        at_cap = np.flatnonzero(sane)
    bad = (rejectable & masks).sum(axis=1)
    best = at_cap[np.lexsort((t["omega"][at_cap], bad[at_cap]))[0]]
    return masks[best], False, len(masks)


# ----------------------------------------------------------------- the fit
def fit_robust(src: np.ndarray, dst: np.ndarray, threshold: float | None = 0.1, ids=None, rows=None,
               min_points: int = 3, fix_scale: float | None = None, alpha: float = ALPHA,
               max_reject: float = MAX_REJECT, sigma: float | None = None) -> GeorefResult:
    """Similarity fit with the mirror test, consensus and blunder test of the module docstring.

    ``threshold`` is the *min_blunder* floor in metres (a point is rejected
    only when the test rejects it *and* it misses the others' fit by more);
    ``None`` rejects nothing.  ``alpha`` is the family-wise significance,
    ``max_reject`` the cap on the share rejected, ``sigma`` an optional
    a-priori standard deviation of one coordinate (metres; else sigma0 of
    the data is used).  Raises :class:`TowerSkelError` for a mirror image.
    """
    src = np.asarray(src, dtype=np.float64).reshape(-1, 3)
    dst = np.asarray(dst, dtype=np.float64).reshape(-1, 3)
    n = len(src)
    ids = [str(i) for i in (ids if ids is not None else range(n))]
    rows = list(rows) if rows is not None else [None] * n
    if threshold is not None and not 0 <= threshold < np.inf:
        raise ParameterError(f"minimum blunder (outlier threshold) must be a length >= 0 m, got {threshold}")
    if not 0 < alpha < 1:
        raise ParameterError(f"significance alpha must be between 0 and 1, got {alpha}")
    if not 0 <= max_reject < 1:
        raise ParameterError(f"the cap on the share rejected must be in [0, 1), got {max_reject}")
    if sigma is not None and not 0 < sigma < np.inf:
        raise ParameterError(f"a-priori sigma must be > 0 m and finite, got {sigma}")
    warnings: list[str] = []
    mirror = mirror_test(src, dst)
    if mirror:
        raise TowerSkelError(mirror_message(mirror, n))
    fit_scale = fix_scale
    cap = 0 if threshold is None else min(reject_cap(n, max_reject), max(n - max(min_points, 3), 0))
    used = np.ones(n, dtype=bool)
    consensus = {"candidates": 1, "consistent": True, "cap": cap}
    if threshold is not None and n >= 4:
        masks = candidate_sets(src, dst, cap, fit_scale)
        used, ok, k = choose_set(src, dst, masks, alpha / n, float(threshold), cap, fit_scale, sigma)
        consensus = {"candidates": int(k), "consistent": bool(ok), "cap": cap}
    idx = np.flatnonzero(used)
    t = fit_similarity(src[idx], dst[idx], fix_scale=fit_scale)
    budget = error_budget(t, src[idx], dst[idx], fix_scale=fit_scale is not None, sigma_prior=sigma)
    tests = point_tests(t, src, dst, used, budget)
    loo_norm = np.sqrt((tests["loo"] ** 2).sum(axis=1))
    excluded = []
    for i in sorted(np.flatnonzero(~used), key=lambda i: -loo_norm[i]):
        excluded.append({"id": ids[i], "row": rows[i], "loo_residual_m": float(loo_norm[i]),
                         "statistic": _num(tests["statistic"][i]), "p_value": _num(tests["p"][i]),
                         "test": tests["test"]})
    if threshold is not None:
        alpha_point = alpha / n
        flagged = [i for i in idx if np.isfinite(tests["p"][i]) and tests["p"][i] < alpha_point]
        for i in flagged:
            if loo_norm[i] <= threshold:
                warnings.append(f"GCP {ids[i]} fails the blunder test (p = {tests['p'][i]:.2g}) but misses the "
                                f"others by only {loo_norm[i] * 100:.2f} cm (<= the minimum blunder "
                                f"{threshold * 100:.1f} cm): kept")
        if not consensus["consistent"]:
            warnings.append(f"the cap on rejections was reached: {len(excluded)} of {n} GCPs "
                            f"({max_reject * 100:.0f} % cap) excluded and the test still rejects "
                            f"{len([i for i in flagged if loo_norm[i] > threshold])} of the others: the GCPs "
                            "disagree more than their scatter explains (more blunders, a wrong frame or datum, or "
                            "sigma too optimistic); check them before trusting the fit")
    if threshold is not None and len(idx) <= 3:
        warnings.append(f"only {len(idx)} GCPs in the fit: no redundancy, a mis-identified point cannot be detected")
    elif threshold is not None and len(idx) == 4:
        warnings.append("only 4 GCPs in the fit: sigma0 rests on 5 degrees of freedom and a blunder is detected only "
                        "when it is large against the scatter; add GCPs")
    warnings.extend(budget.warnings)
    residuals = t.apply(src) - dst
    t.meta.update({"gcp_used": [ids[i] for i in idx], "gcp_excluded": [e["id"] for e in excluded]})
    return GeorefResult(transform=t, used=used, excluded=excluded, residuals=residuals, loo_residuals=loo_norm,
                        threshold=threshold, warnings=warnings, budget=budget, tests=tests, alpha=alpha,
                        max_reject=max_reject, cap=cap, consensus=consensus)


def _num(v) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None
