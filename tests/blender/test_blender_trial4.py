"""Defects found by the fourth user trial (real scans), in real headless Blender (trial4_scenarios.py)."""

import json

from blender_helpers import HERE, RESULT_ENV, run_py

SCRIPT = HERE / "trial4_scenarios.py"


def test_a_run_reports_its_quality_sentence_and_the_statistics_panel_shows_it(tmp_path):
    """The command line ends a run with 'quality: ...' (on an airborne pylon: the lattice chosen, its
    score, the members the points do not back); Run TowerSkel in Blender reported only the counts."""
    result = tmp_path / "result.json"
    res = run_py([SCRIPT, "a_run_tells_its_quality", tmp_path], env={RESULT_ENV: str(result)})
    out = res.stdout + res.stderr
    assert res.returncode == 0 and result.is_file(), out[-6000:]
    info = json.loads(result.read_text())
    kind = "Info" if info["verdict"] == "ok" else "Warning"
    assert f"{kind}: quality: {info['verdict_text'][:60]}" in out, out[-6000:]
    lines = info["panel_lines"]
    assert lines[0].startswith("Quality: ") and all(len(line) <= 60 for line in lines), lines
    assert " ".join(lines) == f"Quality: {info['verdict_text']}", lines  # wrapped, nothing left out
    assert info["unassessed"] == [], info
    # the run's message counts the inferred members too (the Statistics panel's clean line did, the message not)
    assert info["words_49"] == "clean: 246 joints, 292 members, 49 of them inferred (the points do not back them)"
    assert info["inferred"] == 0 and "; clean: " in out and "of them inferred" not in out, out[-3000:]
    labels = info["labels"]  # the Statistics panel's draw: its clean line, then the quality lines
    at = labels.index(lines[0])
    assert labels[at:at + len(lines)] == lines and any(x.startswith("Clean lattice: ") for x in labels[:at]), labels


def test_an_import_that_drops_nan_points_names_the_file(tmp_path):
    """The import warned '1 points with NaN/inf coordinates were dropped': no file named, '1 points'."""
    result = tmp_path / "result.json"
    res = run_py([SCRIPT, "an_import_names_the_file_whose_nan_points_it_dropped", tmp_path],
                 env={RESULT_ENV: str(result)})
    out = res.stdout + res.stderr
    assert res.returncode == 0 and result.is_file(), out[-6000:]
    assert json.loads(result.read_text())["points"] == 200, out[-3000:]
    assert "Warning: holed.xyz: 1 point with NaN or infinite coordinates dropped" in out, out[-3000:]
