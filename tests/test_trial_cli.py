"""Defects found by trying the commands as a user (docs/cli.md), each checked where a user saw it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from towerskel.core.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_batch_rate_counts_the_towers_done_not_those_failed(tmp_path, capsys):
    """'towerskel batch missing.ply' printed '0 of 1 towers done in 6.5 s ... (9.3 towers per minute)'."""
    code = main(["batch", str(tmp_path / "missing.ply"), "-o", str(tmp_path / "out"), "--workers", "1", "-q"])
    out = capsys.readouterr().out
    assert code == 1
    line = next(x for x in out.splitlines() if "towers done in" in x)
    assert line.startswith("0 of 1 towers done") and "(0.0 towers per minute)" in line, line


def test_analyse_bad_input_is_one_line_without_opensees_exit_message(tmp_path):
    """'towerskel analyse cloud.ply' printed its error line and then OpenSees's 'Process 0 Terminating'."""
    bad = tmp_path / "cloud.ply"
    bad.write_text("not a lattice\n")
    r = subprocess.run([sys.executable, "-m", "towerskel", "analyse", str(bad)], capture_output=True, text=True,
                       cwd=ROOT.parent, timeout=120)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "cloud.ply" in lines[0], r.stderr
    assert "Terminating" not in r.stdout + r.stderr


def test_inspection_summary_names_the_appliance_kinds_in_english():
    """The inspection HTML's summary said 'Antennas: 29 panels, 7 rrus, 6 dishs, 5 omnis'."""
    from towerskel.core.inspection.report_html import _summary

    r = {"plumb": {"measured": False, "reason": "no legs"}, "straightness": {"measured": False, "reason": ""},
         "antennas": {"measured": True, "azimuth_from": "the cloud's +y axis",
                      "items": [{"kind": k} for k in ("panel", "panel", "rru", "rru", "dish", "dish", "omni")]}}
    text = _summary(r)
    assert "2 panels, 2 radio units, 2 dishes, 1 omni antenna;" in text, text
    assert "rrus" not in text and "dishs" not in text


def test_run_with_ifc_on_a_sparse_cloud_does_not_ask_for_the_cloud_it_was_given(capsys):
    """'run pylon.laz --clean --formats ... ifc' on the AHN pylon printed 'members sized: all 234 by class
    defaults (give the cloud to measure them)': the cloud was given, none of its members held enough points."""
    from towerskel.core.cli import summary

    summary.print_bim_summary({"members": {"members": 234, "measured": 0, "source": "cloud"}})
    out = capsys.readouterr().out
    assert "give the cloud" not in out and "no member has enough points in the cloud" in out, out
    summary.print_bim_summary({"members": {"members": 12, "measured": 0, "source": "defaults"}})
    assert "give the cloud to measure them" in capsys.readouterr().out


def test_batch_summary_table_has_the_appliance_counts_and_contract_findings(tmp_path):
    """'batch towers/ --appliances --contract leases.csv' wrote the counts and the findings into the summary JSON
    only: the fleet table a tower owner reads (batch_summary.csv) had none of them."""
    import csv

    from towerskel.core.fleet import SUMMARY_COLUMNS, FleetResult, write_summary

    base = {c: None for c in SUMMARY_COLUMNS}
    ok = {**base, "tower": "a", "status": "ok", "appliances": {"panel": 3, "rru": 2, "dish": 1}, "contract_issues": 4}
    bad = {**base, "tower": "b", "status": "failed", "error": "b.ply: not a PLY file"}
    write_summary(FleetResult(rows=[ok, bad]), tmp_path / "s.csv")
    rows = list(csv.DictReader((tmp_path / "s.csv").open()))
    assert [rows[0][k] for k in ("panels", "radio_units", "dishes", "omnis", "contract_findings")] == \
        ["3", "2", "1", "0", "4"]
    assert all(rows[1][k] == "" for k in ("panels", "contract_findings"))
    write_summary(FleetResult(rows=[{**base, "tower": "c", "status": "ok"}]), tmp_path / "plain.csv")
    assert (tmp_path / "plain.csv").read_text().splitlines()[0] == ",".join(SUMMARY_COLUMNS)  # without: as before


def test_run_on_a_flat_cloud_ends_without_a_traceback(tmp_path, capsys):
    """'run flat.xyz --clean' (1,000 points on a 10 m square at one height) stopped with an IndexError from
    numpy.percentile: every point lay on the ground plane the sparse path fits, none above it."""
    import numpy as np

    rng = np.random.default_rng(0)
    path = tmp_path / "flat.xyz"
    np.savetxt(path, np.c_[rng.random((1000, 2)) * 10, np.zeros(1000)])
    code = main(["run", str(path), "--clean", "-q", "--no-plots", "-o", str(tmp_path / "out")])
    assert code == 0, capsys.readouterr().err
    assert "Traceback" not in capsys.readouterr().err


def test_analyse_printout_weights_add_up_and_the_load_direction_is_plain():
    """'analyse geo_clean.txt' printed 'weight 47.584 kN' on its first line and 'for a weight of 44.616 kN' two
    lines below, without saying the 49 members no support holds weigh the difference; and 'azimuth 0 deg' for a
    load along +x, where every other azimuth of the product counts clockwise from +y."""
    from towerskel.core.structural.analysis import summary_lines

    r = {"model": {"nodes": 3, "elements": 3, "frames": 3, "trusses": 0, "supports": 2, "support": "pinned",
                   "steel": {"name": "S355"}, "weight_kN": 47.584},
         "analysed": {"left_out_members": list(range(49))},
         "self_weight": {"converged": True, "weight_kN": 44.616, "reaction_kN": [0.0, 0.0, 44.616],
                         "difference_pct": 0.0, "top_displacement_mm": [0.0, 0.0, -0.363]},
         "lateral": {"converged": True, "load_kN": 10.0, "azimuth_deg": 0.0, "top_nodes": 4,
                     "reaction_kN": [-10.0, 0.0, 0.0], "top_displacement_mm": 38.55, "stiffness_kN_per_mm": 0.259},
         "mechanisms": []}
    text = "\n".join(summary_lines(r, "geo_clean.txt"))
    assert "49 member(s) no support holds (2.968 kN of the 47.584 kN)" in text, text
    assert "0 deg from +x towards +y" in text and "azimuth 0 deg" not in text


def test_a_lattice_text_file_given_as_a_cloud_is_named_as_such(tmp_path, capsys):
    """'clean tower_lattice.txt' (the raw lattice where a cloud goes; --raw takes it) said "non-numeric value
    'node' on line 30, column 1", reading the lattice as an XYZ cloud."""
    import numpy as np

    from towerskel.core import write_lattice_text
    from towerskel.core.lattice import Lattice

    lat = write_lattice_text(Lattice(np.array([[0.0, 0, 0], [0, 0, 3.0]]), np.array([[0, 1]])),
                             tmp_path / "tower_lattice.txt")
    for argv in (["clean", str(lat)], ["run", str(lat)], ["stats", str(lat), "-r", "0.1"]):
        assert main(argv + ["-q", "-o", str(tmp_path / "o")] if argv[0] != "stats" else argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "tower_lattice.txt: a TowerSkel lattice (text format), not a point cloud" in err[0]


def test_accuracy_of_points_in_another_frame_is_refused(tmp_path, capsys):
    """'accuracy surveyed.csv measured.csv' with the measured points still in the cloud's frame printed an RMSE
    of 48,825,607 cm and 'which would be no level' instead of saying the points are in another frame."""
    (tmp_path / "s.csv").write_text("id,x,y,z,role\nA,155000,463000,2\nB,155010,463000,2\nC,155000,463010,2\n"
                                    "D,155005,463005,30,CP\n")
    (tmp_path / "m.csv").write_text("id,x,y,z\nA,0,0,0\nB,10,0,0\nC,0,10,0\nD,5,5,28\n")
    assert main(["accuracy", str(tmp_path / "s.csv"), str(tmp_path / "m.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "m.csv: the measured points lie a median" in err[0] and "--transform" in err[0], err


def test_run_appliances_says_what_it_found_and_a_north_that_does_not_fit(capsys):
    """'run tower.las --clean --appliances' printed nothing of the inventory: not its counts, not its north, not
    that the file's CRS (RD New over UTM coordinates) did not fit, which left the azimuths on grid north."""
    from towerskel.core.cli import summary

    summary.print_appliance_summary({"measured": True, "counts": {"panel": 3, "dish": 1},
                                     "north": "grid north of EPSG:28992 (the tower lies outside its area of use)",
                                     "north_note": "the tower (lon 154.015, lat 84.818 in it) lies outside ...",
                                     "contract": {"contract": "leases.csv", "issues": 4}})
    cap = capsys.readouterr()
    assert "appliances: 3 panels, 1 dish (azimuths from grid north of EPSG:28992" in cap.out
    assert "contract leases.csv: 4 finding(s)" in cap.out
    assert "warning: appliances: the tower (lon 154.015" in cap.err
    summary.print_appliance_summary({"measured": True, "counts": {}, "north": "true north", "north_note": "x"})
    cap = capsys.readouterr()
    assert "appliances: none found (azimuths from true north)" in cap.out and not cap.err
