"""Defects found by the third user trial of the add-on, in real headless Blender (trial3_scenarios.py)."""

from blender_helpers import HERE, run_scenario

SCRIPT = HERE / "trial3_scenarios.py"


def test_a_member_drawn_by_hand_is_drawn_selected_and_exported_as_inferred(tmp_path):
    """A leg drawn by hand was drawn red as a measured leg in Blender while its DXF export put it on
    BEAMS_LEG_INFERRED (origin hand); Colour by Evidence and Select Inferred Members left it out too."""
    info = run_scenario("a_member_drawn_by_hand_is_shown_as_its_export_marks_it", tmp_path, script=SCRIPT)
    # the drawn leg's tube is in the inferred orange, not leg red; the run's two inferred members were already
    assert info["leg_after"] == info["leg_before"] and info["inf_after"] == info["inf_before"] + info["tube"], info
    assert info["ev_inf"] == info["inf_after"], info  # colour by evidence: the same members as inferred
    assert info["hidden_inf"] == 0 and info["hidden_leg"] == info["leg_before"], info  # Show Inferred off
    assert info["selected"] == info["dxf_inferred"] == 3 and info["dxf_leg_inferred"] == 2, info
    # on a raw skeleton (no evidence) the drawn edge is unclassified charcoal, not inferred
    assert info["raw_materials"] == ["TowerSkel unclassified"], info


def test_the_refusal_to_overwrite_an_edited_text_file_names_the_export_option(tmp_path):
    """Blender's export refused a .txt edited by hand with '... (use --force, or write to another file or
    folder)': Blender has no --force; its export has the checkbox 'Overwrite edited text file'."""
    info = run_scenario("an_edited_text_file_refusal_names_blenders_option", tmp_path, script=SCRIPT)
    assert info["refused"] and info["kept"] and info["forced"], info
    assert "--force" not in info["message"] and "tick 'Overwrite edited text file'" in info["message"], info
    assert "mine.txt: exists and was not written by this tool" in info["message"], info


def test_the_fe_export_says_how_many_members_the_model_leaves_out(tmp_path):
    """Blender's Export FE wrote a STAAD file without the members no support holds and said only 'N
    mechanism(s) in the frame model', where the command line now counts the members left out."""
    info = run_scenario("fe_export_says_what_it_leaves_out", tmp_path, script=SCRIPT)
    assert info["note"].endswith("; 1 of the 10 members no support holds are left out of the analysis model"), info
