"""A modeller's first look in real headless Blender (firstlook_scenarios.py, one process each): the first
render with the add-on's defaults, the light background under every view transform, two towers in one
scene, the member class of hand-drawn beams, a re-run beside an edited lattice, units and display sizes."""

import pytest

from blender_helpers import HERE, run_scenario

FIRST = HERE / "firstlook_scenarios.py"


@pytest.mark.parametrize("preset", ["default", "short-wide"])
def test_first_render_shows_the_members_over_the_cloud(tmp_path, preset):
    info = run_scenario("first_render", tmp_path, preset, script=FIRST, timeout=600)
    whole, close, old = info["whole"], info["close"], info["old_close"]
    for shot in (whole, close):
        assert min(shot["background"]) > 0.98, shot["background"]  # white, not Blender's dark grey or AgX's 196
    # whole tower: legs, diagonals and horizontals each drawn in their colour, the cloud visible as grey
    assert all(whole["per_class"][c] >= 40 for c in ("leg", "diagonal", "horizontal")), whole["per_class"]
    assert whole["member"] >= 0.1 * whole["not_background"], whole
    assert whole["cloud"] > 100 and whole["cloud_saturation"] < 0.1 < whole["member_saturation"] - 0.15, whole
    # close up, the members stay over the points (in front, tubes wider than the points)
    share = close["member"] / close["not_background"]
    old_share = old["member"] / old["not_background"]
    assert share > 0.6 and share > 1.3 * old_share, (share, old_share)


def test_light_background_renders_white_under_every_view_transform(tmp_path):
    info = run_scenario("light_background_every_view", tmp_path, script=FIRST)
    runs = info["transforms"]
    assert {"Standard", "AgX", "Filmic"} <= set(runs), sorted(runs)
    for vt, r in runs.items():
        assert r["min"] > 0.98, (vt, r)  # AgX alone gives 196/255
        assert r["restored"] == vt and r["problem"] is None, (vt, r)
    assert "AgX" in info["agx_note"] and "grey" in info["agx_note"]


def test_two_towers_60_m_apart_share_one_origin(tmp_path):
    info = run_scenario("two_towers", tmp_path, script=FIRST)
    assert abs(info["separation"] - 60.0) < 0.5, info["separation"]  # not on top of each other
    assert info["max_err"] < 1e-6 and info["offset"][1] > 5_000_000  # each at its own real coordinates
    assert info["far_kept_own_origin"] and any("km from the scene's origin" in n for n in info["far_notes"])


def test_member_class_of_selected_edges(tmp_path):
    info = run_scenario("member_class", tmp_path, script=FIRST)
    assert info["layers_before"] == 1 and info["plain_after"] == 0  # the hand-drawn beam: BEAMS, then a leg
    assert info["legs_after"] == info["legs_before"] + 1 and info["text_has_leg"]
    assert "TowerSkel leg" in info["drawn"] and info["other_code"] == 5
    assert "no edge" in info["nothing"] and "selected" in info["nothing"]
    assert info["kept_on_rerun"]


def test_a_class_set_by_hand_is_an_edit(tmp_path):
    info = run_scenario("class_edit_counts_as_edit", tmp_path, script=FIRST)
    assert info["edited"] and info["old_file_unedited"]


def test_rerun_sets_the_edited_lattice_aside_with_its_own_statistics(tmp_path):
    info = run_scenario("rerun_sets_edited_aside", tmp_path, script=FIRST)
    assert info["old_name"] == info["run_name"] + " (edited)" and info["new_name"] == info["run_name"]
    assert info["old_hidden"] and info["old_hidden_render"] and not info["new_hidden"]
    assert info["superseded_by"] == info["new_name"]
    assert "edited by hand" in info["about_old"] and "as built" in info["about_new"]
    assert info["old_now"][1] == info["old_built"][1] - 2 and info["new_now"] == info["new_built"]
    assert (info["threshold_old"], info["threshold_new"]) == (1, 2)


def test_units_warning_and_sizes_from_the_tower(tmp_path):
    info = run_scenario("units_and_sizes", tmp_path, script=FIRST)
    said = [n for n in info["notes_as_metres"] if "m tall" in n]
    assert len(said) == 1 and "(ft: " in said[0] and said[0] == info["size_note"]
    assert not [n for n in info["notes_in_feet"] if "m tall" in n]
    assert info["size_note"] in info["auto_status"]  # Choose Parameters says it too
    assert info["tube_as_metres"] > 3 * info["tube_in_feet"]  # the giant's tubes, then the tower's
    assert info["typed_off"] and info["kept_typed"] and abs(info["back"] - info["height_m"] / 700) < 1e-6
