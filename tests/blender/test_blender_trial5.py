"""Defects found by the fifth user trial (the owner's job, the add-on end to end), in real headless Blender
(trial5_scenarios.py)."""

import json

from blender_helpers import HERE, RESULT_ENV, run_py, run_scenario

SCRIPT = HERE / "trial5_scenarios.py"


def test_appliances_edited_by_hand_are_told_apart_retyped_and_never_replaced_unasked(tmp_path):
    info = run_scenario("hand_edits_of_appliances", tmp_path, script=SCRIPT)
    # untouched items are as found after Blender's update (every one read 'hand': the export said so)
    assert info["as_found"] == {"P01": "measured", "R01": "measured", "D01": "measured", "O01": "measured"}, info
    assert info["sources"]["R01"] == "measured" and info["sources"]["P01"] == "hand", info
    assert info["retyped"] == ["rru", "hand"] and "D01 rru" in info["names"], info
    refused = info["refused"]
    assert "2 appliance(s)" in refused and "'P01 panel'" in refused and "'D01 rru'" in refused, refused
    assert "Replace edited" in refused and "\n" not in refused, refused
    assert len(info["names"]) == 4 and "P01 panel" in info["names"], info  # nothing replaced
    # the PLY names no CRS: an IFC's CRS would come from the Appliances panel, not 'from the point cloud'
    assert info["crs_source"].startswith("given in Blender's Appliances panel"), info


def test_compare_surveys_refuses_clouds_in_different_crss(tmp_path):
    info = run_scenario("compare_refuses_another_crs", tmp_path, script=SCRIPT)
    assert info["crs"] == "EPSG:32633", info
    refused = info["refused"]
    assert "different CRSs" in refused and "EPSG:32632" in refused and "\n" not in refused, refused


def test_a_rerun_that_keeps_an_edited_lattice_says_its_appliances_stay_with_it(tmp_path):
    result = tmp_path / "result.json"
    res = run_py([SCRIPT, "rerun_says_where_the_appliances_stay", tmp_path], env={RESULT_ENV: str(result)})
    out = res.stdout + res.stderr
    assert res.returncode == 0 and result.is_file(), out[-6000:]
    info = json.loads(result.read_text())
    assert info["with_kept"] == 4 and info["with_new"] == 0, info
    assert (f"Warning: '{info['kept']}' was edited by hand: kept as it is and hidden" in out
            and f"its 4 appliance(s) stay with '{info['kept']}' (the new one exports none until Find "
                "Appliances)" in out), out[-3000:]
