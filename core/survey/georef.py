"""Georeferencing from control points: the whole job behind ``towerskel georef``.

``georeference(surveyed, measured)`` pairs the points by id, fits the
similarity on the GCPs with outlier rejection, and reports the accuracy of
GCPs and check points in the survey frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputFileError
from .accuracy import AccuracyReport, accuracy_report
from .points import CP, GCP, ControlPoints, PointPairs, match_points
from .similarity import COLLINEAR_RATIO, GeorefResult, Similarity, fit_robust


@dataclass
class Georeference:
    pairs: PointPairs
    fit: GeorefResult
    report: AccuracyReport

    @property
    def transform(self) -> Similarity:
        return self.fit.transform

    def to_dict(self) -> dict:
        return {"transform": self.transform.to_dict(),
                "outlier_threshold_m": self.fit.threshold,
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
        if sv[0] == 0.0 or sv[1] <= COLLINEAR_RATIO * sv[0]:
            kind = "coincide" if sv[0] == 0.0 else "are collinear"
            raise InputFileError(f"the {what} GCPs {pairs.describe(gi)} {kind}: the rotation about their line "
                                 "is undetermined; add a GCP off that line", p)


def georeference(surveyed: ControlPoints, measured: ControlPoints, threshold: float | None = 0.1,
                 default_role: str = GCP) -> Georeference:
    """Fit the cloud-to-survey similarity on the GCPs and report accuracy (see module docstring)."""
    pairs = match_points(surveyed, measured, default_role=default_role)
    gi = np.flatnonzero(pairs.mask(GCP))
    _check_gcps(pairs, gi)
    fit = fit_robust(pairs.measured[gi], pairs.surveyed[gi], threshold=threshold,
                     ids=[pairs.ids[i] for i in gi], rows=[pairs.surveyed_rows[i] for i in gi])
    used = np.zeros(len(pairs), dtype=bool)
    used[gi[fit.used]] = True
    report = accuracy_report(pairs, fit.transform.apply(pairs.measured), used=used)
    report.notes.extend(fit.warnings)
    return Georeference(pairs=pairs, fit=fit, report=report)


def check_accuracy(surveyed: ControlPoints, measured: ControlPoints, transform: Similarity | None = None,
                   default_role: str = CP) -> tuple[PointPairs, AccuracyReport]:
    """Accuracy of measured points already in the survey frame, or after ``transform``."""
    pairs = match_points(surveyed, measured, default_role=default_role)
    p = pairs.measured if transform is None else transform.apply(pairs.measured)
    excluded = set(transform.meta.get("gcp_excluded", [])) if transform is not None else set()
    used = np.array([pid not in excluded for pid in pairs.ids], dtype=bool)
    return pairs, accuracy_report(pairs, p, used=used)
