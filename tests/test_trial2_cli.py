"""Trial as a user, second round: defects of the command line found by trying it (each test fails without its
fix)."""

import numpy as np

from towerskel.core.cli import main
from towerskel.core.io import write_ply


def _tiny(path, seed=0):
    rng = np.random.default_rng(seed)
    t = rng.uniform(-1, 1, 20_000)
    n = lambda: rng.normal(0, 0.01, len(t))  # noqa: E731
    write_ply(path, np.vstack([np.c_[t, n(), n() + 1], np.c_[n(), t, n() + 1], np.c_[n(), n(), t + 1]]))
    return path


def test_a_survey_compared_with_itself_is_refused(tmp_path, capsys):
    """'compare t2.ply t2.ply' (the same file twice) and 'compare RUN t2.ply' (a run folder and the cloud it
    ran on) printed 'no change found': a survey compared with itself shows no change whatever happened."""
    cloud = _tiny(tmp_path / "t.ply")
    assert main(["compare", str(cloud), str(cloud), "-o", str(tmp_path / "c1"), "-q", "--no-appliances"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "t.ply" in err[0] and "itself" in err[0]
    assert not (tmp_path / "c1").exists()  # refused before any work

    assert main(["run", str(cloud), "--clean", "-r", "0.05", "-t", "2", "-q", "-o", str(tmp_path / "run")]) == 0
    capsys.readouterr()
    assert main(["compare", str(tmp_path / "run"), str(cloud), "-o", str(tmp_path / "c2"), "-q", "--no-appliances",
                 "--no-html", "-r", "0.05", "-t", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "both surveys are of this one cloud" in err[0] and "t.ply" in err[0]
    assert not (tmp_path / "c2" / "compare.json").exists()
