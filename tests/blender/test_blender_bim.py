"""IFC and finite-element export from the Blender panel, in real headless Blender (bim_scenarios.py)."""

from blender_helpers import HERE, run_scenario

BIM_SCENARIOS = HERE / "bim_scenarios.py"


def test_edited_lattice_exports_to_ifc_and_fe(tmp_path):
    info = run_scenario("export_edited", tmp_path, script=BIM_SCENARIOS, timeout=600)
    assert info["beams"] > 50 and info["max_err"] < 1e-6
    assert info["offset"][1] > 5_000_000 and info["north"] > 5_000_000  # the map conversion's offset: real-world


def test_missing_ifcopenshell_is_one_line(tmp_path):
    info = run_scenario("missing_ifcopenshell", tmp_path, script=BIM_SCENARIOS, timeout=600)
    assert "IfcOpenShell" in info["message"] and "Blender" in info["message"]
    # the panel's button is disabled with the reason, the menu entry says it, invoke refuses at once:
    # never a dead end (the reason names the archive that carries it, and the text-format route)
    assert info["available_first"] and info["panel_reason"] and "IfcOpenShell" in info["panel_reason"]
    assert "towerskel convert" in info["panel_reason"] and "IfcOpenShell" in info["invoked"]
