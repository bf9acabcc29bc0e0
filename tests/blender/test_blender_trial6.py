"""Defects found by the sixth user trial (a structural engineer and a new user with the add-on), in real
headless Blender (trial6_scenarios.py)."""

from blender_helpers import HERE, run_scenario

SCRIPT = HERE / "trial6_scenarios.py"


def test_run_on_a_new_scenes_defaults_gives_the_command_lines_lattice(tmp_path):
    info = run_scenario("run_on_the_panels_defaults_is_the_command_lines_run", tmp_path, script=SCRIPT)
    assert info["defaults"]["chosen"], info  # a new scene: the automatic choice, as 'towerskel run'
    assert info["panel_edges"] == info["cli_edges"], info
    assert info["shown"]["chosen"] and {k: info["shown"][k] for k in info["as_job"]} == info["as_job"], info
    # the fields' own 5 cm / 1, typed, is run as typed: the method's skeleton, another lattice
    assert info["typed_edges"] != info["cli_edges"], info
