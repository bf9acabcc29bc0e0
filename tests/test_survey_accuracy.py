"""RMSE table against a hand-computed example; level-of-detail classification."""

import math

import numpy as np
import pytest

from towerskel.core.survey import (CP, GCP, GSA_LEVELS, ControlPoints, accuracy_report, check_accuracy,
                                   classify_lod, level_table, match_points, rmse_row)
from towerskel.core.survey.accuracy import GCP_EXCLUDED


def _pairs(residuals_cm, roles, strips):
    n = len(residuals_cm)
    true = np.arange(n * 3, dtype=float).reshape(n, 3) * 10 + 1000.0
    meas = true + np.asarray(residuals_cm, float) / 100.0
    ids = [f"P{i + 1}" for i in range(n)]
    sv = ControlPoints.from_arrays(ids, true, roles=roles, strips=strips, path="s.csv")
    ms = ControlPoints.from_arrays(ids, meas, path="m.csv")
    return match_points(sv, ms), meas


def test_rmse_table_matches_hand_computation():
    # residuals P - T in cm, chosen so the table can be worked out on paper:
    #   CP  P1 ( 2,  1, 4) strip A     CP  P3 ( 2, -1, 0) strip B
    #   CP  P2 (-2,  1, 0) strip A     CP  P4 (-2, -1, 0) strip B
    #   GCP P5 ( 3,  0, 4) strip A     GCP P6 (-3,  0,-4) strip B
    res = [(2, 1, 4), (-2, 1, 0), (2, -1, 0), (-2, -1, 0), (3, 0, 4), (-3, 0, -4)]
    roles = [CP, CP, CP, CP, GCP, GCP]
    strips = ["A", "A", "B", "B", "A", "B"]
    pairs, meas = _pairs(res, roles, strips)
    rep = accuracy_report(pairs, meas)
    rows = {(r["set"], r["strip"]): r for r in rep.rows}
    # CP all: x^2 = 4,4,4,4 -> mean 4 -> 2;  y^2 = 1,1,1,1 -> 1;  z^2 = 16,0,0,0 -> mean 4 -> 2
    #         xy = sqrt(4 + 1) = 2.2361;  total = sqrt(4 + 1 + 4) = 3
    hand = {
        (CP, "all"): (4, 2.0, 1.0, 2.0, math.sqrt(5), 3.0),
        # CP strip A: x 2; y 1; z^2 = 16, 0 -> 8 -> 2.8284; xy sqrt(5); total sqrt(4 + 1 + 8) = sqrt(13)
        (CP, "A"): (2, 2.0, 1.0, math.sqrt(8), math.sqrt(5), math.sqrt(13)),
        # CP strip B: x 2; y 1; z 0; xy sqrt(5); total sqrt(5)
        (CP, "B"): (2, 2.0, 1.0, 0.0, math.sqrt(5), math.sqrt(5)),
        # GCP: x 3, y 0, z 4 -> xy 3, total 5
        (GCP, "all"): (2, 3.0, 0.0, 4.0, 3.0, 5.0),
        (GCP, "A"): (1, 3.0, 0.0, 4.0, 3.0, 5.0),
        (GCP, "B"): (1, 3.0, 0.0, 4.0, 3.0, 5.0),
    }
    assert set(rows) == set(hand)
    for key, (n, rx, ry, rz, rxy, rt) in hand.items():
        r = rows[key]
        assert r["count"] == n, key
        got = (r["rmse_x_cm"], r["rmse_y_cm"], r["rmse_z_cm"], r["rmse_xy_cm"], r["rmse_cm"])
        assert got == pytest.approx((rx, ry, rz, rxy, rt), abs=1e-9), key
    # residuals per point, in cm, in the files' order
    r1 = rep.residuals[0]
    assert (r1["id"], r1["role"], r1["strip"], r1["status"]) == ("P1", CP, "A", "check")
    assert (r1["dx_cm"], r1["dy_cm"], r1["dz_cm"]) == pytest.approx((2, 1, 4))
    assert r1["dxy_cm"] == pytest.approx(math.sqrt(5)) and r1["d_cm"] == pytest.approx(math.sqrt(21))
    # level of detail judged on the CPs: four are too few to claim one (NSSDA: 20); the figure would be Level 1
    assert rep.lod["level"] is None and rep.lod["near_level"] is None and rep.lod_basis.startswith("CP")
    assert rep.lod["too_few"] and rep.lod["would_be_level"] is None  # the error ellipsoid's 95 % radius: > 51 mm
    assert rep.lod["value_mm"] > 51.0 > 1.614 * 30.0  # the equal-axes factor said 48.4 mm, Level 1


def test_excluded_gcps_are_their_own_set():
    pairs, meas = _pairs([(1, 0, 0), (0, 1, 0), (100, 0, 0)], [GCP, GCP, GCP], [None] * 3)
    rep = accuracy_report(pairs, meas, used=np.array([True, True, False]))
    rows = {r["set"]: r for r in rep.rows}
    assert rows[GCP]["count"] == 2 and rows[GCP]["rmse_x_cm"] == pytest.approx(math.sqrt(0.5))
    assert rows[GCP_EXCLUDED]["count"] == 1 and rows[GCP_EXCLUDED]["rmse_cm"] == pytest.approx(100)
    assert [r["status"] for r in rep.residuals] == ["fit", "fit", "excluded"]
    assert "no check points" in rep.notes[0]


def test_rmse_row_empty_and_formula():
    assert rmse_row(np.zeros((0, 3)))["count"] == 0
    r = rmse_row(np.array([[0.03, 0.04, 0.12]]))
    assert (r["rmse_xy_cm"], r["rmse_cm"]) == pytest.approx((5.0, 13.0))


def test_check_accuracy_default_role_is_cp():
    ids = ["a", "b", "c"]
    t = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    pairs, rep = check_accuracy(ControlPoints.from_arrays(ids, t), ControlPoints.from_arrays(ids, t + 0.002))
    assert rep.rows[0]["set"] == CP and rep.rows[0]["rmse_cm"] == pytest.approx(0.2 * math.sqrt(3))
    # 3 check points claim nothing; the same 2 mm on every axis of every point is one direction of error: the
    # ellipsoid is a line of RMSE 3.46 mm, whose 95 % radius is 1.96 x 3.46 = 6.8 mm (Level 2's range)
    assert rep.lod["level"] is None and rep.lod["would_be_level"] == 2
    assert rep.lod["radius_95_mm"] == pytest.approx(1.959964 * 2 * math.sqrt(3), rel=1e-6)


@pytest.mark.parametrize("rmse_mm,level,near", [
    (0.0, 4, None), (2.9, 4, None), (3.0, 4, None), (3.5, 3, 4), (3.75, 3, 4), (3.8, 3, None),
    (6.0, 3, None), (7.0, 2, 3), (7.6, 2, None), (13.0, 2, None), (16.0, 1, 2), (16.5, 1, None),
    (51.0, 1, None), (60.0, None, 1), (63.75, None, 1), (64.0, None, None), (500.0, None, None),
])
def test_lod_classification_table(rmse_mm, level, near):
    c = classify_lod(rmse_mm / 1000.0)
    assert c["level"] == level and c["near_level"] == near, c["text"]
    if level:
        assert f"Level {level}" in c["text"]
    if near:
        assert f"not far from Level {near}" in c["text"]


def test_lod_levels_are_the_gsa_table():
    assert [(lv, round(tol * 1000), round(art * 1000)) for lv, tol, art in GSA_LEVELS] == \
        [(4, 3, 13), (3, 6, 13), (2, 13, 25), (1, 51, 152)]
    assert level_table()[3] == {"level": 1, "tolerance_mm": 51.0, "artefact_mm": "152 x 152"}
    assert classify_lod(float("nan"))["level"] is None


# ------------------------------------------------------------------ the 95 % radius of unequal axis errors
def _axes_residuals(sx, sy, sz, copies=1):
    """Residuals (m) whose second moments are exactly diag(sx², sy², sz²): +-sqrt(3) s on each axis in turn."""
    r = []
    for k, s in enumerate((sx, sy, sz)):
        for sign in (1, -1, 1, -1):
            v = np.zeros(3)
            v[k] = sign * math.sqrt(3) * s
            r.append(v)
    return np.array(r * copies)


def test_unequal_axis_errors_get_their_own_95_percent_radius():
    from towerskel.core.survey.lod import MIN_POINTS_LEVEL, judge_level, radius_95

    # the factor for equal axes said 1.614 x 7.72 = 12.5 mm, "meets Level 2"; the ellipsoid's radius is 14.1 mm
    assert radius_95(np.array([2.3, 2.3, 7.0]) ** 2) == pytest.approx(14.128, abs=0.005)
    rng = np.random.default_rng(2)
    e = rng.normal(0, 1, (400_000, 3)) * [2.3, 2.3, 7.0]
    assert radius_95(np.array([2.3, 2.3, 7.0]) ** 2) == pytest.approx(np.percentile(np.linalg.norm(e, axis=1), 95),
                                                                      rel=0.005)
    assert radius_95([1.0, 1.0, 1.0]) == pytest.approx(1.6140 * math.sqrt(3), rel=1e-4)  # chi2_3 exactly
    assert radius_95([1.0, 0.0, 0.0]) == pytest.approx(1.959964, rel=1e-6)  # one axis: the normal's 1.96
    twelve = _axes_residuals(0.0023, 0.0023, 0.0070)
    j = judge_level(twelve)
    assert j["rmse_x_factor_mm"] == pytest.approx(12.46, abs=0.01) and j["radius_95_mm"] == pytest.approx(14.13, abs=0.01)
    assert j["level"] is None and j["too_few"] and j["would_be_level"] == 1  # not Level 2, and 12 points claim none
    assert "no level claimed: 12 check points" in j["text"] and f"at least {MIN_POINTS_LEVEL}" in j["text"]
    lo, hi = j["interval_mm"]
    assert lo < 14.13 < hi
    many = judge_level(_axes_residuals(0.0023, 0.0023, 0.0070, copies=3))  # 36 points: a level is claimed
    assert many["level"] == 1 and "Level 2" not in many["text"].split(";")[0]
    assert many["axes_mm"] == pytest.approx([7.0, 2.3, 2.3], abs=1e-9)
    assert many["interval_mm"][1] - many["interval_mm"][0] < hi - lo  # more points, a narrower interval


def test_a_single_check_point_claims_no_level():
    from towerskel.core.survey.lod import judge_level

    j = judge_level(np.array([[0.001, 0.0, 0.0]]))
    assert j["level"] is None and j["too_few"] and "no level claimed: 1 check points" in j["text"]
