"""``towerskel run`` from the command line ends without the interpreter's teardown (cli.main, FAST_EXIT):
its outputs whole, its exit status and messages kept; called with a list, main returns."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

CODE = ("import atexit, sys\n"
        "atexit.register(lambda: print('teardown ran', file=sys.stderr))\n"
        "sys.argv = ['towerskel'] + sys.argv[1:]\n"
        "from towerskel.core.cli import main\n"
        "sys.exit(main())\n")


def _cloud(tmp_path):
    rng = np.random.default_rng(0)
    t = rng.random(20000)
    legs = np.stack([np.c_[np.full_like(t, x), np.full_like(t, y), 6 * t] for x, y in ((0, 0), (2, 0), (2, 2), (0, 2))])
    pts = legs.reshape(-1, 3)[rng.permutation(80000)] + rng.normal(0, 0.01, (80000, 3))
    f = tmp_path / "legs.xyz"
    np.savetxt(f, pts, fmt="%.4f")
    return f


def _cli(*argv, env=None):
    return subprocess.run([sys.executable, "-c", CODE, *map(str, argv)], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, timeout=300)


def test_run_ends_at_once_with_its_outputs_whole(tmp_path):
    cloud = _cloud(tmp_path)
    out = tmp_path / "o"
    r = _cli("run", cloud, "-r", "0.1", "-t", "2", "-o", out, "-q")
    assert r.returncode == 0, r.stderr
    assert "teardown ran" not in r.stderr  # the exit handlers were skipped ...
    assert f"wrote {out / 'legs_report.json'}" in r.stdout  # ... after everything was printed
    manifest = json.loads((out / ".towerskel-outputs.json").read_text())
    assert manifest["last_run"]["complete"] and "legs_preview.png" in manifest["files"]
    assert json.loads((out / "legs_report.json").read_text())["graph"]["beams"] > 0
    # an error: status 2 and the one line, also ended at once
    r = _cli("run", tmp_path / "missing.xyz", "-o", tmp_path / "m", "-q")
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "teardown ran" not in r.stderr
    # the exit handlers run when asked for, and for the commands that do not end at once
    r = _cli("run", cloud, "-r", "0.1", "-t", "2", "-o", out, "-q", env={"TOWERSKEL_NO_FAST_EXIT": "1"})
    assert r.returncode == 0 and "teardown ran" in r.stderr
    r = _cli("stats", cloud, "-r", "0.1")
    assert r.returncode == 0 and "teardown ran" in r.stderr


def test_main_called_with_a_list_returns(tmp_path, capsys):
    from towerskel.core.cli import main

    assert main(["run", str(_cloud(tmp_path)), "-r", "0.1", "-t", "2", "-o", str(tmp_path / "o"), "-q",
                 "--no-plots"]) == 0
    assert "wrote" in capsys.readouterr().out
