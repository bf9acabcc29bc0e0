"""Blunders with few GCPs (Monte Carlo), the mirror test, the cap on rejections, transform provenance, GSA at 95 %."""

import json

import numpy as np
import pytest

from towerskel.core.errors import TowerSkelError
from towerskel.core.survey import (ControlPoints, check_accuracy, fit_robust, georeference, judge_level,
                                   load_transform, save_transform)
from towerskel.core.survey.blunders import reject_cap


def rot(ax, ay, az):
    """R = Rz(az) Ry(ay) Rx(ax), degrees (built here, not with the code under test)."""
    a, b, c = np.radians([ax, ay, az])
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    return rz @ ry @ rx


def _network(rng, n, sigma=0.01):
    """n GCPs over a tower-sized box (cloud frame), their survey-frame coordinates with sigma noise."""
    x = rng.uniform([-6, -6, 0], [6, 6, 35], (n, 3))
    y = rng.uniform(0.5, 2.0) * x @ rot(*rng.uniform(-180, 180, 3)).T + [523000.0, 5789000.0, 100.0]
    return x, y + rng.normal(0, sigma, y.shape)


def _blunder_trials(n, trials, seed):
    """How often one 0.5 m blunder (random point, random direction; 1 cm noise) is the only GCP excluded."""
    rng = np.random.default_rng(seed)
    found = 0
    for _ in range(trials):
        x, y = _network(rng, n)
        k = rng.integers(n)
        d = rng.normal(size=3)
        y[k] += 0.5 * d / np.linalg.norm(d)
        g = fit_robust(x, y)  # the defaults
        found += np.flatnonzero(~g.used).tolist() == [k]
    return found


def test_one_blunder_among_four_gcps_is_found_in_95_percent_of_trials():
    # leave-one-out picked a good point first in 171 of 300 such trials
    assert _blunder_trials(4, 300, seed=11) >= 285


def test_one_blunder_among_five_gcps_is_found_in_99_percent_of_trials():
    assert _blunder_trials(5, 300, seed=12) >= 297


def test_without_a_blunder_nothing_is_rejected():
    rng = np.random.default_rng(13)
    kept = 0
    for _ in range(100):
        x, y = _network(rng, 5)
        kept += fit_robust(x, y).used.all()
    assert kept >= 97


def test_a_mirrored_cloud_is_refused_naming_the_axis_before_anything_is_rejected():
    rng = np.random.default_rng(2)
    x, y = _network(rng, 8, sigma=0.003)
    mirrored = x * [-1.0, 1.0, 1.0]  # the cloud's x axis negated
    s, r = 1.3, rot(0, 0, 30)
    y = s * mirrored @ r.T + [1000.0, 2000.0, 3.0]
    for kwargs in ({}, {"threshold": None}):
        with pytest.raises(TowerSkelError, match=r"mirror image.*X negated.*rotation of 30\.0°"):
            fit_robust(x, y, **kwargs)
    ids = [f"G{i}" for i in range(8)]
    with pytest.raises(TowerSkelError, match="m.csv: the measured points are a mirror image"):
        georeference(ControlPoints.from_arrays(ids, y, path="s.csv"), ControlPoints.from_arrays(ids, x, path="m.csv"))


def test_swapped_axes_are_named_too():
    rng = np.random.default_rng(3)
    x, _ = _network(rng, 7)
    y = x[:, [1, 0, 2]] + [5.0, 6.0, 7.0]  # E and N swapped
    with pytest.raises(TowerSkelError, match="X and Y swapped"):
        fit_robust(x, y)


def test_the_cap_limits_rejections_and_warns_when_reached():
    assert [reject_cap(n, 0.25) for n in (3, 4, 5, 7, 8, 20)] == [0, 1, 1, 1, 2, 5]
    rng = np.random.default_rng(4)
    x, y = _network(rng, 20, sigma=0.005)
    bad = rng.choice(20, 8, replace=False)
    y[bad] += rng.normal(0, 0.5, (8, 3))  # 8 of 20 wrong: more than the 25 % cap
    g = fit_robust(x, y)
    assert (~g.used).sum() == 5 and set(np.flatnonzero(~g.used)) <= set(bad)
    assert any("cap on rejections was reached" in w for w in g.warnings)


def test_a_scattered_but_blunder_free_network_is_not_decimated():
    # ~11 cm scatter on 20 points: a fixed 0.1 m threshold rejected most of them; the test keeps them
    rng = np.random.default_rng(5)
    x, y = _network(rng, 20, sigma=0.065)
    g = fit_robust(x, y)
    assert (~g.used).sum() <= 1 and not any("cap" in w for w in g.warnings)
    assert g.budget.sigma0 == pytest.approx(0.065, rel=0.25)


def test_two_blunders_among_eight():
    rng = np.random.default_rng(6)
    x, y = _network(rng, 8, sigma=0.005)
    y[2] += [0.6, 0.0, 0.0]
    y[5] += [0.0, -0.3, 0.3]
    g = fit_robust(x, y)
    assert sorted(np.flatnonzero(~g.used)) == [2, 5] and g.consensus["consistent"]
    assert g.excluded[0]["id"] == "2" and g.excluded[0]["p_value"] < 1e-6  # the worst first, with its test


def test_a_priori_sigma_gives_chi_square_tests_and_a_global_test():
    rng = np.random.default_rng(7)
    x, y = _network(rng, 6, sigma=0.01)
    g = fit_robust(x, y, sigma=0.01)
    assert g.tests["test"] == "chi2" and g.budget.global_test["passed"]
    g = fit_robust(x, y, sigma=0.002)  # too optimistic: the global test says so
    assert not g.budget.global_test["passed"] and any("a-priori" in w for w in g.warnings)


# ------------------------------------------------------------------ transform files carry their fit
def _files(tmp_path):
    rng = np.random.default_rng(8)
    x, y = _network(rng, 10, sigma=0.002)
    x[4] += 1.0
    ids = [f"P{i}" for i in range(10)]
    roles = ["GCP"] * 8 + ["CP"] * 2
    g = georeference(ControlPoints.from_arrays(ids, y, roles=roles, path="s.csv"),
                     ControlPoints.from_arrays(ids, x, path="m.csv"), crs="EPSG:28992", vertical_datum="NAP")
    return g, ControlPoints.from_arrays(ids, y, roles=roles), ControlPoints.from_arrays(ids, x)


def test_matrix_and_json_transforms_keep_the_exclusions(tmp_path):
    g, sv, ms = _files(tmp_path)
    assert [e["id"] for e in g.fit.excluded] == ["P4"]
    save_transform(tmp_path / "T.json", g.transform)
    save_transform(tmp_path / "M.txt", g.transform)
    assert np.loadtxt(tmp_path / "M.txt").shape == (4, 4)  # still a plain 4x4 matrix for other tools
    d = json.loads((tmp_path / "T.json").read_text())
    assert d["meta"]["fitted_from"]["gcp_excluded"][0]["id"] == "P4" and d["meta"]["crs"] == "EPSG:28992"
    for name in ("T.json", "M.txt"):
        t = load_transform(tmp_path / name)
        _, rep = check_accuracy(sv, ms, transform=t)
        sets = {r["set"]: r for r in rep.rows}
        assert sets["GCP"]["count"] == 7 and sets["GCP excluded"]["count"] == 1, name
        assert sets["GCP"]["rmse_cm"] < 1.0, name


def test_a_bare_matrix_is_refused_rather_than_putting_an_excluded_gcp_back(tmp_path):
    g, sv, ms = _files(tmp_path)
    np.savetxt(tmp_path / "bare.txt", g.transform.matrix())
    (tmp_path / "bare.json").write_text(json.dumps({"matrix": g.transform.matrix().tolist()}))
    for name in ("bare.txt", "bare.json"):
        t = load_transform(tmp_path / name)
        with pytest.raises(TowerSkelError, match=f"{name}: .*does not say which GCPs"):
            check_accuracy(sv, ms, transform=t, transform_path=tmp_path / name)
        _, rep = check_accuracy(sv, ms, transform=t, assume_all_used=True)
        assert {r["set"] for r in rep.rows} == {"GCP", "CP"}  # the user said so: P4 counts as fitted
    cps = ControlPoints.from_arrays(sv.ids, sv.xyz, roles=["CP"] * 10)
    _, rep = check_accuracy(cps, ms, transform=load_transform(tmp_path / "bare.txt"))  # no GCP: nothing to guess
    assert rep.rows[0]["set"] == "CP"


# ------------------------------------------------------------------ GSA level at 95 %
def test_level_is_judged_at_95_percent_with_the_lenient_reading_beside_it():
    rng = np.random.default_rng(9)
    res = rng.normal(0, 0.0073, (200, 3))  # 7.3 mm per axis: RMSE 12.6 mm
    j = judge_level(res)
    d = np.linalg.norm(res, axis=1)
    assert j["rmse_mm"] == pytest.approx(np.sqrt((d ** 2).mean()) * 1000)
    assert j["p95_mm"] == pytest.approx(np.percentile(d, 95) * 1000)
    assert j["level"] == 1 and j["lenient"]["level"] == 2  # the RMSE reading claimed Level 2 (13 mm)
    assert "would claim Level 2" in j["text"] and j["confidence"] == 0.95
    assert 0.25 < (d > 0.013).mean() < 0.4
    few = judge_level(res[:5])
    assert few["p95_mm"] is None and "error ellipsoid" in few["statistic"]
    assert few["level"] is None and few["too_few"] and "no level claimed: 5 check points" in few["text"]
