"""The add-on in real headless Blender (bpy 5.0.1 module), one process per scenario.

Each scenario of scenarios.py asserts inside Blender and returns a JSON
result (figures, messages) that the test here asserts on.
"""

from blender_helpers import run_scenario


def test_register_twice_and_unregister_clean(tmp_path):
    run_scenario("register", tmp_path)


def test_counts_and_coordinates_equal_the_core(tmp_path):
    info = run_scenario("counts", tmp_path)
    assert info["nodes"] > 20 and info["beams"] > 20 and info["max_err"] < 1e-6


def test_counts_and_coordinates_at_utm_coordinates(tmp_path):
    info = run_scenario("counts_utm", tmp_path)
    assert info["nodes"] > 20 and info["max_err"] < 1e-6 and info["offset"][1] > 5_000_000


def test_a_cloud_in_feet_is_imported_and_run_in_metres(tmp_path):
    info = run_scenario("units", tmp_path)
    assert info["nodes"] > 20 and 30 < info["height"] < 40  # the 35 m tower, in metres


def test_edit_round_trip_through_dxf(tmp_path):
    run_scenario("edit_roundtrip", tmp_path)


def test_rerun_never_overwrites_an_edited_lattice(tmp_path):
    run_scenario("rerun_keeps_edits", tmp_path)


def test_bad_input_reports_and_changes_nothing(tmp_path):
    msgs = run_scenario("bad_input", tmp_path)["messages"]
    assert len(msgs) == 7 and all("Traceback" not in m for m in msgs)
    assert all("\n" not in m.strip() for m in msgs), msgs  # one line each


def test_sweep_operator_and_cancellation(tmp_path):
    info = run_scenario("sweep_and_jobs", tmp_path)
    assert info["sweep_runs"] == 4 and 0 < info["cancelled_after"] < 1000


def test_colours_and_display_thinning(tmp_path):
    run_scenario("colors_and_thinning", tmp_path)


def test_clean_lattice_classes_colours_and_layers(tmp_path):
    run_scenario("clean_classes", tmp_path)


def test_export_refusals_and_lost_offsets(tmp_path):
    msgs = run_scenario("export_refusals", tmp_path)["messages"]
    assert len(msgs) == 8 and all("internal error" not in m for m in msgs)


def test_merge_edit_of_clean_lattice_through_dxf(tmp_path):
    run_scenario("merge_edit_clean", tmp_path)


def test_menus_presets_exact_parameters_and_status(tmp_path):
    info = run_scenario("menus_presets_precision", tmp_path)
    assert "choose at least one output" in info["refused"] and info["max_err"] < 1e-9


def test_display_controls_and_statistics_follow_the_selection(tmp_path):
    info = run_scenario("display_and_statistics", tmp_path)
    assert "TowerSkel leg" in info["classes"]


def test_doubled_beams_helper_vertex_and_undo(tmp_path):
    assert run_scenario("doubled_beams_and_undo", tmp_path)["objects_per_run"] == 2
