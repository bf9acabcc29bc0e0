"""Trial as a user, second round: defects of the command line found by trying it (each test fails without its
fix)."""

import numpy as np

from towerskel.core.cli import main
from towerskel.core.io import write_ply


def _tiny(path, seed=0, n=5_000):
    rng = np.random.default_rng(seed)
    t = rng.uniform(-1, 1, n)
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


def test_score_with_the_truth_and_the_lattice_swapped_is_refused(tmp_path, capsys):
    """'score t1_clean.txt t1_truth.txt' (TRUTH LATTICE given the other way round) printed recall 99.1 % and
    precision 72.5 % -- the two swapped (99.6 / 84.0 the right way) -- with no word of it."""
    from towerskel.core.export.text_format import write_lattice_text
    from towerskel.core.lattice import Lattice

    nodes = [(0, 0, 0), (0, 0, 3), (2, 0, 0), (2, 0, 3)]
    truth = Lattice(nodes=nodes, edges=[(0, 1), (2, 3), (1, 3)], edge_class=["leg", "leg", "horizontal"])
    truth.meta["generator"] = "towerskel.synthetic"
    found = Lattice(nodes=nodes, edges=[(0, 1), (2, 3)], edge_class=["leg", "leg"])
    found.meta["stage"] = "clean lattice"
    write_lattice_text(truth, tmp_path / "t_truth.txt")
    write_lattice_text(found, tmp_path / "t_clean.txt")
    assert main(["score", str(tmp_path / "t_clean.txt"), str(tmp_path / "t_truth.txt"), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "t_truth.txt is a generator's ground truth" in err[0] and "give the truth first" in err[0]
    assert main(["score", str(tmp_path / "t_truth.txt"), str(tmp_path / "t_clean.txt"), "-q"]) == 0


def test_the_compare_report_states_no_uncertainty_for_a_change_without_a_value():
    """compare.html's close view of a missing member read 'missing: member D0085 (diagonal) ± its points back
    7 % of its middle ...': a '±' with nothing on either side."""
    from towerskel.core.compare.report_html import change_text

    missing = {"kind": "missing", "value": None, "unit": "", "sigma": None, "threshold": None,
               "note": "its points back 7 % of its middle in the later survey (100 % in the earlier)"}
    assert change_text(missing) == missing["note"]
    moved = {"kind": "moved", "value": 0.311292, "unit": "m", "sigma": 0.003588, "threshold": 0.014158, "note": ""}
    assert change_text(moved) == "31.1 cm ± 0.4 cm (threshold 1.4 cm)"


def test_a_lateral_load_with_nowhere_to_go_is_not_reported_as_converged():
    """'analyse' of the AHN pylon's measured-only lattice (its legs broken: the part its one support holds reaches
    no top) printed 'lateral 10 kN at the top (0 nodes ...): converged; ... top displacement 0.000 mm': a load
    applied to nothing, reported as a stiff tower."""
    from towerskel.core.lattice import Lattice
    from towerskel.core.structural import build_frame_model
    from towerskel.core.structural.analysis import analyse, summary_lines

    nodes = [(0, 0, 0), (0, 0, 1), (2, 0, 0), (2, 0, 1), (0, 0, 5), (0, 0, 6), (2, 0, 5), (2, 0, 6)]
    edges = [(0, 1), (2, 3), (1, 3), (4, 5), (6, 7), (5, 7)]
    lat = Lattice(nodes=nodes, edges=edges, edge_class=["leg", "leg", "horizontal", "leg", "leg", "horizontal"])
    res = analyse(build_frame_model(lat), lateral_force=10e3)
    assert res["lateral"]["converged"] is False and res["lateral"]["not_analysed"] is True
    line = next(x for x in summary_lines(res) if x.startswith("lateral"))
    assert line.startswith("lateral: not analysed: no top node in the part the supports hold"), line


def test_the_opensees_script_of_a_part_without_a_top_runs(tmp_path):
    """The OpenSees script of that lattice ended in 'ZeroDivisionError: division by zero' (its mean top
    displacement over TOP = [])."""
    import subprocess
    import sys

    from towerskel.core.lattice import Lattice
    from towerskel.core.structural import build_frame_model
    from towerskel.core.structural.opensees import write_opensees_script

    nodes = [(0, 0, 0), (0, 0, 1), (2, 0, 0), (2, 0, 1), (0, 0, 5), (0, 0, 6), (2, 0, 5), (2, 0, 6)]
    edges = [(0, 1), (2, 3), (1, 3), (4, 5), (6, 7), (5, 7)]
    lat = Lattice(nodes=nodes, edges=edges, edge_class=["leg", "leg", "horizontal", "leg", "leg", "horizontal"])
    script = write_opensees_script(build_frame_model(lat), tmp_path / "m.py", 10e3)
    assert "Load case 2: none: no top node" in script.read_text()
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "lateral: reactions" in run.stdout and "applied to nothing" in run.stdout, run.stdout
    from towerskel.core.structural.staad import write_staad

    std = write_staad(build_frame_model(lat), tmp_path / "m.std", 10e3).read_text()
    assert "* no top node in the part the supports hold: this load case applies no load" in std


def test_the_c2c_report_says_what_its_overlap_is():
    """c2c.html without --max-dist read 'max distance none m; unsigned distances; points beyond the max distance
    left out'."""
    from towerskel.core.survey.report_html import c2c_scope

    assert c2c_scope(None, None) == "no max distance: the overlap is the points inside the reference cloud's bounding box"
    assert c2c_scope(0.2, None).startswith("max distance 0.2 m:") and c2c_scope(0.2, None).endswith("left out")
    assert c2c_scope(0.2, 0.2).endswith("clamped at it")


def test_the_appliance_counts_are_written_in_words_as_the_inspection_writes_them():
    """'run --appliances' printed 'appliances: 12 panel, 7 dish, 5 omni' (and Blender's panel the same) where the
    inspection report says '10 panels, 3 radio units, 7 dishes, 5 omni antennas'."""
    from towerskel.core.inventory.report import counts_text

    got = counts_text({"panel": 12, "rru": 1, "dish": 7, "omni": 5})
    assert got == "12 panels, 1 radio unit, 7 dishes, 5 omni antennas", got
    assert counts_text({}) == "none found"


def test_the_appliances_overview_names_north_only_when_there_is_one():
    """The inspection's appliance overview of a cloud that is not georeferenced was titled 'plan (north up)' and
    'looking north' while the report says its azimuths are from the cloud's +y axis."""
    from types import SimpleNamespace

    from towerskel.core.inventory.plots import view_titles

    local = [SimpleNamespace(north="the cloud's +y axis (the cloud is not georeferenced)")]
    assert view_titles(local) == ("plan (the cloud's +y up)", "looking +y", "looking -x")
    assert view_titles([SimpleNamespace(north="true north")])[0] == "plan (north up)"
    assert view_titles([SimpleNamespace(north="grid north of EPSG:28992")])[1] == "looking north"


def test_the_inspection_elevations_name_north_only_when_there_is_one(tmp_path):
    """The inspection's elevations of a cloud that is not georeferenced said 'looking north', 'x (east, m)',
    'y (north, m)' over a report whose north is the cloud's +y axis: the same picture for both claims."""
    from towerskel.core.inspection.plots import elevations
    from towerskel.core.lattice import Lattice

    lat = Lattice(nodes=[(0, 0, 0), (0, 0, 3), (2, 0, 0), (2, 1, 3)], edges=[(0, 1), (2, 3)], edge_class=["leg"] * 2)
    assert elevations(lat, None, {}, "the cloud's +y axis") != elevations(lat, None, {}, "true north")
    assert elevations(lat, None, {}, "grid north of EPSG:28992") == elevations(lat, None, {}, "true north")


def test_the_compare_verdict_says_when_members_could_not_be_measured():
    """'compare' of the AHN pylon with a copy of its file printed 'no change found' while all 112 of its members
    were 'not measured' (a sparse airborne scan shows no member clearly enough): no finding at all."""
    from towerskel.core.compare.outputs import verdict_text

    assert verdict_text(0, {}, {"not measured": 112}, 112) == (
        "no change found; none of the 112 members could be measured (their points do not show them clearly in "
        "both surveys)")
    assert verdict_text(0, {}, {"measured": 232}, 232) == "no change found"
    assert verdict_text(2, {"missing": 1, "moved": 1}, {"measured": 230, "not measured": 2}, 232).startswith(
        "2 changes: 1 missing, 1 moved; 2 of the 232 members not measured")


def test_a_change_measured_without_a_stated_error_prints():
    """compare's printout formatted every change's value with its error, so a change with a value and no error
    (``sigma`` None) ended in a TypeError after the whole comparison had run."""
    from towerskel.core.cli.cmd_compare import change_line

    base = {"kind": "moved", "what": "appliance", "id": "A003", "class": "panel", "unit": "m"}
    assert change_line({**base, "value": 0.312, "sigma": 0.011}) == "  moved: appliance A003 (panel) 31.2 ± 1.1 cm"
    assert change_line({**base, "value": 0.312, "sigma": None}) == "  moved: appliance A003 (panel) 31.2 cm"
    assert change_line({**base, "unit": "deg", "value": 5.04, "sigma": None}).endswith("(panel) +5.04°")
    assert change_line({**base, "kind": "removed", "value": None, "sigma": None}) == "  removed: appliance A003 (panel)"
