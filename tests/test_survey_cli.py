"""towerskel georef / accuracy / c2c end to end, through files."""

import csv
import json

import numpy as np
import pytest

from towerskel.core.cli import main
from towerskel.core.cloud import PointCloud
from towerskel.core.export.text_format import read_lattice_text, write_lattice_text
from towerskel.core.io import read_cloud, write_ply
from towerskel.core.lattice import Lattice

S = 0.5
A = np.radians(30)
R = np.array([[np.cos(A), -np.sin(A), 0], [np.sin(A), np.cos(A), 0], [0, 0, 1]])
T = np.array([229_100.0, 579_200.0, 15.0])


def survey(x):
    return S * np.asarray(x) @ R.T + T


@pytest.fixture
def files(tmp_path):
    rng = np.random.default_rng(0)
    cloud_pts = rng.uniform([-10, -10, 0], [10, 10, 60], (12, 3))
    true = survey(cloud_pts)
    picked = cloud_pts + rng.normal(0, 0.002, cloud_pts.shape)
    picked[3] += [2.0, 0, 0]  # a mis-identified GCP: 1 m in the survey frame
    roles = ["GCP"] * 8 + ["CP"] * 4
    with open(tmp_path / "survey.csv", "w") as fh:
        fh.write("id;east;north;h;role\n")
        for i, (p, r) in enumerate(zip(true, roles)):
            fh.write(f"T{i};" + ";".join(f"{v:.4f}".replace(".", ",") for v in p) + f";{r}\n")
    with open(tmp_path / "picked.csv", "w") as fh:
        for i, p in enumerate(picked):
            fh.write(f"T{i} {p[0]:.5f} {p[1]:.5f} {p[2]:.5f}\n")
    write_ply(tmp_path / "cloud.ply", PointCloud(rng.uniform(-10, 10, (500, 3))))
    return tmp_path


def test_georef_then_accuracy_then_apply(files, capsys):
    d = files
    rc = main(["georef", str(d / "survey.csv"), str(d / "picked.csv"), "--outlier", "0.1",
               "--save-transform", str(d / "T.json"), "--json", str(d / "rep.json"), "--csv", str(d / "rmse.csv"),
               "--matrix", str(d / "M.txt"), "--apply", str(d / "cloud.ply"), "-o", str(d / "geo.ply")])
    out = capsys.readouterr().out
    assert rc == 0
    assert "excluded T3 (row 5)" in out and "rmse_xy_cm" in out and "level of detail" in out
    rep = json.loads((d / "rep.json").read_text())
    assert rep["excluded"][0]["id"] == "T3"
    assert rep["transform"]["scale"] == pytest.approx(S, rel=1e-3)
    with open(d / "rmse.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["set"] for r in rows] == ["GCP", "CP", "GCP excluded"]
    assert rows[0]["count"] == "7" and float(rows[1]["rmse_cm"]) < 1.0
    assert (d / "rmse_residuals.csv").read_text().count("\n") == 13
    src = read_cloud(d / "cloud.ply")
    geo = read_cloud(d / "geo.ply")
    assert np.abs(geo.global_xyz() - survey(src.global_xyz())).max() < 0.01
    assert np.loadtxt(d / "M.txt").shape == (4, 4)
    # accuracy of the picked points through the saved transform: same CP table
    rc = main(["accuracy", str(d / "survey.csv"), str(d / "picked.csv"), "--transform", str(d / "T.json"),
               "--json", str(d / "acc.json")])
    assert rc == 0
    acc = json.loads((d / "acc.json").read_text())
    cp = [r for r in acc["rmse"] if r["set"] == "CP"][0]
    assert cp["rmse_cm"] == pytest.approx(float(rows[1]["rmse_cm"]), abs=1e-3)
    assert [r["set"] for r in acc["rmse"]] == ["GCP", "CP", "GCP excluded"]  # exclusions travel in T.json


def test_apply_to_a_lattice_file(files, capsys):
    d = files
    assert main(["georef", str(d / "survey.csv"), str(d / "picked.csv"), "-t", str(d / "T.json")]) == 0
    lat = Lattice(np.array([[0, 0, 0], [0, 0, 10.0], [3, 0, 10]]), [[0, 1], [1, 2]])
    write_lattice_text(lat, d / "lat.txt")
    assert main(["georef", str(d / "survey.csv"), str(d / "picked.csv"), "--apply", str(d / "lat.txt"),
                 "-o", str(d / "lat_geo.txt")]) == 0
    back = read_lattice_text(d / "lat_geo.txt")
    assert np.abs(back.global_nodes() - survey(lat.nodes)).max() < 0.01
    assert np.allclose(back.edge_lengths(), S * lat.edge_lengths(), rtol=1e-3)


def test_bar_scaling_from_ids(files, tmp_path, capsys):
    (tmp_path / "bar.csv").write_text("B1,0,0,0\nB2,0,2,0\n")
    assert main(["georef", "--bar-ids", "B1", "B2", "1.0", str(tmp_path / "bar.csv"),
                 "-t", str(tmp_path / "bar.json")]) == 0
    assert json.loads((tmp_path / "bar.json").read_text())["scale"] == pytest.approx(0.5)
    assert "calibrated 1.000000 m" in capsys.readouterr().out


def test_cli_errors_are_one_line(files, tmp_path, capsys):
    (tmp_path / "bad.csv").write_text("id,x,y,z\nT0,1,2,3\nT1,1,2\n")
    assert main(["georef", str(files / "survey.csv"), str(tmp_path / "bad.csv")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "bad.csv: row 3" in err and err.count("\n") == 1
    assert main(["georef", str(files / "survey.csv"), str(files / "picked.csv"), "--apply", str(files / "cloud.ply")]) == 2
    assert "-o" in capsys.readouterr().err


def test_c2c_command(tmp_path, capsys):
    rng = np.random.default_rng(1)
    xy = rng.uniform(0, 1, (40_000, 2))
    for k in range(3):
        g = np.c_[xy + rng.normal(0, 1e-4, xy.shape), np.full(len(xy), 0.005 * k)] + [229_000.0, 579_000.0, 5.0]
        write_ply(tmp_path / f"s{k}.ply", PointCloud.from_global(g))
    args = ["c2c"] + [str(tmp_path / f"s{k}.ply") for k in range(3)] + ["--closed", "--max-dist", "0.05",
                                                                         "--csv", str(tmp_path / "c.csv")]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "s2.ply" in out and "mean_cm" in out
    with open(tmp_path / "c.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["pair"] for r in rows] == ["1-2", "2-3", "3-1"]
    assert [float(r["mean_cm"]) for r in rows] == pytest.approx([0.5, 0.5, 1.0], rel=0.1)
    assert main(["c2c", str(tmp_path / "s0.ply"), str(tmp_path / "s1.ply"), "--closed"]) == 2


def test_survey_outputs_never_overwrite_an_input_or_a_hand_edited_file(files, capsys):
    # the surveyed CSV, a strip cloud or a hand-edited file named as an output used to be written over
    d = files
    sv, pk = d / "survey.csv", d / "picked.csv"
    inputs = {p: p.read_bytes() for p in (sv, pk, d / "cloud.ply")}
    write_ply(d / "strip2.ply", PointCloud(read_cloud(d / "cloud.ply").xyz + [0.0, 0.0, 0.01]))
    refused = [["accuracy", str(sv), str(pk), "--csv", str(sv)],
               ["accuracy", str(sv), str(pk), "--json", str(pk), "--force"],
               ["georef", str(sv), str(pk), "--json", str(sv), "--force"],
               ["georef", str(sv), str(pk), "--save-transform", str(pk)],
               ["georef", str(sv), str(pk), "--csv", str(pk), "--force"],
               ["c2c", str(d / "cloud.ply"), str(d / "strip2.ply"), "--csv", str(d / "cloud.ply"), "--force"]]
    for args in refused:
        assert main(args) == 2, args
        err = capsys.readouterr().err
        assert err.startswith("error: ") and "input" in err, (args, err)
    assert {p: p.read_bytes() for p in inputs} == inputs
    # a file edited by hand needs --force; an output of an earlier run is simply refreshed
    edited = d / "notes.json"
    edited.write_text("my notes\n")
    assert main(["c2c", str(d / "cloud.ply"), str(d / "strip2.ply"), "--json", str(edited)]) == 2
    err = capsys.readouterr().err
    assert "refusing to overwrite" in err and " -o " not in err and edited.read_text() == "my notes\n"
    for _ in range(2):
        assert main(["c2c", str(d / "cloud.ply"), str(d / "strip2.ply"), "--json", str(d / "c.json"),
                     "--csv", str(d / "c.csv")]) == 0
    assert main(["c2c", str(d / "cloud.ply"), str(d / "strip2.ply"), "--json", str(edited), "--force"]) == 0
    json.loads(edited.read_text())
    assert not list(d.glob("*.part"))


def test_c2c_json_is_strict_when_a_pair_does_not_overlap(tmp_path, capsys):
    # no overlap gives NaN statistics: the JSON says null (NaN is not JSON)
    write_ply(tmp_path / "a.ply", PointCloud(np.random.default_rng(0).uniform(0, 1, (200, 3))))
    write_ply(tmp_path / "b.ply", PointCloud(np.random.default_rng(1).uniform(5, 6, (200, 3))))
    assert main(["c2c", str(tmp_path / "a.ply"), str(tmp_path / "b.ply"), "--json", str(tmp_path / "c.json")]) == 0
    text = (tmp_path / "c.json").read_text()
    assert "NaN" not in text
    assert "warning: pair 1-2: no point of a.ply is in the overlap" in capsys.readouterr().err
    pair = json.loads(text)["pairs"][0]
    assert pair["overlap"] == 0 and pair["mean_cm"] is None


def test_apply_output_name_must_say_its_format(files, capsys):
    d = files
    lat = write_lattice_text(Lattice(np.array([[0.0, 0, 0], [1, 0, 0]]), np.array([[0, 1]])), d / "lat.txt")
    base = ["georef", "--bar", "0", "0", "0", "1", "0", "0", "2"]
    assert main(base + ["--apply", str(lat), "-o", str(d / "geo_out")]) == 2
    assert "give a .ply name for a cloud, .dxf or .txt for a lattice" in capsys.readouterr().err
    assert not (d / "geo_out").exists()
    from towerskel.core.survey.files import write_cloud_or_lattice
    from towerskel.core.errors import InputFileError

    with pytest.raises(InputFileError, match="lattice is written as .dxf or lattice text .txt"):
        write_cloud_or_lattice(d / "x.ply", read_lattice_text(lat))
    assert main(base + ["--apply", str(lat), "-o", str(d / "geo.txt")]) == 0
    assert read_lattice_text(d / "geo.txt").global_nodes()[1, 0] == pytest.approx(1.5)


@pytest.mark.parametrize("option,needle", [
    (["--alpha", "2"], "--alpha must be"), (["--sigma", "-1"], "--sigma must be"),
    (["--sigma", "inf"], "--sigma must be"), (["--max-reject", "5"], "--max-reject must be"),
    (["--min-blunder", "inf"], "--min-blunder must be"), (["--crs", "garbage"], "--crs 'garbage' is not a coordinate reference"),
])
def test_georef_blames_the_option_not_the_file(files, capsys, option, needle):
    rc = main(["georef", str(files / "survey.csv"), str(files / "picked.csv")] + option)
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith(f"error: {needle}") and "picked.csv" not in err and "Traceback" not in err


def test_georef_refuses_gcps_picked_far_from_the_cloud_it_applies_to(files, capsys):
    far = files / "far.csv"
    rows = (files / "picked.csv").read_text().splitlines()
    far.write_text("\n".join(f"{r.split()[0]} {float(r.split()[1]) + 1e7:.5f} {r.split()[2]} {r.split()[3]}"
                             for r in rows) + "\n")
    rc = main(["georef", str(files / "survey.csv"), str(far), "--apply", str(files / "cloud.ply"), "-o",
               str(files / "out.ply")])
    assert rc == 2 and "were not picked in its frame" in capsys.readouterr().err
    assert not (files / "out.ply").exists()
