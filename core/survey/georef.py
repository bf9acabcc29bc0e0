"""Georeferencing from control points: the whole job behind ``towerskel georef``.

``georeference(surveyed, measured)`` pairs the points by id, fits the
similarity on the GCPs (mirror test, consensus, blunder test:
:func:`.blunders.fit_robust`), computes its error budget
(:mod:`.adjustment`), tests every point against the fit, and reports the
accuracy of GCPs and check points in the survey frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError, InputFileError, TowerSkelError
from .accuracy import AccuracyReport, accuracy_report
from .adjustment import GEOMETRY_REFUSE, GEOMETRY_WARN, geometry, point_tests
from .blunders import ALPHA, MAX_REJECT, GeorefResult, fit_robust
from .points import CP, GCP, ControlPoints, PointPairs, match_points
from .similarity import COLLINEAR_RATIO, Similarity

#: The rule behind the refusal "the transform does not say which GCPs it was fitted from".
UNKNOWN_FIT = ("it does not say which GCPs it was fitted from (a bare 4x4 matrix): an excluded GCP would be "
               "counted as a fitted one; give the JSON transform written by georef --save-transform, or "
               "--assume-all-used if every GCP in the files was used")


@dataclass
class Georeference:
    pairs: PointPairs
    fit: GeorefResult
    report: AccuracyReport
    crs: str = ""
    vertical_datum: str = ""
    tests: dict = field(default_factory=dict)  # point_tests over all pairs

    @property
    def transform(self) -> Similarity:
        return self.fit.transform

    def fitted_from(self) -> dict:
        """What the transform was fitted from: files, GCPs used and excluded (with why), sigma0."""
        used = [{"id": self.pairs.ids[i], "row": self.pairs.surveyed_rows[i]}
                for i in range(len(self.pairs)) if self.report.residuals[i]["status"] == "fit"]
        b = self.fit.budget
        return {"surveyed_file": self.pairs.surveyed_path, "measured_file": self.pairs.measured_path,
                "gcp_used": used, "gcp_excluded": self.fit.excluded,
                "check_points": [self.pairs.ids[i] for i in range(len(self.pairs)) if self.pairs.roles[i] == CP],
                "sigma0_m": b.sigma0 if b else None, "dof": b.dof if b else None,
                "min_blunder_m": self.fit.threshold, "alpha": self.fit.alpha, "max_reject": self.fit.max_reject,
                "crs": self.crs, "vertical_datum": self.vertical_datum}

    def to_dict(self) -> dict:
        b = self.fit.budget
        return {"transform": self.transform.to_dict(),
                "fitted_from": self.fitted_from(),
                "crs": self.crs, "vertical_datum": self.vertical_datum,
                "error_budget": b.to_dict(self.transform) if b else None,
                "outlier_threshold_m": self.fit.threshold,
                "blunder_test": {"alpha_family": self.fit.alpha, "alpha_point": self.fit.alpha / max(len(self.fit.used), 1),
                                 "test": (self.fit.tests or {}).get("test"), "max_reject_share": self.fit.max_reject,
                                 "cap": self.fit.cap, **self.fit.consensus},
                "excluded": self.fit.excluded,
                "warnings": self.fit.warnings,
                "unmatched_surveyed": self.pairs.unmatched_surveyed,
                **self.report.to_dict()}


def _check_gcps(pairs: PointPairs, gi: np.ndarray) -> None:
    path = pairs.surveyed_path
    if len(gi) < 3:
        n_cp = int(pairs.mask(CP).sum())
        raise InputFileError(f"{len(gi)} GCP(s) matched between the files ({pairs.describe(gi) or 'none'}); "
                             f"at least 3 not on one line are needed" + (f" ({n_cp} are check points)" if n_cp else ""),
                             path)
    for what, xyz, p in (("surveyed", pairs.surveyed[gi], pairs.surveyed_path),
                         ("measured", pairs.measured[gi], pairs.measured_path)):
        c = xyz - xyz.mean(axis=0)
        sv = np.linalg.svd(c, compute_uv=False)
        cond = geometry(c)[0] if sv[0] > 0 else np.inf
        if sv[0] == 0.0 or sv[1] <= COLLINEAR_RATIO * sv[0] or cond >= GEOMETRY_REFUSE:
            kind = "coincide" if sv[0] == 0.0 else "are collinear"
            raise InputFileError(f"the {what} GCPs {pairs.describe(gi)} {kind}: the rotation about their line "
                                 f"is undetermined (geometry condition {cond:.3g}); add a GCP off that line", p)


def georeference(surveyed: ControlPoints, measured: ControlPoints, threshold: float | None = 0.05,
                 default_role: str = GCP, alpha: float = ALPHA, max_reject: float = MAX_REJECT,
                 sigma: float | None = None, crs: str = "", vertical_datum: str = "",
                 fix_scale: float | None = None) -> Georeference:
    """Fit the cloud-to-survey similarity on the GCPs and report accuracy (see module docstring).

    ``threshold`` is the minimum blunder (m) below which no GCP is rejected
    (``None``: reject nothing); ``alpha``, ``max_reject`` and ``sigma`` as in
    :func:`.blunders.fit_robust`.  ``crs`` / ``vertical_datum`` name the
    survey frame (recorded in the transform and the report).
    """
    pairs = match_points(surveyed, measured, default_role=default_role)
    gi = np.flatnonzero(pairs.mask(GCP))
    _check_gcps(pairs, gi)
    try:
        fit = fit_robust(pairs.measured[gi], pairs.surveyed[gi], threshold=threshold,
                         ids=[pairs.ids[i] for i in gi], rows=[pairs.surveyed_rows[i] for i in gi],
                         alpha=alpha, max_reject=max_reject, sigma=sigma, fix_scale=fix_scale)
    except ParameterError:
        raise  # an option's value: the files are not to blame
    except TowerSkelError as exc:
        if exc.path is None:
            raise TowerSkelError(exc.problem, pairs.measured_path) from None
        raise
    used = np.zeros(len(pairs), dtype=bool)
    used[gi[fit.used]] = True
    t = fit.transform
    if crs:
        t.meta["crs"] = crs
    if vertical_datum:
        t.meta["vertical_datum"] = vertical_datum
    tests = point_tests(t, pairs.measured, pairs.surveyed, used, fit.budget)
    weak = fit.budget.condition > GEOMETRY_WARN
    withhold = (f"the GCP geometry is weak (condition {fit.budget.condition:.0f}): the rotation is uncertain by "
                f"±{fit.budget.sigma_weak_rad * fit.budget.extent * 100:.1f} cm at the GCPs' extent") if weak else None
    report = accuracy_report(pairs, t.apply(pairs.measured), used=used, tests=tests, withhold=withhold)
    report.notes.extend(fit.warnings)
    g = Georeference(pairs=pairs, fit=fit, report=report, crs=crs, vertical_datum=vertical_datum, tests=tests)
    t.meta["fitted_from"] = g.fitted_from()
    return g


def check_accuracy(surveyed: ControlPoints, measured: ControlPoints, transform: Similarity | None = None,
                   default_role: str = CP, assume_all_used: bool = False,
                   transform_path=None) -> tuple[PointPairs, AccuracyReport]:
    """Accuracy of measured points already in the survey frame, or after ``transform``.

    A transform that does not say which GCPs it was fitted from is refused
    when the files hold GCPs (an excluded GCP would silently count as a
    fitted one), unless ``assume_all_used``.
    """
    pairs = match_points(surveyed, measured, default_role=default_role)
    p = pairs.measured if transform is None else transform.apply(pairs.measured)
    excluded: set[str] = set()
    if transform is not None:
        meta = transform.meta
        known = "gcp_excluded" in meta or "fitted_from" in meta
        if not known and pairs.mask(GCP).any() and not assume_all_used:
            raise TowerSkelError(f"the transform cannot be judged against these GCPs: {UNKNOWN_FIT}",
                                 transform_path)
        ff = meta.get("fitted_from") or {}
        excluded = set(meta.get("gcp_excluded", [])) | {e["id"] if isinstance(e, dict) else str(e)
                                                         for e in ff.get("gcp_excluded", [])}
    used = np.array([pid not in excluded for pid in pairs.ids], dtype=bool)
    far = float(np.median(np.linalg.norm(p - pairs.surveyed, axis=1))) if len(p) else 0.0
    if far > OTHER_FRAME_M:  # no survey is that far off: the points are in another frame
        how = ("the transform does not take them into the survey's frame" if transform is not None else
               "are they in the cloud's frame? give --transform (from towerskel georef --save-transform) or pick "
               "them in the georeferenced cloud")
        hint = other_frame_hint(p, pairs.surveyed)
        raise TowerSkelError(f"the measured points lie a median {far:,.1f} m from the surveyed ones of the same id "
                             f"({surveyed.path or 'the surveyed file'}): {hint or how}", measured.path or None)
    return pairs, accuracy_report(pairs, p, used=used)


#: what a point file's coordinates may be, read as metres, when they are not: (factor to metres, words)
UNIT_SLIPS = ((0.001, "millimetres"), (0.01, "centimetres"), (0.3048, "international feet"),
              (1200 / 3937, "US survey feet"))


def other_frame_hint(measured: np.ndarray, surveyed: np.ndarray) -> str:
    """Why measured points lie far from their surveyed ones when it is a slip the numbers show: another unit
    (millimetres, feet), or x and y given the other way round; '' when neither brings them within a metre."""
    def off(p):
        return float(np.median(np.linalg.norm(p - surveyed, axis=1)))

    for factor, words in UNIT_SLIPS:
        d = off(measured * factor)
        if d < 1.0:
            return (f"read in {words} (x {factor:g}) they lie a median {d * 100:.1f} cm from them: the file is in "
                    f"{words}, not metres; give its coordinates in metres")
    d = off(measured[:, [1, 0, 2]])
    if d < 1.0:
        return (f"with x and y swapped they lie a median {d * 100:.1f} cm from them: its columns are y, x "
                "(northing before easting); swap them, or name them in a header line 'id,x,y,z'")
    return ""


#: measured points a median farther than this (m) from their surveyed ones are in another frame, not off by an error
OTHER_FRAME_M = 100.0
