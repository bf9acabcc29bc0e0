"""``towerskel compare`` on files: the outputs, the overwrite policy, a run's folder as a survey, and pairs on
Dask (a bad pair reported beside a good one)."""

from __future__ import annotations

import json

import pytest

from towerskel.core.cli import main
from towerskel.core.cloud import PointCloud
from towerskel.core.io import write_ply
from towerskel.core.synthetic import build_tower, get_preset, sample_cloud
from towerskel.core.synthetic.deform import find_member, plant_changes

N = 250_000


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("surveys")
    truth = build_tower(get_preset("default"))
    gone = find_member(truth, "diagonal", 2.2, 20.0)
    later = plant_changes(truth, [{"kind": "missing", "member": gone}])
    write_ply(d / "y2024.ply", sample_cloud(truth, N, seed=31))
    c = sample_cloud(later, N, seed=32, noise=0.02)
    write_ply(d / "y2026.ply", PointCloud.from_global(c.global_xyz() + [0.04, 0.01, -0.02]))
    c = sample_cloud(truth, N, seed=33)
    write_ply(d / "same.ply", PointCloud.from_global(c.global_xyz() + [-0.02, 0.03, 0.01]))
    return d


def test_cli_writes_every_output_and_says_the_change(files, tmp_path, capsys):
    out = tmp_path / "cmp"
    rc = main(["compare", str(files / "y2024.ply"), str(files / "y2026.ply"), "-o", str(out), "-q",
               "--no-appliances"])
    text = capsys.readouterr().out
    assert rc == 1, text  # changes found
    assert "missing: member D" in text and "1 change: 1 missing" in text
    names = {p.name for p in out.iterdir()}
    assert {"compare.json", "compare_changes.csv", "compare_changes.txt", "compare_changes.dxf", "compare.html",
            "y2024_members.txt", "y2026_members.txt"} <= names
    html = (out / "compare.html").read_text()
    assert html.count("<img") >= 2 and "missing" in html  # the before / after views and the close view
    rep = json.loads((out / "compare.json").read_text())
    assert rep["summary"]["changes"] == 1 and rep["earlier"]["points"] == N
    # again: refused over a file edited by hand, accepted over its own outputs
    assert main(["compare", str(files / "y2024.ply"), str(files / "y2026.ply"), "-o", str(out), "-q",
                 "--no-appliances", "--no-html"]) == 1
    (out / "compare_changes.csv").write_text("edited\n")
    capsys.readouterr()
    assert main(["compare", str(files / "y2024.ply"), str(files / "y2026.ply"), "-o", str(out), "-q",
                 "--no-appliances", "--no-html"]) == 2
    assert "compare_changes.csv" in capsys.readouterr().err


def test_cli_an_earlier_run_folder_as_the_earlier_survey(files, tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["run", str(files / "y2024.ply"), "--clean", "-q", "-o", str(run)]) == 0
    rc = main(["compare", str(run), str(files / "same.ply"), "-o", str(tmp_path / "c"), "-q", "--no-appliances",
               "--no-html"])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "no change found" in text and "earlier: " in text and "y2024_clean.txt" in text


def test_pairs_on_dask_good_and_bad(files, tmp_path, capsys):
    pairs = tmp_path / "pairs.csv"
    pairs.write_text(f"earlier,later,name\n{files / 'y2024.ply'},{files / 'same.ply'},quiet\n"
                     f"{files / 'y2024.ply'},missing.ply,broken\n")
    out = tmp_path / "batch"
    rc = main(["compare", "--pairs", str(pairs), "--workers", "1", "-o", str(out), "-q", "--no-appliances",
               "--no-html"])
    assert rc == 1  # one pair failed
    rows = {r["pair"]: r for r in json.loads((out / "compare_summary.json").read_text())["pairs"]}
    assert rows["quiet"]["status"] == "ok" and rows["quiet"]["changes"] == 0
    assert rows["broken"]["status"] == "failed" and "missing.ply" in rows["broken"]["error"]
    assert (out / "quiet" / "compare.json").is_file()
    assert (out / "compare_summary.csv").read_text().startswith("pair,earlier,later,status")


def test_pairs_file_errors_name_the_line(tmp_path, capsys):
    pairs = tmp_path / "pairs.csv"
    pairs.write_text("a.ply\n")
    assert main(["compare", "--pairs", str(pairs)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "line 1" in err and "pairs.csv" in err
    assert main(["compare", str(pairs)]) == 2
    assert "SURVEY_A and SURVEY_B" in capsys.readouterr().err


def test_a_pair_of_one_file_is_refused_with_its_line(tmp_path, capsys):
    """``compare --pairs`` ran a pair whose earlier and later are one file (the command line's two surveys are
    refused so since 886cbf5): a survey compared with itself shows no change whatever happened."""
    (tmp_path / "a.ply").write_text("ply\n")
    pairs = tmp_path / "pairs.csv"
    pairs.write_text("earlier,later\na.ply,b.ply\na.ply,./a.ply\n")
    assert main(["compare", "--pairs", str(pairs), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "line 3" in err and "pairs.csv" in err and "one file" in err
    assert not (tmp_path / "out").exists()
