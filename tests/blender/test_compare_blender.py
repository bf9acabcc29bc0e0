"""Compare Surveys in real headless Blender: each scenario of compare_scenarios.py in a fresh process.

The later survey is the clean lattice run in Blender on its cloud, the earlier one a cloud named in the
panel; the operator draws the changes (one coloured tube object per kind) over the later survey and writes
the same report as ``towerskel compare``.
"""

from blender_helpers import HERE, run_scenario

SCRIPT = HERE / "compare_scenarios.py"


def test_compare_panel_is_registered(tmp_path):
    run_scenario("registered", tmp_path, script=SCRIPT)


def test_compare_colours_the_changes_and_writes_the_report(tmp_path):
    info = run_scenario("compare_and_report", tmp_path, script=SCRIPT, timeout=900)
    assert info["changes"] == 2 and "Changes: missing" in info["objects"]
