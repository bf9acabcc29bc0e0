"""The surveyor's HTML report (matplotlib plots embedded as base64 PNG) and C2C signed / clamped distances."""

import base64
import json
import re
import subprocess
import sys

import numpy as np
import pytest

from towerskel.core.cli import main
from towerskel.core.cloud import PointCloud
from towerskel.core.io import write_ply
from towerskel.core.survey import c2c, c2c_distances

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def files(tmp_path):
    rng = np.random.default_rng(0)
    a = np.radians(30)
    r = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    cloud = rng.uniform([-10, -10, 0], [10, 10, 60], (12, 3))
    true = 0.5 * cloud @ r.T + [229_100.0, 579_200.0, 15.0]
    picked = cloud + rng.normal(0, 0.004, cloud.shape)
    picked[3] += [2.0, 0, 0]
    roles = ["GCP"] * 8 + ["CP"] * 4
    (tmp_path / "survey.csv").write_text("id,x,y,z,role\n" + "".join(
        f"T{i},{p[0]:.4f},{p[1]:.4f},{p[2]:.4f},{ro}\n" for i, (p, ro) in enumerate(zip(true, roles))))
    (tmp_path / "picked.csv").write_text("".join(f"T{i} {p[0]:.5f} {p[1]:.5f} {p[2]:.5f}\n" for i, p in enumerate(picked)))
    return tmp_path


def _images(text):
    return [base64.b64decode(m) for m in re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)", text)]


def test_georef_html_report_holds_the_tables_and_plots(files, capsys):
    d = files
    assert main(["georef", str(d / "survey.csv"), str(d / "picked.csv"), "--crs", "EPSG:28992",
                 "--vertical-datum", "NAP", "--html", str(d / "r.html"), "--json", str(d / "r.json"),
                 "--csv", str(d / "r.csv")]) == 0
    out = capsys.readouterr().out
    assert "sigma0" in out and "degrees of freedom" in out and "geometry" in out and "arcsec" in out
    html = (d / "r.html").read_text()
    for needle in ("EPSG:28992", "NAP", "position vector", "coordinate frame", "sigma0", "degrees of freedom",
                   "Parameters with standard errors", "w_x", "test_p", "T3", "excluded", "95 %",
                   "lenient reading"):
        assert needle in html, needle
    imgs = _images(html)
    assert len(imgs) == 2 and all(i.startswith(PNG) and len(i) > 5000 for i in imgs)
    assert "http://" not in html and "https://" not in html  # self-contained
    rep = json.loads((d / "r.json").read_text())
    assert rep["error_budget"]["dof"] == 3 * 7 - 7 and rep["crs"] == "EPSG:28992"
    assert rep["fitted_from"]["gcp_excluded"][0]["id"] == "T3"
    assert rep["level_of_detail"]["statistic"].startswith("95 % radius of the error ellipsoid")
    assert "w_x" in (d / "r_residuals.csv").read_text().splitlines()[0]


def test_accuracy_html_and_bare_matrix_refusal(files, capsys):
    d = files
    assert main(["georef", str(d / "survey.csv"), str(d / "picked.csv"), "--matrix", str(d / "M.txt")]) == 0
    assert main(["accuracy", str(d / "survey.csv"), str(d / "picked.csv"), "-t", str(d / "M.txt"),
                 "--html", str(d / "a.html")]) == 0
    assert len(_images((d / "a.html").read_text())) == 2
    np.savetxt(d / "bare.txt", np.loadtxt(d / "M.txt"))
    capsys.readouterr()
    assert main(["accuracy", str(d / "survey.csv"), str(d / "picked.csv"), "-t", str(d / "bare.txt")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bare.txt" in err and "does not say which GCPs" in err


def test_without_matplotlib_the_report_is_one_clear_line(files):
    # a fresh interpreter where importing matplotlib fails, as on a machine without it
    code = ("import sys; sys.modules['matplotlib'] = None\n"
            "from towerskel.core.cli import main\n"
            f"sys.exit(main(['georef', {str(files / 'survey.csv')!r}, {str(files / 'picked.csv')!r}, "
            f"'--html', {str(files / 'x.html')!r}]))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "need matplotlib" in p.stderr and "towerskel[report]" in p.stderr
    assert p.stderr.count("\n") == 1 and not (files / "x.html").exists()


def _plane(n, rng, shift=0.0, side=1.0):
    xy = rng.uniform(-side / 2, side / 2, (n, 2))
    return PointCloud(np.c_[xy, np.full(n, shift)])


def test_signed_distances_take_the_side_of_the_reference_surface():
    rng = np.random.default_rng(1)
    ref = _plane(40_000, rng)
    above, below = _plane(5000, rng, 0.01, side=0.8), _plane(5000, rng, -0.02, side=0.8)
    assert c2c(above, ref, signed=True, max_dist=0.1)["mean_cm"] == pytest.approx(1.0, rel=0.1)
    r = c2c(below, ref, signed=True, max_dist=0.1)
    assert r["mean_cm"] == pytest.approx(-2.0, rel=0.05) and r["max_cm"] < 2.3
    unsigned = c2c(below, ref, max_dist=0.1)
    assert unsigned["mean_cm"] == pytest.approx(-r["mean_cm"])


def test_clamp_keeps_far_points_at_the_max_distance():
    a = PointCloud(np.array([[0, 0, 0.0], [0.5, 0.14, 0.22], [1, 0, 0.05]]))  # the middle one 0.18 m away
    b = PointCloud(np.array([[0, 0, 0.1], [0.5, 0, 0.1], [1, 0, 0.1]]))
    d, ok = c2c_distances(a, b, max_dist=0.15)
    assert ok.tolist() == [True, False, True]  # dropped beyond 0.15 m
    d, ok = c2c_distances(a, b, max_dist=0.15, clamp=True)
    assert ok.all() and d == pytest.approx([0.1, 0.15, 0.05])
    r = c2c(a, b, max_dist=0.15, clamp=True)
    assert r["overlap"] == 3 and r["clamped"] == 1


def test_c2c_command_signed_clamped_with_histograms(tmp_path, capsys):
    rng = np.random.default_rng(2)
    for k in range(2):
        write_ply(tmp_path / f"s{k}.ply", _plane(20_000, rng, 0.005 * k))
    base = ["c2c", str(tmp_path / "s0.ply"), str(tmp_path / "s1.ply")]
    assert main(base + ["--clamp"]) == 2 and "--clamp needs --max-dist" in capsys.readouterr().err
    assert main(base + ["--max-dist", "0.05", "--clamp", "--signed", "--html", str(tmp_path / "c.html"),
                        "--json", str(tmp_path / "c.json")]) == 0
    pair = json.loads((tmp_path / "c.json").read_text())["pairs"][0]
    assert -0.8 < pair["mean_cm"] < -0.5  # s0 lies 5 mm below s1 (plus the in-plane gap to the nearest point)
    imgs = _images((tmp_path / "c.html").read_text())
    assert len(imgs) == 1 and imgs[0].startswith(PNG)
