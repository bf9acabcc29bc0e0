"""Defects found by trying the add-on as a user, in real headless Blender (trial_scenarios.py, one process each)."""

from pathlib import Path

import pytest

from blender_helpers import HERE, ROOT, run_scenario

SCRIPT = HERE / "trial_scenarios.py"
AHN = ROOT.parent / "shared" / "data" / "ahn_transmission_corridor" / "pylon_07CZ2_14.laz"


@pytest.mark.skipif(not AHN.is_file(), reason=f"the shared real-data folder is absent ({AHN.parent})")
def test_choose_parameters_then_run_gives_the_command_lines_lattice(tmp_path):
    """Choose Parameters filled in the automatic values and Run ran them as the user's own: on the AHN pylon it
    drew the voxels' skeleton, 44 members of which 85 % unclassified, where 'towerskel run --clean' draws 234."""
    info = run_scenario("choose_then_run_is_the_command_lines_run", tmp_path, str(AHN), script=SCRIPT, timeout=600)
    assert info["chosen"] == info["core"] and info["chosen"] > 2 * info["typed"], info


@pytest.mark.skipif(not AHN.is_file(), reason=f"the shared real-data folder is absent ({AHN.parent})")
def test_inferred_members_are_drawn_apart_and_counted_as_in_the_files(tmp_path):
    """Blender drew the AHN pylon's 32 inferred members (27 of them legs from a template or unsupported) in
    their class colours, like the measured ones, and its Statistics panel said '234 members' only, where the
    DXF puts them on _INFERRED layers and the preview and the IFC draw them orange.  Its FE export said 'members
    sized in the cloud' where 'towerskel run' says no member holds enough points to be measured."""
    info = run_scenario("inferred_members_shown_and_counted_as_in_every_output", tmp_path, str(AHN), script=SCRIPT,
                        timeout=600)
    assert info["has_report"] and info["inferred_edges"] == info["dxf_inferred"] > 0, info
    assert info["panel"].endswith(f", {info['inferred_edges']} of them inferred (the points do not back them)"), info
    assert info["fe_note"].startswith("no member has enough points in 'pylon_07CZ2_14' to be measured: all "), info
    assert "sized by class defaults" in info["fe_note"], info
    assert info["std_inferred_comment"], info


def test_the_appliances_panel_lines_add_up_to_the_findings(tmp_path):
    lines = run_scenario("appliance_summary_adds_up", tmp_path, script=SCRIPT)["lines"]
    assert lines[0] == "Appliances: 12 panels, 1 radio unit, 7 dishes", lines
    assert lines[-1] == "Declared by no operator: 1 (D03)", lines
