"""The command line: run / stats / sweep / demo, outputs, overwrite policy, bad input."""

import csv
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from towerskel.core.cli import main
from towerskel.core.cli.console import ConsoleProgress, format_table
from towerskel.core.export.dxf import read_dxf
from towerskel.core.export.outputs import OutputSet, written_by_towerskel
from towerskel.core.export.text_format import read_lattice_text
from towerskel.core.report import json_safe, write_json_report

ROOT = Path(__file__).resolve().parent.parent
OFFSET = np.array([155000.0, 463000.0, 10.0])


def _plus_cloud(n_per_bar=3000, seed=0):
    """Two 2 m bars crossing at their middles (a plus), 1 cm noise, georeferenced."""
    rng = np.random.default_rng(seed)
    t = rng.uniform(-1, 1, n_per_bar)
    noise = lambda: rng.normal(0, 0.01, n_per_bar)  # noqa: E731
    a = np.c_[t, noise(), noise()]
    b = np.c_[noise(), t, noise()]
    return np.vstack([a, b]) + OFFSET + [1.0, 1.0, 1.0]


@pytest.fixture(scope="module")
def cloud_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("cloud")
    f = d / "plus.xyz"
    np.savetxt(f, _plus_cloud(), fmt="%.6f")
    return f


def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_run_writes_consistent_outputs(tmp_path, cloud_file, capsys):
    out = tmp_path / "out"
    code, stdout, stderr = _run(capsys, "run", cloud_file, "-r", "0.05", "-t", "2", "-o", out, "-q")
    assert code == 0, stderr
    assert stderr == ""  # --quiet: no progress lines
    dxf, txt, rep = out / "plus_lattice.dxf", out / "plus_lattice.txt", out / "plus_report.json"
    assert dxf.is_file() and txt.is_file() and rep.is_file()
    report = json.loads(rep.read_text())
    lat = read_lattice_text(txt)
    from_dxf = read_dxf(dxf)
    assert report["graph"]["nodes"] == lat.n_nodes == from_dxf.n_nodes
    assert report["graph"]["beams"] == lat.n_edges == from_dxf.n_edges
    assert lat.n_edges >= 4  # a plus: four arms (plus whatever noise adds)
    assert np.abs(lat.nodes - from_dxf.nodes).max() < 1e-9
    assert np.allclose(lat.offset, report["cloud"]["offset"])
    assert lat.meta["resolution"] == 0.05 and lat.meta["threshold"] == 2
    assert lat.meta["source"] == str(cloud_file)
    # real-world coordinates in the text file
    assert (lat.global_nodes()[:, 0] > 155000).all()
    # the statistics row and the counts are printed
    assert "active voxels" in stdout and "accepted points" in stdout
    vox = report["voxels"]
    assert str(vox["active_voxels"]) in stdout
    assert report["filter"]["accepted_points"] + report["filter"]["rejected_points"] == 6000
    assert {"read", "voxelize", "filter", "skeletonize", "graph", "write"} <= set(report["timings"])
    for p in (dxf, txt, rep):
        assert f"wrote {p}" in stdout


def test_run_overwrite_policy(tmp_path, cloud_file, capsys):
    out = tmp_path / "o"
    args = ("run", cloud_file, "-r", "0.1", "-o", out, "-q", "--formats", "txt", "json")
    assert _run(capsys, *args)[0] == 0
    txt = out / "plus_lattice.txt"
    assert written_by_towerskel(txt)
    assert not (out / "plus_lattice.dxf").exists()  # --formats respected
    # an untouched output of an earlier run is replaced without asking
    assert _run(capsys, *args)[0] == 0
    # a hand-edited lattice is not
    edited = txt.read_text() + "# my fix\n"
    txt.write_text(edited)
    code, _, err = _run(capsys, *args)
    assert code == 2
    assert "refusing to overwrite" in err and str(txt) in err and "--force" in err
    assert txt.read_text() == edited
    # a file towerskel never wrote is not either
    (out / "plus_report.json").unlink()
    (out / "plus_report.json").write_text("{}")
    txt.unlink()
    assert _run(capsys, *args)[0] == 2
    # --force does
    assert _run(capsys, *args, "--force")[0] == 0
    assert json.loads((out / "plus_report.json").read_text())["graph"]["beams"] >= 1


def test_run_empty_volume_is_a_warning_not_a_crash(tmp_path, cloud_file, capsys):
    code, stdout, stderr = _run(capsys, "run", cloud_file, "-r", "0.05", "-t", "100000", "-o", tmp_path, "-q")
    assert code == 0
    assert "warning:" in stderr and "threshold" in stderr
    lat = read_lattice_text(tmp_path / "plus_lattice.txt")
    assert lat.n_nodes == 0 and lat.n_edges == 0


def test_stats_table_and_csv(tmp_path, cloud_file, capsys):
    f = tmp_path / "s.csv"
    code, stdout, _ = _run(capsys, "stats", cloud_file, "-r", "0.05", "0.1", "--csv", f, "-q")
    assert code == 0
    rows = list(csv.DictReader(f.open()))
    assert [float(r["resolution"]) for r in rows] == [0.05, 0.1]
    assert all(int(r["active_voxels"]) > 0 for r in rows)
    assert int(rows[0]["active_voxels"]) > int(rows[1]["active_voxels"])  # finer grid, more voxels
    r0 = rows[0]
    mean = float(r0["mean_points_per_voxel"])
    assert mean == pytest.approx(6000 / int(r0["active_voxels"]))
    assert int(r0["max_points_per_voxel"]) >= mean
    # the grid is floor(extent / r) + 1 per axis
    xyz = _plus_cloud()
    ext = xyz.max(axis=0) - xyz.min(axis=0)
    assert [int(r0[k]) for k in ("nx", "ny", "nz")] == (np.floor(ext / 0.05) + 1).astype(int).tolist()
    assert f"{r0['nx']}x{r0['ny']}x{r0['nz']}" in stdout


def test_sweep_tables_and_csvs(tmp_path, cloud_file, capsys):
    code, stdout, stderr = _run(capsys, "sweep", cloud_file, "-r", "0.05", "0.1", "-t", "1", "5", "40", "-o", tmp_path,
                                "-q")
    assert code == 0, stderr
    vox = list(csv.DictReader((tmp_path / "plus_sweep_voxels.csv").open()))
    counts = list(csv.DictReader((tmp_path / "plus_sweep_counts.csv").open()))
    assert len(vox) == 2 and len(counts) == 6
    assert [(float(r["resolution"]), int(r["threshold"])) for r in counts] == [
        (0.05, 1), (0.05, 5), (0.05, 40), (0.1, 1), (0.1, 5), (0.1, 40)]
    for r in counts:
        assert int(r["accepted_points"]) + int(r["rejected_points"]) == 6000
    acc = [int(r["accepted_points"]) for r in counts[:3]]
    assert acc[0] == 6000 and acc[0] >= acc[1] >= acc[2]  # a higher threshold rejects more
    # the sweep's counts equal a single run's at the same parameters
    _run(capsys, "run", cloud_file, "-r", "0.05", "-t", "5", "-o", tmp_path / "single", "-q", "--formats", "json")
    single = json.loads((tmp_path / "single" / "plus_report.json").read_text())
    assert int(counts[1]["nodes"]) == single["graph"]["nodes"]
    assert int(counts[1]["beams"]) == single["graph"]["beams"]
    assert "accepted points" in stdout and "max pts/voxel" in stdout


BAD_INPUTS = [
    (["run", "{missing}"], "file not found"),
    (["run", "{unknown}"], "unknown file type"),
    (["run", "{cloud}", "-r", "0"], "resolution"),
    (["run", "{cloud}", "-r", "-0.05"], "resolution"),
    (["run", "{cloud}", "-t", "-3"], "threshold"),
    (["stats", "{cloud}", "-r", "0"], "resolution"),
    (["sweep", "{cloud}", "-r", "0.1", "-1", "-t", "1"], "resolution"),
    (["run", "{cloud}", "--min-branch", "-2"], "min-branch"),
]


@pytest.mark.parametrize("argv,words", BAD_INPUTS)
def test_bad_input_one_line_exit_2(tmp_path, cloud_file, capsys, argv, words):
    unknown = tmp_path / "cloud.foo"
    unknown.write_text("1 2 3\n")
    fill = {"missing": tmp_path / "nope.ply", "unknown": unknown, "cloud": cloud_file}
    argv = [a.format(**fill) for a in argv] + (["-o", str(tmp_path / "o")] if argv[0] != "stats" else [])
    code, stdout, stderr = _run(capsys, *argv)
    assert code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert words in lines[0]
    assert not (tmp_path / "o").exists()  # nothing written on refusal


def _subprocess(*argv, cwd=None):
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    return subprocess.run([sys.executable, "-m", "towerskel", *map(str, argv)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=300)


def test_python_m_towerskel_run_and_errors(tmp_path, cloud_file):
    p = _subprocess("run", cloud_file, "-r", "0.1", "-o", tmp_path / "o")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "o" / "plus_lattice.dxf").is_file()
    assert "Traceback" not in p.stderr
    bad = _subprocess("run", tmp_path / "missing.las")
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [f"error: {tmp_path / 'missing.las'}: file not found"]
    neg = _subprocess("stats", cloud_file, "-r", "-1")
    assert neg.returncode == 2 and "Traceback" not in neg.stderr and len(neg.stderr.strip().splitlines()) == 1


def test_console_script_and_help():
    exe = Path(sys.executable).parent / "towerskel"
    assert exe.is_file(), "console script not installed (run scripts/dev.py setup)"
    p = subprocess.run([str(exe), "--help"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0
    for cmd in ("run", "sweep", "stats", "demo"):
        assert cmd in p.stdout
    for cmd in ("run", "sweep", "stats", "demo"):
        h = subprocess.run([str(exe), cmd, "--help"], capture_output=True, text=True, timeout=120)
        assert h.returncode == 0
        assert "examples:" in h.stdout and "metres" in h.stdout


def test_default_outdir_is_in_the_current_folder(tmp_path, cloud_file):
    p = _subprocess("run", cloud_file, "-r", "0.1", "-q", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "plus_towerskel" / "plus_lattice.txt").is_file()


def test_demo_small_tower(tmp_path, capsys):
    out = tmp_path / "demo"
    code, stdout, stderr = _run(capsys, "demo", "--points", "60000", "-r", "0.1", "-o", out, "-q")
    assert code == 0, stderr
    for name in ("tower.ply", "tower_truth.txt", "tower_lattice.dxf", "tower_lattice.txt", "tower_clean.dxf",
                 "tower_clean.txt", "tower_report.json"):
        assert (out / name).is_file(), name
    report = json.loads((out / "tower_report.json").read_text())
    assert set(report["score"]) == {"raw", "clean"}
    assert 0 < report["score"]["raw"]["recall"] <= 1
    clean = read_dxf(out / "tower_clean.dxf")
    assert {c for c in clean.edge_class} <= {"leg", "diagonal", "horizontal", "plan", "other", ""}
    assert any(clean.edge_class)
    assert "score against the ground truth" in stdout and "recall" in stdout
    # a second demo replaces its own untouched outputs
    assert _run(capsys, "demo", "--points", "60000", "-r", "0.1", "-o", out, "-q", "--no-clean")[0] == 0


# ---------------------------------------------------------------- pieces
def test_console_progress_modes():
    s = io.StringIO()
    p = ConsoleProgress(stream=s, tty=False, show_after=0.0)
    p("voxelize", 0.0)
    p("voxelize", 1.0)
    p("skeletonize", 0.0)
    p("graph", 0.0)  # a new stage ends the previous one
    p.close()
    lines = s.getvalue().splitlines()
    assert [l.split()[0] for l in lines] == ["voxelize", "skeletonize", "graph"]
    assert all("done in" in l for l in lines) and "\r" not in s.getvalue()

    s = io.StringIO()
    p = ConsoleProgress(stream=s, tty=True, show_after=0.0)
    p("skeletonize", 0.0)
    p("skeletonize", 0.5)
    p("skeletonize", 1.0)
    p.close()
    assert "\r" in s.getvalue() and "50%" in s.getvalue() and "done in" in s.getvalue()

    s = io.StringIO()
    p = ConsoleProgress(stream=s, quiet=True, show_after=0.0)
    p("a", 0.0)
    p("a", 1.0)
    p.close()
    assert s.getvalue() == "" and "a" in p.timings

    s = io.StringIO()
    p = ConsoleProgress(stream=s, tty=False)  # default: quick stages stay silent
    p("quick", 0.0)
    p("quick", 1.0)
    assert s.getvalue() == ""


def test_console_progress_says_nothing_done_for_a_failed_stage():
    s = io.StringIO()
    with pytest.raises(RuntimeError):
        with ConsoleProgress(stream=s, tty=True, show_after=0.0) as p:
            p("read", 0.0)
            p("read", 0.3)
            raise RuntimeError("boom")
    assert "done" not in s.getvalue()
    assert s.getvalue().endswith("\r\x1b[K")  # the updating line is cleared for the error message


def test_format_table_aligns_numbers_right():
    t = format_table(["name", "n"], [["a", 5], ["bbb", 1234]]).splitlines()
    assert t[0].startswith("name") and t[2].endswith("   5") and t[3].endswith("1234")
    assert len({len(l) for l in t}) == 1


def test_json_report_is_strict_json(tmp_path):
    rep = {"a": np.int64(3), "b": np.float32(0.5), "c": np.arange(3), "d": float("nan"), "e": (1, 2),
           "f": {"g": np.bool_(True)}, "p": tmp_path}
    f = write_json_report(rep, tmp_path / "r.json")
    back = json.loads(f.read_text())
    assert back == {"a": 3, "b": 0.5, "c": [0, 1, 2], "d": None, "e": [1, 2], "f": {"g": True}, "p": str(tmp_path)}
    assert json_safe(np.float64("inf")) is None


def test_output_set_never_writes_over_the_input(tmp_path):
    cloud = tmp_path / "c.txt"
    cloud.write_text("1 2 3\n")
    from towerskel.core.errors import TowerSkelError

    with pytest.raises(TowerSkelError, match="would overwrite the command's input"):
        OutputSet([cloud], force=True, protect=[cloud]).check()


def test_convert_onto_its_own_input_is_refused_in_convert_terms(tmp_path, capsys):
    # convert has no -o and its input is a lattice: the message must not speak of a cloud or of -o
    from towerskel.core.export.text_format import write_lattice_text
    from towerskel.core.lattice import Lattice

    f = write_lattice_text(Lattice(np.array([[0.0, 0, 0], [1, 0, 0]]), np.array([[0, 1]])), tmp_path / "l.txt")
    before = f.read_bytes()
    assert main(["convert", str(f), str(f), "--force"]) == 2
    err = capsys.readouterr().err
    assert "overwrite the command's input" in err and "cloud" not in err and " -o " not in err
    assert f.read_bytes() == before


def test_convert_text_to_dxf_and_back(tmp_path, capsys):
    from towerskel.core.export.text_format import write_lattice_text
    from towerskel.core.lattice import Lattice

    nodes = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 2.0]]) + 0.25
    lat = Lattice(nodes, [[0, 1], [1, 2]], offset=OFFSET, edge_class=["horizontal", "leg"],
                  edge_paths=[np.array([nodes[0], [0.5, 0.1, 0.2], nodes[1]]), nodes[[1, 2]]])
    src = write_lattice_text(lat, tmp_path / "a.txt")
    code, stdout, _ = _run(capsys, "convert", src, tmp_path / "a.dxf")
    assert code == 0 and "3 nodes, 2 beams (classes: horizontal, leg)" in stdout
    code, _, _ = _run(capsys, "convert", tmp_path / "a.dxf", tmp_path / "b.txt")
    assert code == 0
    back = read_lattice_text(tmp_path / "b.txt")
    assert np.abs(back.nodes - lat.nodes).max() < 1e-9 and np.array_equal(back.offset, lat.offset)
    assert back.edge_class == lat.edge_class and len(back.edge_paths[0]) == 3
    # the output is protected like every other
    (tmp_path / "b.txt").write_text((tmp_path / "b.txt").read_text() + "# edited\n")
    code, _, err = _run(capsys, "convert", tmp_path / "a.dxf", tmp_path / "b.txt")
    assert code == 2 and "refusing to overwrite" in err
    code, _, err = _run(capsys, "convert", src, tmp_path / "a.obj")
    assert code == 2 and "unknown lattice file type '.obj'" in err


def test_unknown_option_is_reported_with_the_sub_command_usage(capsys):
    with pytest.raises(SystemExit) as e:
        main(["stats", "cloud.ply", "-r", "0.1", "-t", "1"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "usage: towerskel stats" in err and "towerskel stats: error: unrecognized arguments: -t 1" in err


def test_output_folder_blocked_by_a_file_names_the_file(tmp_path):
    from towerskel.core.errors import TowerSkelError

    f = tmp_path / "tower.ply"
    f.write_text("not a folder\n")
    for out in (f, f / "sub"):
        with pytest.raises(TowerSkelError, match="a file of that name is in the way") as e:
            OutputSet([out / "x.txt"]).prepare()
        assert str(e.value).startswith(str(f))
    assert f.read_text() == "not a folder\n"


@pytest.mark.parametrize("cmd", ["run", "sweep"])
def test_min_branch_nan_or_inf_is_a_one_line_error(tmp_path, capsys, cmd):
    np.save(tmp_path / "c.npy", np.random.default_rng(0).uniform(0, 1, (200, 3)))
    for v in ("nan", "inf"):
        assert main([cmd, str(tmp_path / "c.npy"), "-r", "0.2", "-t", "1", "--min-branch", v, "-q",
                     "-o", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: --min-branch must be a whole number") and "Traceback" not in err
