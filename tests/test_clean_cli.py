"""``towerskel clean`` on the command line: from a cloud, from a raw lattice, switches, errors."""

import numpy as np
import pytest

from towerskel.core.cli import main
from towerskel.core.export.text_format import read_lattice_text
from towerskel.core.io import write_ply
from towerskel.core.score import score_lattice
from towerskel.core.synthetic import default_tower


@pytest.fixture(scope="module")
def tower(tmp_path_factory):
    d = tmp_path_factory.mktemp("tower")
    cloud, truth = default_tower(n_points=200_000, seed=4)
    write_ply(d / "tower.ply", cloud)
    return d, truth


def test_clean_from_cloud_writes_classified_lattice(tower, capsys):
    d, truth = tower
    out = d / "out"
    assert main(["clean", str(d / "tower.ply"), "-o", str(out), "-q"]) == 0
    text = capsys.readouterr().out
    assert "parameters: r = " in text and "clean lattice:" in text
    lat = read_lattice_text(out / "tower_clean.txt")
    assert (out / "tower_clean.dxf").is_file()
    assert set(lat.edge_class) <= {"leg", "diagonal", "horizontal", "plan", "other"}
    s = score_lattice(truth, lat)
    assert s["recall"] > 0.93 and s["joints_found"] > 0.85
    # a second run over untouched outputs is allowed; a hand-edited file is protected
    assert main(["clean", str(d / "tower.ply"), "-o", str(out), "-q", "-r", "0.06", "-t", "1"]) == 0
    with open(out / "tower_clean.txt", "a") as fh:
        fh.write("# edited by hand\n")
    assert main(["clean", str(d / "tower.ply"), "-o", str(out), "-q"]) == 2
    assert "edited by hand" in (out / "tower_clean.txt").read_text()


def test_clean_from_raw_lattice_with_switches(tower, capsys):
    d, truth = tower
    raw_out = d / "raw"
    assert main(["run", str(d / "tower.ply"), "-o", str(raw_out), "-q", "--formats", "txt"]) == 0
    raw_txt = next(raw_out.glob("*_lattice.txt"))
    out = d / "from_raw"
    assert main(["clean", "--raw", str(raw_txt), "--cloud", str(d / "tower.ply"), "-o", str(out), "-q",
                 "--no-classify", "--max-gap", "0.5", "--formats", "txt"]) == 0
    lat = read_lattice_text(next(out.glob("*_clean.txt")))
    assert set(lat.edge_class) == {""}
    raw = read_lattice_text(raw_txt)
    assert lat.n_edges < raw.n_edges


def test_clean_errors(tower, capsys):
    d, _ = tower
    assert main(["clean"]) == 2
    assert "give a CLOUD" in capsys.readouterr().err
    assert main(["clean", str(d / "tower.ply"), "--merge-angle", "95", "-o", str(d / "x")]) == 2
    assert "--merge-angle must be an angle in degrees from 0 to 90" in capsys.readouterr().err
    assert main(["clean", str(d / "missing.ply"), "-o", str(d / "y")]) == 2


def test_clean_non_numeric_resolution_or_threshold_is_a_one_line_error(tmp_path, capsys):
    from towerskel.core.cli import main
    from towerskel.core.export.text_format import write_lattice_text
    from towerskel.core.lattice import Lattice

    raw = write_lattice_text(Lattice(np.array([[0.0, 0, 0], [0, 0, 2]]), np.array([[0, 1]])), tmp_path / "raw.txt")
    np.save(tmp_path / "c.npy", np.random.default_rng(0).uniform(0, 1, (200, 3)))
    for args in (["--raw", str(raw), "-r", "abc"], [str(tmp_path / "c.npy"), "-r", "0.1", "-t", "abc"]):
        assert main(["clean", *args, "-q", "-o", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and "must be a" in err, err


def test_clean_raw_of_a_sparse_scan_says_the_clouds_run_does_more(shared_data, tmp_path, capsys):
    """'clean --raw pylon_07CZ2_14_lattice.txt --cloud pylon_07CZ2_14.laz' gave 44 members, 27 of them inferred,
    against 285 from the cloud, with no word why: the raw lattice's voxel skeleton is all it cleans."""
    cloud = shared_data / "ahn_transmission_corridor" / "pylon_07CZ2_14.laz"
    assert main(["run", str(cloud), "-o", str(tmp_path / "run"), "-q", "--no-plots"]) == 0
    raw = tmp_path / "run" / "pylon_07CZ2_14_lattice.txt"
    capsys.readouterr()
    assert main(["clean", "--raw", str(raw), "--cloud", str(cloud), "-o", str(tmp_path / "c"), "-q"]) == 0
    err = capsys.readouterr().err
    assert "raw lattice of a sparse scan" in err and "run CLOUD --clean" in err, err


def test_clean_raw_of_a_dense_cloud_has_no_sparse_note(tower, tmp_path, capsys):
    d, _ = tower
    assert main(["run", str(d / "tower.ply"), "-o", str(tmp_path / "run"), "-q", "--formats", "txt"]) == 0
    capsys.readouterr()
    raw = next((tmp_path / "run").glob("*_lattice.txt"))
    assert main(["clean", "--raw", str(raw), "--cloud", str(d / "tower.ply"), "-o", str(tmp_path / "c"), "-q",
                 "--formats", "txt"]) == 0
    assert "sparse scan" not in capsys.readouterr().err
