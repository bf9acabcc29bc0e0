"""The fleet on Dask: many clouds, one task each, a corrupt one reported beside the others; the same
command against a running scheduler; the inputs a user can name."""

import json

import numpy as np
import pytest

from towerskel.core.cli import main
from towerskel.core.fleet import expand_inputs, tower_name
from towerskel.core.io import write_ply


def _tiny(seed):
    rng = np.random.default_rng(seed)
    t = rng.uniform(-1, 1, 20_000)
    n = lambda: rng.normal(0, 0.01, len(t))  # noqa: E731
    a = np.c_[t, n(), n() + 1]
    b = np.c_[n(), t, n() + 1]
    c = np.c_[n(), n(), t + 1]
    return np.vstack([a, b, c])


@pytest.fixture(scope="module")
def towers(tmp_path_factory):
    d = tmp_path_factory.mktemp("fleet")
    for k in range(2):
        write_ply(d / f"tower{k}.ply", _tiny(k))
    good = (d / "tower0.ply").read_bytes()
    (d / "corrupt.ply").write_bytes(good[: len(good) // 3])
    return d


def _summary(out):
    return {r["tower"]: r for r in json.loads((out / "batch_summary.json").read_text())["towers"]}


def test_a_corrupt_tower_is_reported_and_the_others_finish(towers, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["batch", str(towers), "-o", str(out), "-r", "0.05", "-t", "2", "--workers", "2", "-q"])
    cap = capsys.readouterr()
    assert code == 1  # one failed
    rows = _summary(out)
    assert set(rows) == {"tower0", "tower1", "corrupt"}
    assert rows["corrupt"]["status"] == "failed" and "truncated PLY" in rows["corrupt"]["error"]
    for k in ("tower0", "tower1"):
        assert rows[k]["status"] == "ok" and rows[k]["beams"] >= 4 and rows[k]["clean_members"] >= 2
        assert (out / k / f"{k}_clean.dxf").exists() and (out / k / f"{k}_report.json").exists()
    assert "2 of 3 towers done" in cap.out and "failed:" in cap.err
    assert (out / "batch_summary.csv").read_text().splitlines()[0].startswith("tower,source,status,error")


def test_the_same_command_against_a_running_scheduler(towers, tmp_path, capsys):
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=40) as cluster:
        out = tmp_path / "out"
        code = main(["batch", str(towers / "tower0.ply"), str(towers / "tower1.ply"), "-o", str(out),
                     "--scheduler", cluster.scheduler_address, "-r", "0.05", "-t", "2", "-q"])
    assert code == 0, capsys.readouterr().err
    rows = _summary(out)
    assert all(r["status"] == "ok" for r in rows.values()) and len(rows) == 2


def test_an_unreachable_scheduler_is_one_line(towers, tmp_path, capsys):
    code = main(["batch", str(towers / "tower0.ply"), "-o", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9",
                 "-q"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "cannot reach the Dask scheduler" in err


def test_inputs_folders_globs_lists_and_urls(towers, tmp_path):
    lst = tmp_path / "fleet.txt"
    lst.write_text(f"# my towers\n{towers / 'tower1.ply'}\nfile://{towers / 'tower0.ply'}\n\n")
    got = expand_inputs([str(towers / "tower0.ply"), str(towers / "*.ply"), f"@{lst}"])
    assert got[0].endswith("tower0.ply") and got.count(str(towers / "tower0.ply")) == 1
    assert str(towers / "corrupt.ply") in got
    # one cloud spelt as a path and as a file:// URL (or ./-relative) is one tower, run once
    assert f"file://{towers / 'tower0.ply'}" not in got and len(got) == 3
    assert tower_name(f"s3://bucket/site/T042.laz") == "T042"
    with pytest.raises(Exception, match="matches no file"):
        expand_inputs([str(tmp_path / "*.laz")])
    with pytest.raises(Exception, match="cannot read the list"):
        expand_inputs([f"@{tmp_path / 'missing.txt'}"])


def test_a_url_is_fetched_through_fsspec(towers):
    from towerskel.core.fleet import FleetOptions, process_tower

    row = process_tower(f"file://{towers / 'tower1.ply'}", str(towers / "url_out"),
                        FleetOptions(resolution=0.05, threshold=2))
    assert row["status"] == "ok", row["error"]
    assert row["tower"] == "tower1" and row["beams"] >= 4
